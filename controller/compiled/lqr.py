"""Compiled step of method "lqr" (controller/methods/lqr.py): the feedback and the forward
dynamics at a state, in one numba call (numpy only, no MuJoCo).

``lqr_step`` does what ``LqrLaw.evaluate`` describes: τ = τ*(t) − K(t) (x − x*(t)) with the
tables linear in t, the chain state from θR (fast._chain), and the regular forward dynamics
[[M, −Φ_qᵀ], [Φ_q, 0]] [q̈; λ] = [B τ − h; −Φ̇_q q̇] for q̈, λ and the internal force
f = u · λR (fast._jpos_jt). The same formulas as controller.dynamics (mass_matrix, bias,
constraint_jacobian, constraint_bias); tests/test_methods.py compares with them.
"""

from __future__ import annotations

import math

import numpy as np

from controller.compiled import fast

__all__ = ["OUT_SIZE", "lqr_step"]

OUT_TAU, OUT_LAM, OUT_F, OUT_Q, OUT_DQ, OUT_DDQ = 0, 3, 9, 10, 19, 28
OUT_SIZE = 37
"""Output layout: τ (3), λ (6), f, q (9), q̇ (9), q̈ (9)."""


def _wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


def lqr_step(t, th, dth, grid_h, x_ref, tau_ref, K, act, p, buf, out):
    """One law call (module text); returns fast.STATUS_OK, or fast.STATUS_CHAIN_L where arm L
    cannot close the chain (the Python law then raises its KinematicsError)."""
    n = x_ref.shape[0]
    u = t / grid_h
    k = min(max(int(u), 0), n - 2)
    w = min(max(u - k, 0.0), 1.0)
    dx = np.empty(6)
    for j in range(3):
        dx[j] = _wrap(th[j] - ((1 - w) * x_ref[k, j] + w * x_ref[k + 1, j]))
        dx[3 + j] = dth[j] - ((1 - w) * x_ref[k, 3 + j] + w * x_ref[k + 1, 3 + j])
    for i in range(3):
        acc = (1 - w) * tau_ref[k, i] + w * tau_ref[k + 1, i]
        for j in range(6):
            acc -= ((1 - w) * K[k, i, j] + w * K[k + 1, i, j]) * dx[j]
        out[OUT_TAU + i] = acc
    if fast._chain(p, th[0], th[1], th[2], dth[0], dth[1], dth[2], 0.0, 0.0, 0.0, buf) != 0:
        return fast.STATUS_CHAIN_L
    for j in range(9):
        buf[fast.BUF_DDQ + j] = 0.0
    W = fast.BUF_WORK
    h, JT = buf[W:W + 9], buf[W + 9:W + 63]
    fast._rows_jac(p, buf, h, JT)  # with q̈ = 0: b = h, and Φ_qᵀ
    a1, a2, b1, b2, b3, m1, m2 = p[fast._A1], p[fast._A2], p[fast._B1], p[fast._B2], \
        p[fast._B3], p[fast._M1], p[fast._M2]  # fmt: skip
    Q, V = fast.BUF_Q, fast.BUF_DQ
    A = np.zeros((15, 15))
    r = np.zeros(15)
    for i in range(2):
        kk = 3 * i
        c2 = math.cos(buf[Q + kk + 1])
        A[kk, kk] = m1 * b1 * b1 + m2 * (a1 * a1 + 2 * a1 * b2 * c2 + b2 * b2)
        A[kk, kk + 1] = A[kk + 1, kk] = m2 * b2 * (a1 * c2 + b2)
        A[kk + 1, kk + 1] = m2 * b2 * b2
        t1, t12 = buf[Q + kk], buf[Q + kk] + buf[Q + kk + 1]
        d1, d12 = buf[V + kk], buf[V + kk] + buf[V + kk + 1]
        sgn = -1.0 if i == 0 else 1.0
        tb, dtb = buf[Q + 8], buf[V + 8]
        r[9 + kk] = (a1 * math.cos(t1) * d1 * d1 + a2 * math.cos(t12) * d12 * d12
                     - sgn * b3 * math.cos(tb) * dtb * dtb)  # fmt: skip
        r[9 + kk + 1] = (a1 * math.sin(t1) * d1 * d1 + a2 * math.sin(t12) * d12 * d12
                         - sgn * b3 * math.sin(tb) * dtb * dtb)  # fmt: skip
    A[6, 6] = A[7, 7] = p[fast._M3]
    A[8, 8] = p[fast._I3]
    for a in range(9):
        for c in range(6):
            A[a, 9 + c] = -JT[6 * a + c]
            A[9 + c, a] = JT[6 * a + c]
        r[a] = -h[a]
    for i in range(3):
        r[act[i]] += out[OUT_TAU + i]
    sol = np.linalg.solve(A, r)
    for j in range(9):
        out[OUT_Q + j] = buf[Q + j]
        out[OUT_DQ + j] = buf[V + j]
        out[OUT_DDQ + j] = sol[j]
    for c in range(6):
        out[OUT_LAM + c] = sol[9 + c]
    xt, yt = fast._jpos_jt(p, JT, int(p[fast._PTO]))
    xf, yf = fast._jpos_jt(p, JT, int(p[fast._PFROM]))
    ux, uy = xt - xf, yt - yf
    nrm = math.hypot(ux, uy)
    out[OUT_F] = (ux * sol[12] + uy * sol[13]) / nrm if nrm > 0.0 else 0.0
    return fast.STATUS_OK


if fast.AVAILABLE:
    _wrap = fast._jit(_wrap)
    lqr_step = fast._jit(lqr_step)
