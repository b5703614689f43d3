r"""Compiled law of method "switch" (controller/methods/switching.py): the hand-over between
non-redundant sets by their conditioning, with hysteresis (numba; numpy only, no MuJoCo).

At the chain state in the buffer (q, q̇, q̈ of the PD command) it does what
``SwitchLaw.evaluate`` does:

* c_S = σ_min / σ_max of the scaled 9 x 9 matrix Ã = D_r [B_S | Φ_qᵀ] D_c
  (controller/conditioning.py), by one-sided Jacobi on its columns (:func:`inverse_condition`;
  the singular values are the column norms when the columns are orthogonal), warm-started
  from the set's previous right singular vectors V and stopped as soon as a bound certifies
  σ_min and σ_max to CERT_TOL (:func:`_certify`; see "The measure's cost" below);
* the selection: on the nominal set while c ≥ c_off, else to the candidate with the largest c
  (ties: the later one) if it has c ≥ c_on; back to the nominal set when its c > c_on; away
  from a candidate whose c < c_off; no candidate with c ≥ c_on is an error (a status, the
  Python law raises its ActuationError);
* the torques of the active set: the paper's route with F0 of eq. 57 for L1-L2-R1, else the
  solve of [B_S | Φ_qᵀ] [τ_S; λ] = M q̈ + h (its 6 rows off S give λ, a 6 x 6 solve, then τ_S
  from the rows of S); in the union layout of the law's motors;
* each switch an event row (t, from, to, c_from, c_to, τ_new − τ_old per motor) in the
  buffer's event area, the active set in buf[BUF_SET] (kept from call to call), c in
  buf[BUF_COND]; FastLaw.sync hands both to the Python law.

Table in the tail of p at p[_OMETH]: the number of sets (the nominal first, then the
candidates), c_off, c_on, the measure (0.0: certified, the default; 1.0: the full Jacobi of
every set at every call, as before issue 28, kept as the reference of the tests), then per set
SET_SIZE floats: its joints' rows of q (3), their columns in the union (3), 1.0 for L1-L2-R1.

The measure's cost (issue 28). The decisions need c only against c_off, c_on and the other
candidates; the output needs c of the active set. So, with the default measure:

* the active set's c is the warm Jacobi's, but the sweeps stop at the first point where the
  off-diagonal dot products g_ij = b_iᵀ b_j of B = Ã V (d_i = ‖b_i‖², H = BᵀB = D + E)
  bound the extreme eigenvalues of H by the Kato-Temple inequality: with ρ = d_min,
  r² = Σ_j g_min,j² and β = d_(2) − ‖E‖_F ≤ λ_2(H) (Weyl), ρ − r²/(β − ρ) ≤ λ_min ≤ ρ; with
  ρ = d_max, r² = Σ_j g_max,j², α = d_(8) + ‖E‖_F ≥ λ_8, ρ ≤ λ_max ≤ ρ + r²/(ρ − α). c =
  √(d_min / d_max) as before, accepted when the bracket's relative width is ≤ CERT_TOL. After
  a step of RK4 stage (V rotated by ~1e-5 rad) one sweep is enough (before: until no pair
  rotated, three sweeps); at the repeated stages (RK4's second and third, the fourth and the
  next step's first) none;
* while away from the nominal set, c_nom only decides "c_nom > c_on": its upper bound
  ‖Ã x‖ / ‖Ã y‖ (x, y: the nominal set's last minimal and maximal right singular vectors;
  σ_min ≤ ‖Ã x‖ / ‖x‖ and σ_max ≥ ‖Ã y‖ / ‖y‖ for any x, y), with a margin of 1e-13 for
  rounding, settles it without a Jacobi while it is below c_on (:func:`_upper_bound`);
* where a threshold is near (|c − θ| ≤ (2 w + BAND) c, w the bracket's relative width), and
  for every candidate at a switch, c is the Jacobi run to the end (the old stopping rule).

So every decision is the one the full Jacobi makes: outside the band the certified c and the
full Jacobi's are on the same side of the threshold (they differ by at most w plus the
rounding of Ã V, ≈ 9 ε ‖Ã‖_F / σ_min, as LAPACK's own bound); inside it the Jacobi decides,
from the set's warm V (its value equal to the old kernel's to round-off, 1e-14, not bit for
bit). tests/test_switch_conditioning.py and experiments/studies/switch_conditioning.py: the
same event times, active sets and torques (bit for bit) on every switch scenario of the tests
and the defaults. The output c equals LAPACK's to 1e-12 relative (measured 1e-13).
"""

from __future__ import annotations

import math

from controller.compiled.chain import (
    _A1,
    _A2,
    _A3,
    _NTAU,
    _OMETH,
    BUF_COND,
    BUF_DDQ,
    BUF_EVENTS,
    BUF_LAM,
    BUF_SET,
    BUF_SWV,
    BUF_TAU,
    BUF_WORK,
    EVENT_SIZE,
    MAX_EVENTS,
    MAX_SETS,
    STATUS_OK,
    _h0_terms,
    _paper_route,
    _rows_jac,
    _solve,
    jit_all,
)

__all__ = ["SET_SIZE", "HEAD", "CERT_TOL", "STATUS_NO_CANDIDATE", "STATUS_SINGULAR",
           "STATUS_EVENTS", "switch_law", "inverse_condition"]  # fmt: skip

SET_SIZE = 7
HEAD = 4
"""The table's head: the number of sets, c_off, c_on, the measure."""
CERT_TOL = 1e-13
"""Relative width of the certified bracket of c at which the Jacobi sweeps stop."""
PARTIAL_SWEEPS = 1
"""Sweeps of the extremes' pairs only before full sweeps (module text)."""
W_MIN = 1e-15
"""The smallest width reported by a certificate (the rounding of c itself)."""
BAND = 1e-12
"""Relative distance to a threshold within which c is the Jacobi's run to the end (it covers the
bracket's width and the rounding of Ã V, ≈ 9 ε ‖Ã‖_F / σ_min ≤ 3e-13 for c ≥ 0.001)."""
MARGIN = 1e-13
"""Relative margin of the upper bound of c_nom (rounding of Ã x, ‖x‖; V's orthogonality)."""
STATUS_NO_CANDIDATE = 8
"""The active set's c < c_off and no candidate has c ≥ c_on (the Python law raises)."""
STATUS_SINGULAR = 9
"""A torque solve has no finite solution (the Python law raises)."""
STATUS_EVENTS = 10
"""More than MAX_EVENTS switches in one run (chattering; the run stops with an error)."""

_MAT = BUF_WORK + 63
"""Scratch: the 9 x 9 matrix (81), its right-hand side (9), two torque vectors (6 each)."""
_RHS = _MAT + 81
_TAU_A, _TAU_B = _RHS + 9, _RHS + 15
_AT = _TAU_B + 6
"""Ã of the set being measured (81)."""
_D = _AT + 81
"""The squared column norms d_i of B = Ã V (9)."""
_EXT = BUF_SWV + 82 * MAX_SETS
"""Per set: the columns of V of its smallest and largest singular value at its last measure."""
RESET_CALLS = 10000.0
"""Calls after which a set's warm start V is reset to the identity (no drift of V)."""


def _scaled(p, k, JT, T):
    """Ã of set k into T (81, row-major) from Φ_qᵀ = JT (controller/conditioning.py)."""
    o = int(p[_OMETH]) + HEAD + SET_SIZE * k
    ell = p[_A1] + p[_A2]
    for r in range(9):
        rs = 1.0 if (r == 6 or r == 7) else 1.0 / ell
        for c in range(3):
            T[9 * r + c] = 0.0
        for c in range(6):
            cs = ell if (c == 2 or c == 5) else 1.0
            T[9 * r + 3 + c] = JT[6 * r + c] * rs * cs
    for c in range(3):
        T[9 * int(p[o + c]) + c] = 1.0  # (1/ℓ) · 1 · ℓ: a joint row, a torque column


def _certify(A, d):
    """(relative width of the bracket of c, c = √(d_min / d_max), i_min, i_max) from the
    columns b_i of A (9 x 9): the Kato-Temple bounds of the module text on H = AᵀA; width
    inf where they do not apply (β ≤ d_min or α ≥ d_max: clustered extremes)."""
    for c in range(9):
        acc = 0.0
        for r in range(9):
            acc += A[9 * r + c] * A[9 * r + c]
        d[c] = acc
    imin, imax = 0, 0
    for c in range(1, 9):
        if d[c] < d[imin]:
            imin = c
        if d[c] >= d[imax]:
            imax = c
    e2 = rmin = rmax = 0.0
    for i in range(8):
        for j in range(i + 1, 9):
            g = 0.0
            for r in range(9):
                g += A[9 * r + i] * A[9 * r + j]
            e2 += 2.0 * g * g
            if i == imin or j == imin:
                rmin += g * g
            if i == imax or j == imax:
                rmax += g * g
    dmin, dmax = d[imin], d[imax]
    if not dmax > 0.0:
        return math.inf, 0.0, imin, imax
    d2, d8 = math.inf, -math.inf  # the second smallest and second largest d
    for c in range(9):
        if c != imin and d[c] < d2:
            d2 = d[c]
        if c != imax and d[c] > d8:
            d8 = d[c]
    en = math.sqrt(e2)
    beta, alpha = d2 - en, d8 + en
    c_hi = math.sqrt(dmin / dmax)
    if not (beta > dmin and alpha < dmax):
        return math.inf, c_hi, imin, imax
    lo = max(dmin - rmin / (beta - dmin), 0.0)
    hi = dmax + rmax / (dmax - alpha)
    w = max((c_hi - math.sqrt(lo / hi)) / c_hi, W_MIN) if c_hi > 0.0 else math.inf
    return w, c_hi, imin, imax


def _rotate(A, V, i, j, a, b, g):
    """The Jacobi rotation of columns i < j of A (9 x 9, row-major) and of V that makes A's
    orthogonal: a, b their squared norms, g their inner product (≠ 0); returns t, the
    tangent of its angle (the squared norms become a − t g and b + t g).

    Inlined into its callers by numba (``inline="always"``, in numba's IR: the same
    arithmetic as written out there, and as fast: :func:`inverse_condition` over the plan's
    states 150 µs apart 1.34 against 1.33 µs written out, 1.52 as a plain call; an earlier
    build with the rotation as a call measured 3.64 against 2.56 µs; throw-away numba loops,
    2026-12-25, docs/performance.md)."""
    zeta = (b - a) / (2.0 * g)
    t = math.copysign(1.0, zeta) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
    cs = 1.0 / math.sqrt(1.0 + t * t)
    sn = cs * t
    for r in range(9):
        x, y = A[9 * r + i], A[9 * r + j]
        A[9 * r + i] = cs * x - sn * y
        A[9 * r + j] = sn * x + cs * y
        x, y = V[9 * r + i], V[9 * r + j]
        V[9 * r + i] = cs * x - sn * y
        V[9 * r + j] = sn * x + cs * y
    return t


def _partial_sweep(A, V, d, imin, imax):
    """The Jacobi rotations of the pairs that hold column imin or imax (15 of the 36), first
    (imin, j) for every j, then (imax, j) for j ≠ imin: what the certificate needs (the
    residuals of the extremes); the others only enter ‖E‖_F. Each rotation of columns i < j
    of A (and of V) makes them orthogonal, with their squared norms d_i, d_j updated (d_i − t
    g, d_j + t g); none where |g| ≤ 1e-15 √(d_i d_j)."""
    for half in range(2):
        e = imin if half == 0 else imax
        for o in range(9):
            if o == e or (half == 1 and o == imin):
                continue
            i, j = min(e, o), max(e, o)
            g = 0.0
            for r in range(9):
                g += A[9 * r + i] * A[9 * r + j]
            a, b = d[i], d[j]
            if g == 0.0 or abs(g) <= 1e-15 * math.sqrt(a * b):
                continue
            t = _rotate(A, V, i, j, a, b, g)
            d[i], d[j] = a - t * g, b + t * g


def inverse_condition(p, k, JT, A, buf, strict):
    """(c, w): c of set k (σ_min / σ_max of Ã) with Φ_qᵀ = JT, and the relative width w of its
    certified bracket (0.0: the Jacobi ran to the end); A: 81 floats of scratch.

    One-sided Jacobi on B = Ã V, V the right singular vectors of the set's previous call
    (the identity at the first call and every RESET_CALLS calls): B's columns are nearly
    orthogonal already. With strict, the sweeps run until no pair rotates (the singular values
    are those of Ã, V being orthogonal, to round-off: 1e-15 relative against LAPACK in the
    tests); else they stop at the first certificate of width ≤ CERT_TOL (:func:`_certify`)."""
    T = buf[_AT:_AT + 81]
    _scaled(p, k, JT, T)
    V = buf[BUF_SWV + 81 * k:BUF_SWV + 81 * (k + 1)]
    fi = BUF_SWV + 81 * MAX_SETS + k
    if buf[fi] == 0.0 or buf[fi] >= RESET_CALLS:
        for i in range(81):
            V[i] = 1.0 if i % 10 == 0 else 0.0
        buf[fi] = 0.0
    buf[fi] += 1.0
    for r in range(9):  # A = T V over the 27 non-zero entries of T (the same sums)
        for c in range(9):
            A[9 * r + c] = 0.0
        for m in range(9):
            tv = T[9 * r + m]
            if tv != 0.0:
                for c in range(9):
                    A[9 * r + c] += tv * V[9 * m + c]
    d = buf[_D:_D + 9]
    w = 0.0
    for sweep in range(60):
        if not strict:
            w, c_cert, imin, imax = _certify(A, d)
            if w <= CERT_TOL:
                buf[_EXT + 2 * k], buf[_EXT + 2 * k + 1] = imin, imax
                return c_cert, w
            if sweep < PARTIAL_SWEEPS:
                _partial_sweep(A, V, d, imin, imax)
                continue
        rotated = False
        for i in range(8):
            for j in range(i + 1, 9):
                a = b = g = 0.0
                for r in range(9):
                    x, y = A[9 * r + i], A[9 * r + j]
                    a += x * x
                    b += y * y
                    g += x * y
                if g == 0.0 or abs(g) <= 1e-15 * math.sqrt(a * b):
                    continue
                rotated = True
                _rotate(A, V, i, j, a, b, g)
        if not rotated:
            break
    smin, smax = math.inf, 0.0
    imin = imax = 0
    for c in range(9):
        acc = 0.0
        for r in range(9):
            acc += A[9 * r + c] * A[9 * r + c]
        s = math.sqrt(acc)
        if s < smin:
            smin, imin = s, c
        if s >= smax:
            smax, imax = s, c
    buf[_EXT + 2 * k], buf[_EXT + 2 * k + 1] = imin, imax
    return (smin / smax if smax > 0.0 else 0.0), 0.0


def _upper_bound(p, k, JT, buf):
    """An upper bound of c of set k from its last extreme right singular vectors x, y (columns
    of its V): (‖Ã x‖ / ‖x‖ + MARGIN ‖Ã y‖ / ‖y‖) / (‖Ã y‖ / ‖y‖) (1 + MARGIN); inf before the
    set's first measure."""
    fi = BUF_SWV + 81 * MAX_SETS + k
    if buf[fi] == 0.0:
        return math.inf
    T = buf[_AT:_AT + 81]
    _scaled(p, k, JT, T)
    V = BUF_SWV + 81 * k
    ix, iy = int(buf[_EXT + 2 * k]), int(buf[_EXT + 2 * k + 1])
    nx = ny = ax = ay = 0.0
    for m in range(9):
        nx += buf[V + 9 * m + ix] * buf[V + 9 * m + ix]
        ny += buf[V + 9 * m + iy] * buf[V + 9 * m + iy]
    for r in range(9):
        u = w = 0.0
        for m in range(9):
            u += T[9 * r + m] * buf[V + 9 * m + ix]
            w += T[9 * r + m] * buf[V + 9 * m + iy]
        ax += u * u
        ay += w * w
    smin, smax = math.sqrt(ax / nx), math.sqrt(ay / ny)
    if not smax > 0.0:
        return math.inf
    return (smin + MARGIN * smax) / smax * (1.0 + MARGIN)


def _measure(p, k, JT, A, buf, strict, theta):
    """c of set k, by the Jacobi run to the end where theta (a threshold) lies within the
    certified bracket (module text)."""
    c, w = inverse_condition(p, k, JT, A, buf, strict)
    if w > 0.0 and abs(c - theta) <= (2.0 * w + BAND) * c:
        c, w = inverse_condition(p, k, JT, A, buf, True)
    return c


def _solve_set(p, k, buf, b, JT, out):
    """Torques of set k in the union layout (out, p[_NTAU] slots) and λ into buf; True if
    finite. b = M q̈ + h (unchanged)."""
    o = int(p[_OMETH]) + HEAD + SET_SIZE * k
    n = int(p[_NTAU])
    for i in range(n):
        out[i] = 0.0
    if p[o + 6] != 0.0:  # L1-L2-R1: the paper's route with F0 of eq. 57
        K1, K2, K3, K0, z = _h0_terms(p, buf)
        if z == 0.0:
            return False
        dd = BUF_DDQ
        H0 = K1 * buf[dd + 3] + K2 * buf[dd + 4] + K3 * buf[dd + 5] + K0
        _paper_route(p, H0 / (p[_A2] * p[_A3] * z), buf)
        for c in range(3):
            out[int(p[o + 3 + c])] = buf[BUF_TAU + c]
    else:  # [B_S | Φ_qᵀ] [τ; λ] = b: the 6 rows off S hold λ alone (J_p λ = b_p, 6 x 6),
        # then τ_c = b_c − (Φ_qᵀ λ)_c on the rows of S
        A, r = buf[_MAT:_MAT + 36], buf[_RHS:_RHS + 6]
        a0, a1, a2 = int(p[o]), int(p[o + 1]), int(p[o + 2])
        m = 0
        for a in range(9):
            if a != a0 and a != a1 and a != a2:
                for c in range(6):
                    A[6 * m + c] = JT[6 * a + c]
                r[m] = b[a]
                m += 1
        _solve(A, r, 6)
        for c in range(6):
            buf[BUF_LAM + c] = r[c]
        for c in range(3):
            row = int(p[o + c])
            acc = b[row]
            for j in range(6):
                acc -= JT[6 * row + j] * r[j]
            out[int(p[o + 3 + c])] = acc
    for i in range(n):
        if not math.isfinite(out[i]):
            return False
    for c in range(6):
        if not math.isfinite(buf[BUF_LAM + c]):
            return False
    return True


def _record(t, p, buf, b, JT, old, new, c_old, c_new):
    """The event of a switch old → new at this state (both solved), then active = new;
    returns STATUS_OK, STATUS_SINGULAR or STATUS_EVENTS."""
    ta, tb = buf[_TAU_A:_TAU_A + 6], buf[_TAU_B:_TAU_B + 6]
    if not _solve_set(p, old, buf, b, JT, ta) or not _solve_set(p, new, buf, b, JT, tb):
        return STATUS_SINGULAR
    m = int(buf[BUF_EVENTS])
    if m >= MAX_EVENTS:
        return STATUS_EVENTS
    e = BUF_EVENTS + 1 + EVENT_SIZE * m
    buf[e], buf[e + 1], buf[e + 2], buf[e + 3], buf[e + 4] = t, old, new, c_old, c_new
    for i in range(6):
        buf[e + 5 + i] = tb[i] - ta[i] if i < int(p[_NTAU]) else 0.0
    buf[BUF_EVENTS] = m + 1
    buf[BUF_SET] = new
    return STATUS_OK


def _switch(t, p, buf, b, JT, act, c_act, skip):
    """To the best candidate (not the nominal set 0, not skip); returns (status, c)."""
    ns = int(p[int(p[_OMETH])])
    c_on = p[int(p[_OMETH]) + 2]
    A = buf[_MAT:_MAT + 81]
    best, c_best = -1, 0.0
    for k in range(1, ns):
        if k == skip:
            continue
        c, _ = inverse_condition(p, k, JT, A, buf, True)
        if best < 0 or c >= c_best:
            best, c_best = k, c
    if best < 0 or c_best < c_on:
        return STATUS_NO_CANDIDATE, c_best
    return _record(t, p, buf, b, JT, act, best, c_act, c_best), c_best


def switch_law(t, p, buf):
    """Select the active set and solve its torques at the chain state in buf (module text);
    fills τ (union layout), λ, F0 = F0_raw, BUF_SET, BUF_COND; returns a status."""
    W = BUF_WORK
    b, JT = buf[W:W + 9], buf[W + 9:W + 63]
    _rows_jac(p, buf, b, JT)
    om = int(p[_OMETH])
    c_off, c_on = p[om + 1], p[om + 2]
    strict = p[om + 3] != 0.0
    act = int(buf[BUF_SET])
    A = buf[_MAT:_MAT + 81]
    c_act = _measure(p, act, JT, A, buf, strict, c_off)
    st, c = STATUS_OK, c_act
    if act == 0:
        if c_act < c_off:
            st, c = _switch(t, p, buf, b, JT, 0, c_act, -1)
    else:
        back, c_nom = False, 0.0
        if strict or _upper_bound(p, 0, JT, buf) >= c_on:  # else c_nom < c_on for certain
            c_nom = _measure(p, 0, JT, A, buf, strict, c_on)
            back = c_nom > c_on
        if back:
            st, c = _record(t, p, buf, b, JT, act, 0, c_act, c_nom), c_nom
        elif c_act < c_off:
            st, c = _switch(t, p, buf, b, JT, act, c_act, act)
    if st != STATUS_OK:
        return st
    tau = buf[_TAU_A:_TAU_A + 6]
    if not _solve_set(p, int(buf[BUF_SET]), buf, b, JT, tau):
        return STATUS_SINGULAR
    for i in range(int(p[_NTAU])):
        buf[BUF_TAU + i] = tau[i]
    buf[BUF_COND] = c
    return STATUS_OK


jit_all(globals(), "_rotate", inline="always")
jit_all(globals(), "_scaled _certify _partial_sweep inverse_condition _upper_bound "
        "_measure _solve_set _record _switch switch_law")
