"""Compiled kernel of the law for the per-step hot path (numba; numpy only, no MuJoCo).

The same formulas as :meth:`controller.law.ASCLaw.evaluate` (through
:mod:`controller.compiled.scalar`) for the actuation set L1-L2-R1, compiled with numba and
called with the simulator's raw arrays, so one evaluation costs well under a microsecond plus
the call:

1. planned motion at t: constant-velocity object pose, closed-form IK of both arms;
2. PD command α = θ̈R* + kd (θ̇R* - θ̇R) + kp wrap(θR* - θR);
3. chain state from θR (chain_from_right), K1..K3, K0, z = sin θ3R of eq. 49 (h0_terms);
4. F0 of eq. 57; inside a neighbourhood with method "paper" F0 of eq. 58 and the deviation
   α̂ of eq. 56, then the chain again with α + α̂;
5. torques (T1L, T2L, T1R) and λ by the paper's route (eqs. 34-48, scalar.paper_route), also
   for method "none" while F0 of eq. 57 is finite (as evaluate does).

For every other 3-joint set steps 3-5 are the general route of controller/internal_force.py
(:func:`_general`: the set's internal force f, by a 3x3 reduction of the 6x6 system; the
Python law takes the 6x6 QR route, the two agree to 1e-12).

What the kernel does not do, it reports by a status code instead of raising (no exceptions
in compiled code): an arm that cannot reach or is singular, and F0 = ±inf exactly at an ASC
with method "none". :class:`FastLaw` answers a non-zero status by calling the Python
``evaluate`` at the same state, which raises the same KinematicsError or ActuationError (same
message).

Every method of controller/methods runs in this kernel (the law's kind and its tables in p,
:mod:`controller.compiled.reference`): "consistent" and "optimal" change step 1 (the
corrected plan, the passage) and the force of step 4 (a clip, the damped force towards the
reference's own); "lqr" replaces steps 2-5 by its feedback and forward dynamics
(:mod:`.lqr`); "redundant" (and "none" on 4-6 joints) and "switch" replace steps 3-5 by the
weighted minimum-norm torques (:mod:`.redundant`) and the hand-over between sets
(:mod:`.switching`). This module knows no law class: each law says whether the kernel
mirrors it and writes its own kind and tables (``kernel_mirrored``, ``kernel_pack``,
``kernel_output``, ``kernel_sync`` of controller/law.py and controller/methods/); a subclass
that changes what the kernel copies is not mirrored (:attr:`FastLaw.supported` is False;
callers use ``evaluate``).

No allocation per call: the kernel writes into preallocated arrays (the simulator's ctrl and
a BUF_SIZE-float buffer: the BUF_OUT floats of the output, layout ``BUF_*`` of
:mod:`controller.compiled.chain`, then scratch and a switching law's events). Compiled
with ``cache=True`` (compile cost once per machine, in ``controller/__pycache__`` or
numba's user cache); if no cache directory is writable the kernel is compiled without
cache, and without numba :data:`AVAILABLE` is False.
"""

from __future__ import annotations

import math
import time

import numpy as np
import numpy.typing as npt

from controller.compiled import lqr as _lqr
from controller.compiled import redundant as _red
from controller.compiled import reference as _ref
from controller.compiled import switching as _sw
from controller.compiled.chain import (  # noqa: F401  (layouts and blocks, re-exported)
    _A0,
    _A1,
    _A2,
    _A3,
    _AC1,
    _AC2,
    _AC3,
    _B1,
    _B2,
    _B3,
    _EPS,
    _EPSOFF,
    _F0MAX,
    _G,
    _GEN,
    _I3,
    _J1,
    _J2,
    _J3,
    _KD,
    _KIND,
    _KP,
    _M1,
    _M2,
    _M3,
    _NTAU,
    _OMETH,
    _PAPER,
    _PFROM,
    _PTO,
    _RULE,
    _SIGL,
    _SIGR,
    _SING,
    _TH0,
    _VX,
    _VY,
    _W,
    _WI1,
    _WI2,
    _WI3,
    _WSTATE,
    _X0,
    _Y0,
    AVAILABLE,
    BUF_ACTIVE,
    BUF_AHAT,
    BUF_ALPHA,
    BUF_COND,
    BUF_DDQ,
    BUF_DQ,
    BUF_EVENTS,
    BUF_F0,
    BUF_F0R,
    BUF_IN,
    BUF_LAM,
    BUF_OUT,
    BUF_Q,
    BUF_SET,
    BUF_SIZE,
    BUF_TAU,
    BUF_WORK,
    EVENT_SIZE,
    MAX_EVENTS,
    MAX_SETS,
    N_PARAMS,
    N_TAU_MAX,
    STATUS_CHAIN_L,
    STATUS_CHAIN_L2,
    STATUS_DEGENERATE,
    STATUS_FALLBACK,
    STATUS_NOT_FINITE,
    STATUS_OK,
    STATUS_PLAN_L,
    STATUS_PLAN_R,
    _arm_ik,
    _arm_rows,
    _chain,
    _h0_terms,
    _jit,
    _jpos,
    _jpos_jt,
    _m_dddq,
    _paper_route,
    _rows_jac,
    _solve,
    _solve_sym3,
    _wrap,
    jit_all,
    numba,
)
from controller.formulas import signed_ratio
from controller.kinematics import SINGULAR_SIN_THETA2

__all__ = [
    "AVAILABLE",
    "BUF_SIZE",
    "BUF_OUT",
    "STATUS_OK",
    "STATUS_FALLBACK",
    "FastLaw",
    "law_kernel",
    "control_kernel",
    "control_calls",
    "call_peaks",
    "compile_seconds",
    "output_from_row",
    "state_check",
    "CHECK_OK",
    "CHECK_NOT_FINITE",
    "CHECK_WARNING",
    "CHECK_WORKSPACE",
    "STATUS_NOT_FINITE",
]



def _set_sine(p, buf):
    """s_S (controller.asc.asc_sine) at the chain state in buf: the signed sine of the largest
    angle of the triangle of the passive joints p[_J1..3] (for L1-L2-R1: B, elbow R, D)."""
    x1, y1 = _jpos(p, buf, int(p[_J1]))
    x2, y2 = _jpos(p, buf, int(p[_J2]))
    x3, y3 = _jpos(p, buf, int(p[_J3]))
    ux, uy, vx, vy = x2 - x1, y2 - y1, x3 - x1, y3 - y1
    cross = ux * vy - uy * vx
    d1, d2, d3 = math.hypot(ux, uy), math.hypot(vx, vy), math.hypot(x3 - x2, y3 - y2)
    longest = max(d1, max(d2, d3))
    den = d2 * d3 if longest == d1 else (d1 * d3 if longest == d2 else d1 * d2)
    return cross / den if den > 0.0 else 0.0


def _general(t, t1, t2, t3, d1, d2, d3, al1, al2, al3, active, p, buf):
    """Steps 3-5 for a set other than L1-L2-R1 (controller.internal_force), by a 3x3 reduction
    of the 6x6 system: the object's rows give λL = F λR + e, the passive joints' rows then
    A λR = r (A 3 x 3, det A = 0 at the ASC). With c = (uₓ, u_y, 0) adj(A): f = H / s,
    H = c · r, s = det A (the pair (H, s) of eq. 49' up to a common factor, which eq. 58'
    does not see); K_i = c · r(M ∂q̈/∂θ̈R_i). λR for a given f solves [A; (uₓ, u_y, 0)] λR =
    [r; f] in least squares (consistent; full rank at the ASC too). The Python law takes
    the 6x6 route with a QR null vector; both agree to 1e-12 (tests/test_fast.py).
    The chain state for α is in buf; fills buf, returns STATUS_*."""
    w = BUF_WORK  # scratch: b = M q̈ + h, Φ_qᵀ, M ∂q̈/∂θ̈R, ∂q̈/∂θ̈R (no allocation per call)
    b, JT, dK, dQ = buf[w:w + 9], buf[w + 9:w + 63], buf[w + 63:w + 90], buf[w + 90:w + 117]
    P0, P1, P2 = int(p[_J1]), int(p[_J2]), int(p[_J3])
    sb, cb = _rows_jac(p, buf, b, JT)
    b3 = p[_B3]
    ks, kc = 2.0 * b3 * sb, -2.0 * b3 * cb
    # A: a passive joint of arm L sees λL = F λR + e, F = [[-1,0,0],[0,-1,0],[ks,kc,-1]]
    a00, a01, a02 = _arow(JT, P0, ks, kc)
    a10, a11, a12 = _arow(JT, P1, ks, kc)
    a20, a21, a22 = _arow(JT, P2, ks, kc)
    # adj(A) and det A
    j00, j01, j02 = a11 * a22 - a12 * a21, a02 * a21 - a01 * a22, a01 * a12 - a02 * a11
    j10, j11, j12 = a12 * a20 - a10 * a22, a00 * a22 - a02 * a20, a02 * a10 - a00 * a12
    j20, j21, j22 = a10 * a21 - a11 * a20, a01 * a20 - a00 * a21, a00 * a11 - a01 * a10
    s = a00 * j00 + a01 * j10 + a02 * j20
    xt, yt = _jpos_jt(p, JT, int(p[_PTO]))
    xf, yf = _jpos_jt(p, JT, int(p[_PFROM]))
    ux, uy = xt - xf, yt - yf
    n = math.hypot(ux, uy)
    if not n >= 1e-12:
        return STATUS_FALLBACK
    ux, uy = ux / n, uy / n
    c0, c1, c2 = ux * j00 + uy * j10, ux * j01 + uy * j11, ux * j02 + uy * j12
    r0, r1, r2 = _r3(b, JT, P0, P1, P2, ks, kc)
    H = c0 * r0 + c1 * r1 + c2 * r2
    fr = signed_ratio(H, s)
    f = fr
    h1 = h2 = h3 = 0.0
    if active:
        _m_dddq(p, buf, dK, dQ)  # K_i = c · r(M ∂q̈/∂θ̈R_i)
        q0, q1, q2 = _r3(dK[0:9], JT, P0, P1, P2, ks, kc)
        K1 = c0 * q0 + c1 * q1 + c2 * q2
        q0, q1, q2 = _r3(dK[9:18], JT, P0, P1, P2, ks, kc)
        K2 = c0 * q0 + c1 * q1 + c2 * q2
        q0, q1, q2 = _r3(dK[18:27], JT, P0, P1, P2, ks, kc)
        K3 = c0 * q0 + c1 * q1 + c2 * q2
        if p[_RULE] == _ref.RULE_EQ58:
            z0 = H / (2.0 * p[_F0MAX])
            den = s * s + z0 * z0
            f = H * s / den if den > 0.0 else 0.0  # eq. 58'
        else:  # (H, s) in the units of internal_force.Consistency: divided by |w_k|
            kap = _kappa(p, JT, c0, c1, c2, P0, P1, P2, sb, cb)
            f = _rule_force(t, H / kap, s / kap, p)
        E = s * f - H  # eq. 51'
        w1, w2, w3 = p[_WI1] * K1, p[_WI2] * K2, p[_WI3] * K3
        wK = w1 * K1 + w2 * K2 + w3 * K3
        if not wK > 0.0:
            return STATUS_DEGENERATE
        r = E / wK  # eq. 56'
        h1, h2, h3 = w1 * r, w2 * r, w3 * r
        # q̈ and b = M q̈ + h are affine in θ̈R at the fixed (q, q̇): add the deviation's share
        for j in range(9):
            buf[BUF_DDQ + j] += h1 * dQ[j] + h2 * dQ[9 + j] + h3 * dQ[18 + j]
            b[j] += h1 * dK[j] + h2 * dK[9 + j] + h3 * dK[18 + j]
        r0, r1, r2 = _r3(b, JT, P0, P1, P2, ks, kc)
    buf[BUF_F0R], buf[BUF_F0], buf[BUF_IN] = fr, f, 1.0 if active else 0.0
    buf[BUF_ALPHA], buf[BUF_ALPHA + 1], buf[BUF_ALPHA + 2] = al1, al2, al3
    buf[BUF_AHAT], buf[BUF_AHAT + 1], buf[BUF_AHAT + 2] = h1, h2, h3
    if not math.isfinite(f):
        return STATUS_FALLBACK
    if active:  # λR of [A; u] λR = [r; f] by the normal equations (3 x 3, symmetric)
        n00 = a00 * a00 + a10 * a10 + a20 * a20 + ux * ux
        n01 = a00 * a01 + a10 * a11 + a20 * a21 + ux * uy
        n02 = a00 * a02 + a10 * a12 + a20 * a22
        n11 = a01 * a01 + a11 * a11 + a21 * a21 + uy * uy
        n12 = a01 * a02 + a11 * a12 + a21 * a22
        n22 = a02 * a02 + a12 * a12 + a22 * a22
        g0 = a00 * r0 + a10 * r1 + a20 * r2 + ux * f
        g1 = a01 * r0 + a11 * r1 + a21 * r2 + uy * f
        g2 = a02 * r0 + a12 * r1 + a22 * r2
        lx, ly, lm = _solve_sym3(n00, n01, n02, n11, n12, n22, g0, g1, g2)
    else:  # the plain solve A λR = r (s ≠ 0 here: f is finite)
        lx = (j00 * r0 + j01 * r1 + j02 * r2) / s
        ly = (j10 * r0 + j11 * r1 + j12 * r2) / s
        lm = (j20 * r0 + j21 * r1 + j22 * r2) / s
    e0, e1 = -b[6], -b[7]
    e2 = -b[8] + 0.5 * ks * b[6] + 0.5 * kc * b[7]
    lam = BUF_LAM
    buf[lam + 3], buf[lam + 4], buf[lam + 5] = lx, ly, lm
    buf[lam + 0], buf[lam + 1] = -lx + e0, -ly + e1
    buf[lam + 2] = ks * lx + kc * ly - lm + e2
    for i, row in enumerate((int(p[_AC1]), int(p[_AC2]), int(p[_AC3]))):
        acc = b[row]
        for c in range(6):
            acc -= JT[6 * row + c] * buf[lam + c]
        if not math.isfinite(acc):
            return STATUS_FALLBACK
        buf[BUF_TAU + i] = acc
    return STATUS_OK


def _rule_force(t, H, s, p):
    """The force of a neighbourhood of rule p[_RULE] 1 (F0 = H / s of eq. 57 clipped to
    ±F0*, ConsistentLaw.bounded_F0) or 2 (the damped (s H + μ² f*) / (s² + μ²) clipped to ±F0*,
    OptimalLaw.bounded_force), N; ±F0* (0 if H = 0) where the denominator is 0."""
    bound = p[_F0MAX]
    if p[_RULE] == _ref.RULE_CLIP:
        num, den = H, s
    else:
        fr, mu = _ref.reference_force(t, p)
        num, den = s * H + mu * mu * fr, s * s + mu * mu
    if den == 0.0:
        return math.copysign(bound, H) if H != 0.0 else 0.0
    return max(-bound, min(bound, num / den))


def _kappa(p, JT, c0, c1, c2, P0, P1, P2, sb, cb):
    """|w_k|: the kernel's combination of the rows of G (6 x 6) behind (H, s) = (c · r, det A),
    whose unit vector is internal_force.Consistency.w (so s_Consistency = ± det A / |w_k|):
    c on the passive rows, and on the object's rows Y with O_Lᵀ Y = −Σ_(i of arm L) c_i
    (row i of Φ_qᵀ on λL), O_L the object rows' λL block [[-1,0,0],[0,-1,0],[-b3 sb,b3 cb,-1]],
    which cancels λL as the elimination λL = F λR + e does."""
    v0 = v1 = v2 = 0.0
    for ci, row in ((c0, P0), (c1, P1), (c2, P2)):
        if row < 3:
            v0 += ci * JT[6 * row]
            v1 += ci * JT[6 * row + 1]
            v2 += ci * JT[6 * row + 2]
    b3 = p[_B3]
    y2 = v2
    y1 = v1 + b3 * cb * y2
    y0 = v0 - b3 * sb * y2
    return math.sqrt(c0 * c0 + c1 * c1 + c2 * c2 + y0 * y0 + y1 * y1 + y2 * y2)


def _arow(JT, row, ks, kc):
    """The row of A of the passive joint q[row] (0..5): arm R's joint sees λR directly, arm
    L's through λL = F λR + e."""
    if row >= 3:
        return JT[6 * row + 3], JT[6 * row + 4], JT[6 * row + 5]
    jx, jy, jm = JT[6 * row + 0], JT[6 * row + 1], JT[6 * row + 2]
    return -jx + ks * jm, -jy + kc * jm, -jm


def _r3(b, JT, P0, P1, P2, ks, kc):
    """r of A λR = r for b = M q̈ + h (9,), linear in b: b_k for a joint of arm R, b_k − J_k · e
    for one of arm L, e = (−b6, −b7, −b8 + b3 sin θb b6 − b3 cos θb b7) the part of λL that
    does not depend on λR (ks = 2 b3 sin θb, kc = −2 b3 cos θb)."""
    e0, e1 = -b[6], -b[7]
    e2 = -b[8] + 0.5 * ks * b[6] + 0.5 * kc * b[7]
    out0 = _rrow(b, JT, P0, e0, e1, e2)
    out1 = _rrow(b, JT, P1, e0, e1, e2)
    out2 = _rrow(b, JT, P2, e0, e1, e2)
    return out0, out1, out2


def _rrow(b, JT, row, e0, e1, e2):
    if row >= 3:
        return b[row]
    return b[row] - (JT[6 * row + 0] * e0 + JT[6 * row + 1] * e1 + JT[6 * row + 2] * e2)


def _active(t, p, win, buf):
    """Whether the method acts at t and the chain state in buf: a time window, or the
    hysteresis of the state window on |s_S| (kept in buf[BUF_ACTIVE])."""
    if p[_PAPER] == 0.0:
        return False
    if p[_WSTATE] != 0.0:
        m = abs(_set_sine(p, buf))
        active = m < (p[_EPSOFF] if buf[BUF_ACTIVE] != 0.0 else p[_EPS])
        buf[BUF_ACTIVE] = 1.0 if active else 0.0
        return active
    for i in range(win.shape[0]):
        if win[i, 0] <= t and t <= win[i, 1]:
            return True
    return False


def _law(t, t1, t2, t3, d1, d2, d3, p, win, buf):
    """The whole law at (t, θR, θ̇R); fills buf, returns a status code (STATUS_*)."""
    if not (
        math.isfinite(t1) and math.isfinite(t2) and math.isfinite(t3)
        and math.isfinite(d1) and math.isfinite(d2) and math.isfinite(d3)
    ):
        return STATUS_NOT_FINITE
    if p[_KIND] == _ref.KIND_LQR:  # method "lqr": no PD law (controller/compiled/lqr.py)
        return _lqr.lqr_law(t, t1, t2, t3, d1, d2, d3, p, win, buf)
    a1, a2 = p[_A1], p[_A2]
    # 1. planned motion: an optimal passage where one holds t, else the plan (object_ik with
    # zero object acceleration: arm R's joints, and for arm L only the test that evaluate's
    # IK makes, reach and not singular) with a consistent correction where one holds t
    ip = _ref.passage_index(t, p)
    if ip >= 0:
        q1, q2, q3, v1, v2, v3, u1, u2, u3 = _ref.passage_sample(t, p, ip)
        if _chain(p, q1, q2, q3, v1, v2, v3, u1, u2, u3, buf) != 0:
            return STATUS_PLAN_L  # the reference's chain (OptimalLaw.planned_joints)
    else:
        xp, yp, tb = p[_X0] + p[_VX] * t, p[_Y0] + p[_VY] * t, p[_TH0] + p[_W] * t
        vx, vy, wb = p[_VX], p[_VY], p[_W]
        c, s = math.cos(tb), math.sin(tb)
        wx, wy = xp - p[_B3] * c, yp - p[_B3] * s
        c2 = (wx * wx + wy * wy - a1 * a1 - a2 * a2) / (2.0 * a1 * a2)
        s2sq = 1.0 - c2 * c2
        if not s2sq >= 0.0 or math.sqrt(s2sq) < p[_SING]:
            return STATUS_PLAN_L
        b3 = p[_B3]
        st, q1, q2, q3, v1, v2, v3, u1, u2, u3 = _arm_ik(
            a1, a2, p[_SING], xp + b3 * c - p[_A0], yp + b3 * s, tb + math.pi, vx - b3 * wb * s,
            vy + b3 * wb * c, wb, -b3 * (wb * wb * c), b3 * (-wb * wb * s), 0.0, p[_SIGR],
        )
        if st != 0:
            return STATUS_PLAN_R
        ok, o1, o2, o3, w1, w2, w3, e1, e2, e3 = _ref.correction_offsets(t, p)
        if ok:
            q1, q2, q3, v1, v2, v3 = q1 + o1, q2 + o2, q3 + o3, v1 + w1, v2 + w2, v3 + w3
            u1, u2, u3 = u1 + e1, u2 + e2, u3 + e3
            if _chain(p, q1, q2, q3, v1, v2, v3, u1, u2, u3, buf) != 0:
                return STATUS_PLAN_L  # the corrected plan's chain (ConsistentLaw)
    # 2. PD command
    kp, kd = p[_KP], p[_KD]
    al1 = u1 + kd * (v1 - d1) + kp * _wrap(q1 - t1)
    al2 = u2 + kd * (v2 - d2) + kp * _wrap(q2 - t2)
    al3 = u3 + kd * (v3 - d3) + kp * _wrap(q3 - t3)
    # 3. chain state and eq. 49 terms (h0_terms)
    if _chain(p, t1, t2, t3, d1, d2, d3, al1, al2, al3, buf) != 0:
        return STATUS_CHAIN_L
    kind = p[_KIND]
    if kind == _ref.KIND_REDUNDANT or kind == _ref.KIND_SWITCH:  # no deviation: the PD
        # command's torques of a redundant set (redundant.py) or of the active set (switching.py)
        if kind == _ref.KIND_REDUNDANT:
            st = _red.redundant_torques(p, buf)
        else:
            st = _sw.switch_law(t, p, buf)
        f = _red.axial_force(buf)
        buf[BUF_F0R], buf[BUF_F0], buf[BUF_IN] = f, f, 0.0
        buf[BUF_ALPHA], buf[BUF_ALPHA + 1], buf[BUF_ALPHA + 2] = al1, al2, al3
        buf[BUF_AHAT] = buf[BUF_AHAT + 1] = buf[BUF_AHAT + 2] = 0.0
        return st
    if p[_GEN] != 0.0:  # another set: its internal force (controller.internal_force)
        return _general(t, t1, t2, t3, d1, d2, d3, al1, al2, al3, _active(t, p, win, buf),
                        p, buf)  # fmt: skip
    a3 = p[_A3]
    K1, K2, K3, K0, z = _h0_terms(p, buf)
    # 4. eq. 57, the neighbourhood, eq. 58 and eq. 56
    H0 = K1 * al1 + K2 * al2 + K3 * al3 + K0
    F0r = signed_ratio(H0, a2 * a3 * z)
    active = _active(t, p, win, buf)
    F0 = F0r
    h1 = h2 = h3 = 0.0
    if active:
        if p[_RULE] == _ref.RULE_EQ58:
            z0 = H0 / (2.0 * a2 * a3 * p[_F0MAX])
            den2 = a2 * a3 * (z * z + z0 * z0)
            F0 = H0 * z / den2 if den2 > 0.0 else 0.0
        else:
            F0 = _rule_force(t, H0, a2 * a3 * z, p)
        E0 = a2 * a3 * F0 * z - H0  # eq. 51
        w1, w2, w3 = p[_WI1] * K1, p[_WI2] * K2, p[_WI3] * K3
        wK = w1 * K1 + w2 * K2 + w3 * K3
        if not wK > 0.0:
            return STATUS_DEGENERATE
        r = E0 / wK  # eq. 56
        h1, h2, h3 = w1 * r, w2 * r, w3 * r
        if _chain(p, t1, t2, t3, d1, d2, d3, al1 + h1, al2 + h2, al3 + h3, buf) != 0:
            return STATUS_CHAIN_L2
    buf[BUF_F0R], buf[BUF_F0], buf[BUF_IN] = F0r, F0, 1.0 if active else 0.0
    buf[BUF_ALPHA], buf[BUF_ALPHA + 1], buf[BUF_ALPHA + 2] = al1, al2, al3
    buf[BUF_AHAT], buf[BUF_AHAT + 1], buf[BUF_AHAT + 2] = h1, h2, h3
    if not math.isfinite(F0):
        return STATUS_FALLBACK
    # 5. torques by the paper's route
    _paper_route(p, F0, buf)
    return STATUS_OK


def law_kernel(t, thR, dthR, p, win, buf):
    """The law at (t, θR (3,), θ̇R (3,)); fills buf (BUF_SIZE,), returns STATUS_*."""
    return _law(t, thR[0], thR[1], thR[2], dthR[0], dthR[1], dthR[2], p, win, buf)


def call_peaks(buf, stats, n):
    """Add the call in buf (its n torques) to the per-call peaks (controller.verdict.CALL_SIZE
    layout)."""
    for i in range(n):
        a = abs(buf[BUF_TAU + i])
        if a > stats[i] and math.isfinite(a):
            stats[i] = a
    a = abs(buf[BUF_F0])
    if a > stats[6] and math.isfinite(a):
        stats[6] = a
    stats[7] += 1.0


def clip_motors(buf, lim, stats, n):
    """Clip the n torques in buf to ±lim (the motors), counting commanded peaks and
    saturations in stats (controller.verdict layout: commanded peaks at 8, counts at 14)."""
    for i in range(n):
        a = abs(buf[BUF_TAU + i])
        if a > stats[8 + i] and math.isfinite(a):
            stats[8 + i] = a
        if a > lim[i]:
            buf[BUF_TAU + i] = lim[i] if buf[BUF_TAU + i] > 0.0 else -lim[i]
            stats[14 + i] += 1.0


def apply_torques(p, buf, idx, ctrl, stats, lim):
    """After a STATUS_OK call: clip the p[_NTAU] torques in buf to the motors' ±lim, write
    them to ctrl[idx[6 + i]] (the set's joints in order) and the call into the peaks stats."""
    n = int(p[_NTAU])
    clip_motors(buf, lim, stats, n)
    for i in range(n):
        ctrl[idx[6 + i]] = buf[BUF_TAU + i]
    call_peaks(buf, stats, n)


def control_kernel(t, qpos, qvel, p, win, idx, ctrl, buf, stats, lim):
    """Hot-path entry: θR = qpos[idx[0:3]], θ̇R = qvel[idx[3:6]]; on STATUS_OK clips τ to the
    motors' ±lim (lim: N_TAU_MAX), writes ctrl[idx[6 + i]] = τ_i (idx: 6 + N_TAU_MAX), the
    full output (applied τ) into buf, and the call into the per-call peaks stats."""
    st = _law(
        t, qpos[idx[0]], qpos[idx[1]], qpos[idx[2]], qvel[idx[3]], qvel[idx[4]], qvel[idx[5]],
        p, win, buf,
    )
    if st == STATUS_OK:
        apply_torques(p, buf, idx, ctrl, stats, lim)
    return st


def control_calls(ts, Q, V, p, win, idx, ctrl, buf, stats, lim):
    """:func:`control_kernel` at the times ts[k] on the states (Q[k], V[k]), k in order, with
    the same p, win, idx, ctrl, buf, stats and lim; returns the sum of the statuses (the loop
    of a kernel's timing, ``asc-testbed bench``: no Python per call)."""
    s = 0
    for k in range(ts.shape[0]):
        s += control_kernel(ts[k], Q[k], V[k], p, win, idx, ctrl, buf, stats, lim)
    return s


CHECK_OK, CHECK_NOT_FINITE, CHECK_WARNING, CHECK_WORKSPACE = 0, 1, 2, 3
"""Codes of :func:`state_check`, in the order they are tested."""


def state_check(qpos, qvel, warn, ix, iy, limit):
    """The per-step health test of a simulator state: CHECK_NOT_FINITE if an entry of qpos or
    qvel is not finite, else CHECK_WARNING if a warning counter in warn is > 0, else
    CHECK_WORKSPACE if |(qpos[ix], qpos[iy])| > limit (m), else CHECK_OK."""
    for i in range(qpos.shape[0]):
        if not math.isfinite(qpos[i]):
            return CHECK_NOT_FINITE
    for i in range(qvel.shape[0]):
        if not math.isfinite(qvel[i]):
            return CHECK_NOT_FINITE
    for i in range(warn.shape[0]):
        if warn[i] > 0:
            return CHECK_WARNING
    if math.hypot(qpos[ix], qpos[iy]) > limit:
        return CHECK_WORKSPACE
    return CHECK_OK


jit_all(
    globals(),
    "_set_sine _arow _rrow _r3 _rule_force _kappa _general _active _law law_kernel "
    "call_peaks clip_motors apply_torques control_kernel control_calls state_check"
)

_compile_s: float | None = None


def compile_seconds() -> float:
    """Compile (or cache-load) both kernels once in this process; returns the seconds taken
    by the first call (0 after the first)."""
    global _compile_s
    if _compile_s is not None or not AVAILABLE:
        return 0.0
    p = np.zeros(N_PARAMS)
    p[[_A1, _A2, _A3, _B3, _SING]] = 0.25, 0.2, 0.4, 0.2, SINGULAR_SIN_THETA2
    win = np.zeros((0, 2))
    buf = np.zeros(BUF_SIZE)
    t0 = time.perf_counter()
    control_kernel(
        0.0, np.zeros(9), np.zeros(9), p, win, np.zeros(6 + N_TAU_MAX, np.int64),
        np.zeros(N_TAU_MAX), buf, np.zeros(20), np.full(N_TAU_MAX, np.inf),
    )
    law_kernel(0.0, np.zeros(3), np.zeros(3), p, win, buf)
    # warn is MuJoCo's strided int32 view data.warning.number: compile for that layout
    state_check(np.zeros(9), np.zeros(9), np.zeros(16, np.int32)[1::2], 0, 1, 2.0)
    _compile_s = time.perf_counter() - t0
    return _compile_s


def output_from_row(b: np.ndarray, n: int = 3):
    """The LawOutput of one kernel buffer row (its first BUF_OUT floats) of a law with n
    motors; its arrays are views of b."""
    from controller.law import LawOutput

    return LawOutput(
        tau=b[BUF_TAU:BUF_TAU + n],
        lam=b[BUF_LAM:BUF_LAM + 6],
        F0_raw=float(b[BUF_F0R]),
        F0=float(b[BUF_F0]),
        in_window=bool(b[BUF_IN] != 0.0),
        alpha=b[BUF_ALPHA:BUF_ALPHA + 3],
        alpha_hat=b[BUF_AHAT:BUF_AHAT + 3],
        q=b[BUF_Q:BUF_Q + 9],
        dq=b[BUF_DQ:BUF_DQ + 9],
        ddq=b[BUF_DDQ:BUF_DDQ + 9],
    )


class FastLaw:
    """The compiled twin of an :class:`controller.law.ASCLaw` (same scenario and windows).

    Args:
        law: the Python law; its scenario, actuation set, sign of arm L and windows are copied
            into the kernel's parameter arrays at construction.
    """

    def __init__(self, law):
        from controller.law import PAPER_SET

        self.law = law
        sys, tr, k = law.sys, law.scenario.trajectory, law.ctrl
        mirrored = getattr(law, "kernel_mirrored", None)
        self.supported = bool(AVAILABLE and callable(mirrored) and mirrored())
        """True if the kernel covers this law: numba importable and a law that says it is
        mirrored (``law.kernel_mirrored()``): the PD law of methods "paper" and "none" as long
        as a subclass overrides none of controller.law.KERNEL_COPIES, and exactly the classes
        of "redundant", "switch", "consistent", "optimal" and "lqr" (their references and
        tables in the tail of :attr:`params`, written by ``law.kernel_pack``)."""
        p = np.zeros(N_PARAMS)
        p[_A0:_I3 + 1] = (
            sys.a0, sys.a1, sys.a2, sys.a3, sys.b1, sys.b2, sys.b3, sys.m1, sys.m2, sys.m3,
            sys.g, sys.inertia3,
        )
        p[_X0:_TH0 + 1] = tr.start
        p[_VX:_W + 1] = tr.velocity
        p[_SIGL], p[_SIGR] = law.sigma_L, tr.elbows[1]
        p[_KP], p[_KD] = k.kp, k.kd
        p[_F0MAX] = getattr(law, "F0_bound", k.F0_max)
        p[_WI1:_WI3 + 1] = law._winv
        p[_PAPER] = 1.0 if getattr(law, "guarded", k.method == "paper") else 0.0
        p[_SING] = SINGULAR_SIN_THETA2
        p[_NTAU] = len(law.S.joints)
        if not law.S.redundant:
            from controller.internal_force import force_pair
            from controller.params import JOINTS

            p[_GEN] = 0.0 if law.S == PAPER_SET else 1.0
            p[_J1:_J3 + 1] = [JOINTS.index(j) for j in law.S.unactuated]
            p[_AC1:_AC3 + 1] = law.S.indices
            p[_PTO:_PFROM + 1] = [JOINTS.index(j) for j in force_pair(law.S)]
        if getattr(law, "state_window", False):
            p[_WSTATE], p[_EPS], p[_EPSOFF] = 1.0, law.epsilon, law.epsilon_off
        self.params = _ref.pack(law, p) if self.supported else p
        self.kind = float(self.params[_KIND])
        self.windows = np.array(law.windows, dtype=float).reshape(-1, 2)
        self.buf = np.zeros(BUF_SIZE)

    def status(self, t: float, thR: npt.ArrayLike, dthR: npt.ArrayLike) -> int:
        """Run the kernel at (t, θR, θ̇R) into :attr:`buf`; returns STATUS_*."""
        th = np.asarray(thR, dtype=float)
        dth = np.asarray(dthR, dtype=float)
        return int(law_kernel(float(t), th, dth, self.params, self.windows, self.buf))

    def output(self):
        """The LawOutput held in :attr:`buf` after a STATUS_OK call (a copy)."""
        return self.row_output(self.buf[:BUF_OUT].copy())

    def row_output(self, row: np.ndarray):
        """The law's output of one buffer row (its first BUF_OUT floats; arrays are views):
        a LawOutput with the law's motors, as the law makes it of the row
        (``law.kernel_output``: for a switching law its SwitchOutput)."""
        out = output_from_row(row, int(self.params[_NTAU]))
        return self.law.kernel_output(out, row) if self.supported else out

    def sync(self) -> None:
        """Hand the kernel's state after calls (a run) to the Python law
        (``law.kernel_sync``: the state window's flag; a switching law's active set and
        events). Nothing for a law the kernel does not cover."""
        if self.supported:
            self.law.kernel_sync(self.buf)

    def evaluate(self, t: float, thR: npt.ArrayLike, dthR: npt.ArrayLike):
        """LawOutput at (t, θR, θ̇R) through the kernel; the Python law where the kernel
        reports a status (it raises the same KinematicsError, or does the general solve).

        Raises:
            KinematicsError, ActuationError: as :meth:`controller.law.ASCLaw.evaluate`.
        """
        if not self.supported:
            return self.law.evaluate(t, thR, dthR)
        st = self.status(t, thR, dthR)
        if st == STATUS_OK:
            return self.output()
        return self.fallback(st, t, thR, dthR)

    def fallback(self, status: int, t: float, thR, dthR):
        """The Python law's answer for a non-OK status (raises what evaluate raises), from
        the kernel's state (the state window's flag, a switching law's active set)."""
        self.sync()
        if status == _sw.STATUS_EVENTS:
            from controller.errors import ActuationError

            raise ActuationError(
                f"more than {MAX_EVENTS} set switches by t = {t:.4f} s (the sets chatter; "
                "widen control.switch_thresholds)"
            )
        out = self.law.evaluate(t, thR, dthR)
        if status not in (STATUS_FALLBACK, STATUS_DEGENERATE):
            raise RuntimeError(
                f"fast kernel reported status {status} at t = {t:.6f} s but evaluate did not "
                "raise (kernel and Python law disagree)"
            )
        return out
