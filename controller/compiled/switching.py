r"""Compiled law of method "switch" (controller/methods/switching.py): the hand-over between
non-redundant sets by their conditioning, with hysteresis (numba; numpy only, no MuJoCo).

At the chain state in the buffer (q, q̇, q̈ of the PD command) it does what
``SwitchLaw.evaluate`` does:

* c_S = σ_min / σ_max of the scaled 9 x 9 matrix Ã = D_r [B_S | Φ_qᵀ] D_c
  (controller/conditioning.py), by one-sided Jacobi on its columns (:func:`inverse_condition`;
  the singular values are the column norms when the columns are orthogonal);
* the selection: on the nominal set while c ≥ c_off, else to the candidate with the largest c
  (ties: the later one) if it has c ≥ c_on; back to the nominal set when its c > c_on; away
  from a candidate whose c < c_off; no candidate with c ≥ c_on is an error (a status, the
  Python law raises its ActuationError);
* the torques of the active set: the paper's route with F0 of eq. 57 for L1-L2-R1, else the
  9 x 9 solve of [B_S | Φ_qᵀ] [τ_S; λ] = M q̈ + h; in the union layout of the law's motors;
* each switch an event row (t, from, to, c_from, c_to, τ_new − τ_old per motor) in the
  buffer's event area, the active set in buf[BUF_SET] (kept from call to call), c in
  buf[BUF_COND]; FastLaw.sync hands both to the Python law.

Table in the tail of p at p[_OMETH]: the number of sets (the nominal first, then the
candidates), c_off, c_on, then per set SET_SIZE floats: its joints' rows of q (3), their
columns in the union (3), 1.0 for L1-L2-R1.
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

__all__ = ["SET_SIZE", "STATUS_NO_CANDIDATE", "STATUS_SINGULAR", "STATUS_EVENTS",
           "switch_law", "inverse_condition"]  # fmt: skip

SET_SIZE = 7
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
RESET_CALLS = 10000.0
"""Calls after which a set's warm start V is reset to the identity (no drift of V)."""


def inverse_condition(p, k, JT, A, buf):
    """c of set k (σ_min / σ_max of Ã) with Φ_qᵀ = JT; A: 81 floats of scratch.

    One-sided Jacobi on B = Ã V, V the right singular vectors of the set's previous call
    (the identity at the first call and every RESET_CALLS calls): B's columns are nearly
    orthogonal already, so one or two sweeps finish (the singular values are those of Ã, V
    being orthogonal, to round-off: 1e-15 relative, against LAPACK in the tests)."""
    o = int(p[_OMETH]) + 3 + SET_SIZE * k
    ell = p[_A1] + p[_A2]
    T = buf[_AT:_AT + 81]
    for r in range(9):
        rs = 1.0 if (r == 6 or r == 7) else 1.0 / ell
        for c in range(3):
            T[9 * r + c] = 0.0
        for c in range(6):
            cs = ell if (c == 2 or c == 5) else 1.0
            T[9 * r + 3 + c] = JT[6 * r + c] * rs * cs
    for c in range(3):
        T[9 * int(p[o + c]) + c] = 1.0  # (1/ℓ) · 1 · ℓ: a joint row, a torque column
    V = buf[BUF_SWV + 81 * k:BUF_SWV + 81 * (k + 1)]
    fi = BUF_SWV + 81 * MAX_SETS + k
    if buf[fi] == 0.0 or buf[fi] >= RESET_CALLS:
        for i in range(81):
            V[i] = 1.0 if i % 10 == 0 else 0.0
        buf[fi] = 0.0
    buf[fi] += 1.0
    for r in range(9):  # A = T V
        for c in range(9):
            acc = 0.0
            for m in range(9):
                acc += T[9 * r + m] * V[9 * m + c]
            A[9 * r + c] = acc
    for _sweep in range(60):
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
        if not rotated:
            break
    smin, smax = math.inf, 0.0
    for c in range(9):
        acc = 0.0
        for r in range(9):
            acc += A[9 * r + c] * A[9 * r + c]
        s = math.sqrt(acc)
        smin = min(smin, s)
        smax = max(smax, s)
    return smin / smax if smax > 0.0 else 0.0


def _solve_set(p, k, buf, b, JT, out):
    """Torques of set k in the union layout (out, p[_NTAU] slots) and λ into buf; True if
    finite. b = M q̈ + h (unchanged)."""
    o = int(p[_OMETH]) + 3 + SET_SIZE * k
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
    else:
        A, r = buf[_MAT:_MAT + 81], buf[_RHS:_RHS + 9]
        for a in range(9):
            for c in range(3):
                A[9 * a + c] = 0.0
            for c in range(6):
                A[9 * a + 3 + c] = JT[6 * a + c]
            r[a] = b[a]
        for c in range(3):
            A[9 * int(p[o + c]) + c] = 1.0
        _solve(A, r, 9)
        for c in range(3):
            out[int(p[o + 3 + c])] = r[c]
        for c in range(6):
            buf[BUF_LAM + c] = r[3 + c]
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
        c = inverse_condition(p, k, JT, A, buf)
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
    act = int(buf[BUF_SET])
    A = buf[_MAT:_MAT + 81]
    c_act = inverse_condition(p, act, JT, A, buf)
    st, c = STATUS_OK, c_act
    if act == 0:
        if c_act < c_off:
            st, c = _switch(t, p, buf, b, JT, 0, c_act, -1)
    else:
        c_nom = inverse_condition(p, 0, JT, A, buf)
        if c_nom > c_on:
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


jit_all(globals(), "inverse_condition _solve_set _record _switch switch_law")
