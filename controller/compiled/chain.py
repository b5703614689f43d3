"""Compiled building blocks of the kernels (numba; numpy only, no MuJoCo): the layouts of the
parameter vector and of the buffer, the closed-form IK of one arm, the chain state from θR,
the rows of M q̈ + h and Φ_qᵀ, the velocity map ∂q̈/∂θ̈R and the joint positions.

The arm blocks of M and h, the angle wrap, the axial force and the signed ratio are
controller/formulas.py (compiled into the kernels that call them); the scalar Python law
(controller/compiled/scalar.py) calls the blocks here (_arm_ik, _object_from_right, _route,
_h0: numba functions are callable from Python), so each formula is written once. The
independent references are the vectorised modules (controller/kinematics.py, f0.py,
law.paper_route_torques, dynamics.py through tests/test_dynamics.py's Lagrangian):
tests/test_kinematics.py, test_fast.py, test_compiled_methods.py compare with them.
:mod:`controller.compiled.fast` (the law), :mod:`.reference` (the methods' references) and
:mod:`.lqr` (the LQR step) are built from these blocks; :func:`jit_all` compiles a module's
functions in place.
"""

from __future__ import annotations

import math
import warnings

from controller import formulas

_inertia2, _rows2, _wrap, _axial = (
    formulas.arm_inertia, formulas.arm_rows, formulas.wrap, formulas.axial_force
)
_arm_ik, _object_from_right, _route, _h0 = (
    formulas.arm_ik, formulas.object_from_right, formulas.l12r1_route, formulas.h0_terms
)
"""The shared formulas (controller/formulas.py): plain Python from Python, compiled into the
kernels that call them (registered below with numba's register_jitable)."""

STATUS_OK = 0
"""Torques written."""
STATUS_PLAN_L, STATUS_PLAN_R = 1, 2
"""The planned pose is out of reach / singular for arm L or R (evaluate raises)."""
STATUS_CHAIN_L, STATUS_CHAIN_L2 = 3, 4
"""Arm L cannot close the chain at the state (first / second chain_from_right)."""
STATUS_FALLBACK = 5
"""F0 of eq. 57 is not finite (exactly at an ASC outside a neighbourhood)."""
STATUS_NOT_FINITE = 6
"""θR or θ̇R is not finite."""
STATUS_DEGENERATE = 7
"""Eq. 56 is degenerate (Kᵀ Ŵ⁻¹ K ≤ 0)."""

# parameter vector layout (float64)
_A0, _A1, _A2, _A3, _B1, _B2, _B3, _M1, _M2, _M3, _G, _I3 = range(12)
_X0, _Y0, _TH0, _VX, _VY, _W, _SIGL, _SIGR = range(12, 20)
_KP, _KD, _F0MAX, _WI1, _WI2, _WI3, _PAPER, _SING = range(20, 28)
_WSTATE, _EPS, _EPSOFF = range(28, 31)
"""Window "state" (1.0) and its thresholds epsilon, epsilon_off (controller.law)."""
_GEN, _J1, _J2, _J3, _AC1, _AC2, _AC3, _PTO, _PFROM = range(31, 40)
"""The general route (1.0: a set other than L1-L2-R1), the passive joints (q indices 0..5,
in the order L1..R3), the actuated ones (the order of ctrl), and the pair of passive joints
whose line carries the internal force f (controller.internal_force.force_pair)."""
_RULE, _KIND = 40, 41
"""The force in a neighbourhood (0: eq. 58 / 58'; 1: F0 of eq. 57 clipped to ±F0*, method
"consistent"; 2: the damped force towards the reference's own, clipped, method "optimal") and
the law (0: PD plus computed torque, every method but "lqr"; 1: the LQR of method "lqr")."""
_NCOR, _OCOR, _NPAS, _OPAS, _LQN, _LQH, _LQO = range(42, 49)
"""The method's reference in the tail of p (controller/compiled/reference.py): the number
and offset of the plan's corrections (method "consistent") and of the passages (method
"optimal"), and the LQR's tables (grid points, spacing in s, offset)."""
_NTAU, _OMETH = 49, 50
"""The number of motors (3 to 6: the torques of a redundant set, of a switching law's union
of sets), and the offset of the redundant or switching law's table in the tail of p."""
N_PARAMS = 51
"""The scalar part of p; a method's reference tables follow it (p[N_PARAMS:])."""

N_TAU_MAX = 6
"""Torque slots of the buffer (and ctrl indices of idx, limits of lim): the motors of a set."""
BUF_TAU, BUF_LAM, BUF_F0R, BUF_F0, BUF_IN = 0, 6, 12, 13, 14
BUF_ALPHA, BUF_AHAT, BUF_Q, BUF_DQ, BUF_DDQ = 15, 18, 21, 30, 39
BUF_ACTIVE, BUF_SET, BUF_COND = 48, 49, 50
BUF_OUT = 51
"""Buffer layout: τ (6: the first p[_NTAU] used, in the order of the set's joints), λ (6),
F0_raw, F0, in_window, α (3), α̂ (3), q (9), q̇ (9), q̈ (9), the state window's flag (kept from
call to call), a switching law's active set (its index, kept) and its c: the first BUF_OUT
floats, what a sample keeps."""
BUF_WORK = BUF_OUT
BUF_EVENTS = BUF_WORK + 560
"""A switching law's events: their count, then EVENT_SIZE floats each (MAX_EVENTS)."""
EVENT_SIZE, MAX_EVENTS = 11, 200
"""An event: t, from, to (set indices), c_from, c_to, τ_new − τ_old on the 6 slots."""
BUF_SWV = BUF_EVENTS + 1 + EVENT_SIZE * MAX_EVENTS
"""A switching law's right singular vectors of each set's Ã from its previous call (9 x 9 per
set, MAX_SETS), then per set the calls since they were reset (0: none yet), then per set the
columns of its smallest and largest singular value (2)."""
MAX_SETS = 20
BUF_SIZE = BUF_SWV + 84 * MAX_SETS
"""The whole buffer: the output, then the scratch of the general route (117 floats) or of
the LQR's forward dynamics, the switching law's matrices or a redundant set's KKT system
(560 floats), then the events."""


def _chain(p, t1, t2, t3, d1, d2, d3, e1, e2, e3, buf):
    """chain_from_right: writes q, q̇, q̈ (9 each) into buf; returns the left-arm IK status."""
    d123, e123 = d1 + d2 + d3, e1 + e2 + e3
    xp, yp, tb, vx, vy, ax, ay, bx, by, bvx, bvy, bax, bay = _object_from_right(
        p[_A0], p[_A1], p[_A2], p[_B3], t1, t2, t3, d1, d2, d3, e1, e2, e3
    )
    st, l1, l2, l3, ld1, ld2, ld3, le1, le2, le3 = _arm_ik(
        p[_A1], p[_A2], p[_SING], bx, by, tb, bvx, bvy, d123, bax, bay, e123, p[_SIGL]
    )
    q, dq, ddq = BUF_Q, BUF_DQ, BUF_DDQ
    buf[q + 0], buf[q + 1], buf[q + 2] = l1, l2, l3
    buf[q + 3], buf[q + 4], buf[q + 5] = t1, t2, t3
    buf[q + 6], buf[q + 7], buf[q + 8] = xp, yp, tb
    buf[dq + 0], buf[dq + 1], buf[dq + 2] = ld1, ld2, ld3
    buf[dq + 3], buf[dq + 4], buf[dq + 5] = d1, d2, d3
    buf[dq + 6], buf[dq + 7], buf[dq + 8] = vx, vy, d123
    buf[ddq + 0], buf[ddq + 1], buf[ddq + 2] = le1, le2, le3
    buf[ddq + 3], buf[ddq + 4], buf[ddq + 5] = e1, e2, e3
    buf[ddq + 6], buf[ddq + 7], buf[ddq + 8] = ax, ay, e123
    return st


def _arm_rows(p, th1, th2, d1, d2, e1, e2):
    """(M q̈ + h) rows of joints 1 and 2 of one arm (controller.formulas.arm_rows)."""
    return _rows2(
        p[_A1], p[_B1], p[_B2], p[_M1], p[_M2], p[_G], math.cos(th1), math.sin(th2),
        math.cos(th2), math.cos(th1 + th2), d1, d2, e1, e2
    )  # fmt: skip


def _jpos(p, buf, j):
    """(x, y) of joint j (0..5 = L1..R3) of the chain state in buf, m."""
    a1, a2 = p[_A1], p[_A2]
    k = 0 if j < 3 else 3
    bx = 0.0 if j < 3 else p[_A0]
    if j == k:
        return bx, 0.0
    t1 = buf[BUF_Q + k]
    x, y = bx + a1 * math.cos(t1), a1 * math.sin(t1)
    if j == k + 1:
        return x, y
    t12 = t1 + buf[BUF_Q + k + 1]
    return x + a2 * math.cos(t12), y + a2 * math.sin(t12)


def _rows_jac(p, buf, b, JT):
    """b (9,) = M q̈ + h (controller.dynamics.mass_matrix, bias) and JT = Φ_qᵀ (54,: 9 x 6
    row-major, JT[6 i + c]; controller.dynamics.constraint_jacobian) at the chain state in buf,
    one set of sines and cosines for both; returns (sin θb, cos θb)."""
    q, dq, ddq = BUF_Q, BUF_DQ, BUF_DDQ
    a1, a2, b1, b2, b3, m1, m2, g = p[_A1], p[_A2], p[_B1], p[_B2], p[_B3], p[_M1], p[_M2], p[_G]
    for i in range(54):
        JT[i] = 0.0
    tb = buf[q + 8]
    sb, cb = math.sin(tb), math.cos(tb)
    for i in range(2):
        k, sgn = 3 * i, -1.0 if i == 0 else 1.0
        th1, th2 = buf[q + k], buf[q + k + 1]
        s1, c1 = math.sin(th1), math.cos(th1)
        s12, c12 = math.sin(th1 + th2), math.cos(th1 + th2)
        s2, c2 = math.sin(th2), math.cos(th2)
        e1, e2, d1, d2 = buf[ddq + k], buf[ddq + k + 1], buf[dq + k], buf[dq + k + 1]
        b[k], b[k + 1] = _rows2(a1, b1, b2, m1, m2, g, c1, s2, c2, c12, d1, d2, e1, e2)
        b[k + 2] = 0.0
        JT[6 * k + k] = -(a1 * s1 + a2 * s12)
        JT[6 * (k + 1) + k] = -a2 * s12
        JT[6 * k + k + 1] = a1 * c1 + a2 * c12
        JT[6 * (k + 1) + k + 1] = a2 * c12
        JT[6 * k + k + 2] = JT[6 * (k + 1) + k + 2] = JT[6 * (k + 2) + k + 2] = 1.0
        JT[36 + k] = -1.0
        JT[42 + k + 1] = -1.0
        JT[48 + k] = sgn * b3 * sb
        JT[48 + k + 1] = -sgn * b3 * cb
        JT[48 + k + 2] = -1.0
    b[6] = p[_M3] * buf[ddq + 6]
    b[7] = p[_M3] * (buf[ddq + 7] + g)
    b[8] = p[_I3] * buf[ddq + 8]
    return sb, cb


def _m_dddq(p, buf, out, dd):
    """out[9 i : 9 i + 9] = M ∂q̈/∂θ̈R_i and dd[9 i : 9 i + 9] = ∂q̈/∂θ̈R_i (i = 0..2) at the
    chain configuration in buf: q̈ is
    affine in θ̈R, and its slope is the chain's velocity map (what _chain gives for q̇ = 0 and
    θ̈R = e_i): θ̈R itself, P̈ and θ̈b from arm R's Jacobian, B̈ = P̈ + b3 θ̈b (sin θb, −cos θb),
    arm L's joints from its 2x2 Jacobian, θ̈3L = θ̈b − θ̈1L − θ̈2L."""
    a1, a2, b3, b1, b2, m1, m2 = p[_A1], p[_A2], p[_B3], p[_B1], p[_B2], p[_M1], p[_M2]
    q = BUF_Q
    t1, t12 = buf[q + 3], buf[q + 3] + buf[q + 4]
    t123 = t12 + buf[q + 5]
    s1, c1, s12, c12 = math.sin(t1), math.cos(t1), math.sin(t12), math.cos(t12)
    s123, c123 = math.sin(t123), math.cos(t123)
    tb = buf[q + 8]
    sb, cb = math.sin(tb), math.cos(tb)
    l1, l12 = buf[q], buf[q] + buf[q + 1]
    ls1, lc1, ls12, lc12 = math.sin(l1), math.cos(l1), math.sin(l12), math.cos(l12)
    det = a1 * a2 * math.sin(buf[q + 1])
    j11, j12, j21, j22 = -a1 * ls1 - a2 * ls12, -a2 * ls12, a1 * lc1 + a2 * lc12, a2 * lc12
    cL, cR = math.cos(buf[q + 1]), math.cos(buf[q + 4])
    I1L, I12L, I2 = _inertia2(a1, b1, b2, m1, m2, cL)
    I1R, I12R, _ = _inertia2(a1, b1, b2, m1, m2, cR)
    for i in range(3):
        e1, e2, e3 = (1.0 if i == 0 else 0.0), (1.0 if i == 1 else 0.0), (1.0 if i == 2 else 0.0)
        e12, e123 = e1 + e2, e1 + e2 + e3
        ax = -a1 * s1 * e1 - a2 * s12 * e12 - b3 * s123 * e123
        ay = a1 * c1 * e1 + a2 * c12 * e12 + b3 * c123 * e123
        bx, by = ax + b3 * e123 * sb, ay - b3 * e123 * cb
        u1 = (j22 * bx - j12 * by) / det
        u2 = (-j21 * bx + j11 * by) / det
        o = 9 * i
        dd[o + 0], dd[o + 1], dd[o + 2] = u1, u2, e123 - u1 - u2
        dd[o + 3], dd[o + 4], dd[o + 5] = e1, e2, e3
        dd[o + 6], dd[o + 7], dd[o + 8] = ax, ay, e123
        out[o + 0] = I1L * u1 + I12L * u2
        out[o + 1] = I12L * u1 + I2 * u2
        out[o + 2] = 0.0
        out[o + 3] = I1R * e1 + I12R * e2
        out[o + 4] = I12R * e1 + I2 * e2
        out[o + 5] = 0.0
        out[o + 6] = p[_M3] * ax
        out[o + 7] = p[_M3] * ay
        out[o + 8] = p[_I3] * e123


def _paper_route(p, F0, buf):
    """(T1L, T2L, T1R) and λ of L12-R1 for F0 (scalar.paper_route) from the state in buf."""
    q, dq, ddq = BUF_Q, BUF_DQ, BUF_DDQ
    bL1, bL2 = _arm_rows(p, buf[q], buf[q + 1], buf[dq], buf[dq + 1], buf[ddq], buf[ddq + 1])
    bR1, bR2 = _arm_rows(
        p, buf[q + 3], buf[q + 4], buf[dq + 3], buf[dq + 4], buf[ddq + 3], buf[ddq + 4]
    )
    T1L, T2L, T1R, lL1, lL2, lR1, lR2 = _route(
        p[_A1], p[_A2], p[_M3], p[_G], buf[q], buf[q + 1], buf[q + 3], buf[q + 4],
        bL1, bL2, bR1, bR2, buf[ddq + 6], buf[ddq + 7], F0
    )  # fmt: skip
    buf[BUF_TAU + 0], buf[BUF_TAU + 1], buf[BUF_TAU + 2] = T1L, T2L, T1R
    lam = BUF_LAM
    buf[lam + 0], buf[lam + 1], buf[lam + 2] = lL1, lL2, 0.0
    buf[lam + 3], buf[lam + 4], buf[lam + 5] = lR1, lR2, 0.0


def _h0_terms(p, buf):
    """(K1, K2, K3, K0, z = sin θ3R) of eq. 49 (_h0) at the chain state in buf."""
    Q, V = BUF_Q, BUF_DQ
    return _h0(
        p[_A1], p[_A2], p[_A3], p[_B1], p[_B2], p[_B3], p[_M1], p[_M2], p[_M3], p[_I3], p[_G],
        buf[Q + 3], buf[Q + 4], buf[Q + 5], buf[V + 3], buf[V + 4], buf[Q + 8]
    )  # fmt: skip


def _solve(A, r, n):
    """A x = r in place (x into r) by Gaussian elimination with partial pivoting; A (n x n,
    row-major, overwritten). A zero pivot leaves non-finite values (the caller's check)."""
    for c in range(n):
        piv, big = c, abs(A[n * c + c])
        for i in range(c + 1, n):
            if abs(A[n * i + c]) > big:
                piv, big = i, abs(A[n * i + c])
        if piv != c:
            for j in range(c, n):
                A[n * c + j], A[n * piv + j] = A[n * piv + j], A[n * c + j]
            r[c], r[piv] = r[piv], r[c]
        d = A[n * c + c]
        for i in range(c + 1, n):
            m = A[n * i + c] / d
            if m != 0.0:
                for j in range(c + 1, n):
                    A[n * i + j] -= m * A[n * c + j]
                r[i] -= m * r[c]
    for c in range(n - 1, -1, -1):
        acc = r[c]
        for j in range(c + 1, n):
            acc -= A[n * c + j] * r[j]
        r[c] = acc / A[n * c + c]


def _solve_sym3(n00, n01, n02, n11, n12, n22, g0, g1, g2):
    """x of N x = g for a symmetric 3 x 3 N (its upper triangle), by the adjugate."""
    m00, m01, m02 = n11 * n22 - n12 * n12, n02 * n12 - n01 * n22, n01 * n12 - n02 * n11
    m11, m12, m22 = n00 * n22 - n02 * n02, n02 * n01 - n00 * n12, n00 * n11 - n01 * n01
    dn = n00 * m00 + n01 * m01 + n02 * m02
    return ((m00 * g0 + m01 * g1 + m02 * g2) / dn, (m01 * g0 + m11 * g1 + m12 * g2) / dn,
            (m02 * g0 + m12 * g1 + m22 * g2) / dn)  # fmt: skip


def _jpos_jt(p, JT, j):
    """(x, y) of joint j (0..5 = L1..R3) read off Φ_qᵀ (its rows of joints 1 and 2 of each arm
    hold the wrist relative to the base and to the elbow: no trigonometry), m."""
    if j == 0:
        return 0.0, 0.0
    if j == 3:
        return p[_A0], 0.0
    k = 0 if j < 3 else 3
    x0 = 0.0 if j < 3 else p[_A0]
    wx, wy = x0 + JT[6 * k + k + 1], -JT[6 * k + k]
    if j == k + 2:
        return wx, wy
    return wx - JT[6 * (k + 1) + k + 1], wy + JT[6 * (k + 1) + k]


try:  # numba is a dependency; without it the callers use the Python law
    import numba

    from controller.compiled import cache as _cache

    _cache.install()  # cached kernels notice changes of the code they call (cache.py)
    from numba.extending import register_jitable

    for _fn in formulas.JITABLE:
        register_jitable(_fn)
    AVAILABLE = True
except ImportError:  # pragma: no cover - exercised only in a broken install
    numba = None
    AVAILABLE = False


def _jit(fn, inline: str = "never"):
    """njit with cache=True, or without cache if numba finds no writable cache directory;
    called from another kernel, it is compiled for the argument types without their literal
    values (:func:`_unliteral_calls`); processes sharing the cache compile it once
    (cache.exclusive_compiles). inline="always": numba inlines it into every kernel that
    calls it, in its IR (the same arithmetic as written out there)."""
    try:
        d = numba.njit(cache=True, nogil=True, error_model="numpy", inline=inline)(fn)
    except RuntimeError as exc:  # "cannot cache function ...: no locator available"
        warnings.warn(f"numba cache unavailable ({exc}); compiling without cache", stacklevel=2)
        d = numba.njit(cache=False, nogil=True, error_model="numpy", inline=inline)(fn)
    return _cache.exclusive_compiles(_unliteral_calls(d))


def _unliteral_calls(d):
    """Type the calls to dispatcher d from other kernels by the types of their arguments, not
    their values. numba compiles a callee once for every distinct constant a caller passes
    (``_record(..., 0, -1, ...)`` is typed ``Literal[int](0), Literal[int](-1)``): 25 of the
    106 compilations of the kernels were such copies (numba 0.68, counted in the cache's
    index files), each a whole compile of the callee and its callees. The kernels' speed
    did not change measurably (docs/performance.md, "The test suite"). (numba's
    Dispatcher.get_call_template, not a public API; numba is pinned.)"""
    from numba.core import types

    generic = d.get_call_template

    def get_call_template(args, kws):
        return generic(tuple(types.unliteral(a) for a in args),
                       {k: types.unliteral(v) for k, v in kws.items()})  # fmt: skip

    d.get_call_template = get_call_template
    return d


def jit_all(ns, names: str, inline: str = "never") -> None:
    """Compile in place, where numba is available, the functions ns[name] of a module's
    namespace ns (its globals()) for each name of the white-space separated names (the
    kernels' callees are looked up there at compile time, so they get the compiled ones);
    inline as :func:`_jit`."""
    if AVAILABLE:
        for name in names.split():
            ns[name] = _jit(ns[name], inline)


jit_all(
    globals(),
    "_chain _arm_rows _jpos _rows_jac _m_dddq "
    "_jpos_jt _h0_terms _paper_route _solve _solve_sym3"
)
