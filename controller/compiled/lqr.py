"""Compiled law of method "lqr" (controller/methods/lqr.py): the feedback and the forward
dynamics at a state, in one numba call with no allocation (numpy only, no MuJoCo).

``lqr_law`` does what ``LqrLaw.evaluate_reference`` describes: τ = τ*(t) − K(t) (x − x*(t))
with the tables (in the tail of p, controller/compiled/reference.py) linear in t, the angle
errors wrapped; the chain state from θR (chain._chain with θ̈R = 0); the regular forward
dynamics

    [[M, −Φ_qᵀ], [Φ_q, 0]] [q̈; λ] = [B τ − h; −Φ̇_q q̇]            (15 x 15)

by Gaussian elimination with partial pivoting in the buffer's scratch; the internal force
f = u · λR (u from the set's force pair, chain._jpos_jt). It fills the kernel's buffer like
the PD law (layout BUF_* of controller/compiled/chain.py: F0_raw = F0 = f, α = θ̈R, α̂ = 0,
in_window from the time windows), so the native callback, the discrete controller and the
planner take it unchanged. The same formulas as controller.dynamics (mass_matrix, bias,
constraint_jacobian, constraint_bias); tests/test_compiled_methods.py compares with them.
"""

from __future__ import annotations

import math

from controller.compiled.chain import (
    _A1,
    _A2,
    _AC1,
    _AC2,
    _AC3,
    _B1,
    _B2,
    _B3,
    _I3,
    _M1,
    _M2,
    _M3,
    _PFROM,
    _PTO,
    BUF_AHAT,
    BUF_ALPHA,
    BUF_DDQ,
    BUF_DQ,
    BUF_F0,
    BUF_F0R,
    BUF_IN,
    BUF_LAM,
    BUF_Q,
    BUF_TAU,
    BUF_WORK,
    STATUS_CHAIN_L,
    STATUS_OK,
    _chain,
    _inertia2,
    _jpos_jt,
    _rows_jac,
    _solve,
    _wrap,
    jit_all,
)
from controller.compiled.reference import lqr_tables

__all__ = ["lqr_law"]

_KKT = BUF_WORK + 63
"""Scratch of the 15 x 15 system (row-major) and its right-hand side (15), after h and Φ_qᵀ."""
_RHS = _KKT + 225


def lqr_law(t, t1, t2, t3, d1, d2, d3, p, win, buf):
    """One law call (module text); returns STATUS_OK, or STATUS_CHAIN_L where arm L cannot
    close the chain (the Python law then raises its KinematicsError)."""
    n, gh, off = lqr_tables(p)
    u = t / gh
    k = min(max(int(u), 0), n - 2)
    w = min(max(u - k, 0.0), 1.0)
    xo, to, ko = off, off + 6 * n, off + 9 * n
    th = (t1, t2, t3)
    dth = (d1, d2, d3)
    for i in range(3):
        acc = (1 - w) * p[to + 3 * k + i] + w * p[to + 3 * (k + 1) + i]
        for j in range(6):
            xr = (1 - w) * p[xo + 6 * k + j] + w * p[xo + 6 * (k + 1) + j]
            dx = _wrap(th[j] - xr) if j < 3 else dth[j - 3] - xr
            kij = (1 - w) * p[ko + 18 * k + 6 * i + j] + w * p[ko + 18 * (k + 1) + 6 * i + j]
            acc -= kij * dx
        buf[BUF_TAU + i] = acc
    if _chain(p, t1, t2, t3, d1, d2, d3, 0.0, 0.0, 0.0, buf) != 0:
        return STATUS_CHAIN_L
    for j in range(9):
        buf[BUF_DDQ + j] = 0.0
    W = BUF_WORK
    h, JT = buf[W:W + 9], buf[W + 9:W + 63]
    _rows_jac(p, buf, h, JT)  # with q̈ = 0: b = h, and Φ_qᵀ
    A, r = buf[_KKT:_KKT + 225], buf[_RHS:_RHS + 15]
    for i in range(225):
        A[i] = 0.0
    a1, a2, b1, b2, b3, m1, m2 = p[_A1], p[_A2], p[_B1], p[_B2], p[_B3], p[_M1], p[_M2]
    Q, V = BUF_Q, BUF_DQ
    for i in range(2):
        kk = 3 * i
        I1, I12, I2 = _inertia2(a1, b1, b2, m1, m2, math.cos(buf[Q + kk + 1]))
        A[15 * kk + kk] = I1
        A[15 * kk + kk + 1] = A[15 * (kk + 1) + kk] = I12
        A[15 * (kk + 1) + kk + 1] = I2
        tt1, tt12 = buf[Q + kk], buf[Q + kk] + buf[Q + kk + 1]
        v1, v12 = buf[V + kk], buf[V + kk] + buf[V + kk + 1]
        sgn = -1.0 if i == 0 else 1.0
        tb, dtb = buf[Q + 8], buf[V + 8]
        r[9 + kk] = (a1 * math.cos(tt1) * v1 * v1 + a2 * math.cos(tt12) * v12 * v12
                     - sgn * b3 * math.cos(tb) * dtb * dtb)  # fmt: skip
        r[9 + kk + 1] = (a1 * math.sin(tt1) * v1 * v1 + a2 * math.sin(tt12) * v12 * v12
                         - sgn * b3 * math.sin(tb) * dtb * dtb)  # fmt: skip
        r[9 + kk + 2] = 0.0
    A[15 * 6 + 6] = A[15 * 7 + 7] = p[_M3]
    A[15 * 8 + 8] = p[_I3]
    for a in range(9):
        for c in range(6):
            A[15 * a + 9 + c] = -JT[6 * a + c]
            A[15 * (9 + c) + a] = JT[6 * a + c]
        r[a] = -h[a]
    r[int(p[_AC1])] += buf[BUF_TAU]
    r[int(p[_AC2])] += buf[BUF_TAU + 1]
    r[int(p[_AC3])] += buf[BUF_TAU + 2]
    _solve(A, r, 15)
    for j in range(9):
        buf[BUF_DDQ + j] = r[j]
    for c in range(6):
        buf[BUF_LAM + c] = r[9 + c]
    xt, yt = _jpos_jt(p, JT, int(p[_PTO]))
    xf, yf = _jpos_jt(p, JT, int(p[_PFROM]))
    ux, uy = xt - xf, yt - yf
    nrm = math.hypot(ux, uy)
    f = (ux * r[12] + uy * r[13]) / nrm if nrm > 0.0 else 0.0
    buf[BUF_F0R] = buf[BUF_F0] = f
    inside = 0.0
    for i in range(win.shape[0]):
        if win[i, 0] <= t and t <= win[i, 1]:
            inside = 1.0
            break
    buf[BUF_IN] = inside
    for i in range(3):
        buf[BUF_ALPHA + i] = r[3 + i]
        buf[BUF_AHAT + i] = 0.0
    return STATUS_OK


jit_all(globals(), "lqr_law")
