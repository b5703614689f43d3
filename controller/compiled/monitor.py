"""Compiled per-step monitor of a run (numba; scalar twin of :mod:`controller.verdict`).

One call per integrator step, on the state after the step (``q`` read from ``qpos`` through
nine addresses, so the same function serves MuJoCo's qpos and the planner's q). It updates,
in the float64 state array ``st`` (layout ``S_*``):

* the ASC measure s_S of the monitored set (:func:`controller.asc.asc_sine`: the signed sine of
  the largest angle of the triangle of its three unactuated joints) and every sign change of
  it, with the crossing time interpolated linearly between the two steps and whether a
  neighbourhood was active at either of them (time windows, or the caller's flag for windows
  that depend on the state);
* the peaks of |P - P*|, |θb - θb*| and of the weld violation (position, rotation) computed
  from the arm joints: each hand frame (joint 3 plus b3 along link 3) against the object
  frame (P, θb), as MuJoCo's weld of the hand site P_L / P_R to the object site P measures it.

Geometry (parameter array layout ``P_*``) is the simulated plant's. No allocation per call.
"""

from __future__ import annotations

import math

from controller.compiled.chain import _wrap, jit_all
from controller.compiled.fast import CHECK_OK, state_check

__all__ = [
    "P_SIZE", "S_SIZE", "MAX_CROSSINGS", "CHECK_ASC", "monitor_step", "monitor_rows",
    "monitor_reset", "step_verdict", "verdict_calls", "passive_sine", "covered",
]

# parameter layout
P_A0, P_A1, P_A2, P_B3 = 0, 1, 2, 3
P_X0, P_Y0, P_TH0, P_VX, P_VY, P_W = 4, 5, 6, 7, 8, 9
P_J1, P_J2, P_J3 = 10, 11, 12
"""The three unactuated joints of the monitored set (0..5 = L1..R3), or -1: none."""
P_SIZE = 13

# state layout
S_PREV, S_PREV_T, S_PREV_IN = 0, 1, 2
"""Last measure, its time, and whether a neighbourhood was active then (NaN: no step yet)."""
S_N = 3
"""Number of sign changes so far."""
S_DEV_P, S_DEV_TH, S_WELD_P, S_WELD_R = 4, 5, 6, 7
"""Peaks: |P - P*| (m), |θb - θb*| (rad), weld position (m) and rotation (rad) violation."""
S_UNCOV_T = 8
"""Time of the first crossing no neighbourhood covered (NaN: none)."""
S_STEPS = 9
"""Number of monitored states."""
S_MIN_ABS = 10
"""Smallest |s_S| seen (how close the run came to the ASC), dimensionless."""
S_CROSS = 16
MAX_CROSSINGS = 64
"""Crossings kept (time, covered) from S_CROSS on; more are counted in S_N only."""
S_SIZE = S_CROSS + 2 * MAX_CROSSINGS


def _point(p, qpos, qadr, j):
    """(x, y) of joint j (0..5 = L1..R3) of the chain, m (q_i = qpos[qadr[i]])."""
    a1, a2 = p[P_A1], p[P_A2]
    k = 0 if j < 3 else 3
    bx = 0.0 if j < 3 else p[P_A0]
    r = j - k
    if r == 0:
        return bx, 0.0
    t1 = qpos[qadr[k]]
    x, y = bx + a1 * math.cos(t1), a1 * math.sin(t1)
    if r == 1:
        return x, y
    t12 = t1 + qpos[qadr[k + 1]]
    return x + a2 * math.cos(t12), y + a2 * math.sin(t12)


def passive_sine(p, qpos, qadr):
    """s_S of the state: (p2 - p1) × (p3 - p1) / (product of the two shorter sides)."""
    x1, y1 = _point(p, qpos, qadr, int(p[P_J1]))
    x2, y2 = _point(p, qpos, qadr, int(p[P_J2]))
    x3, y3 = _point(p, qpos, qadr, int(p[P_J3]))
    return _sine(x1, y1, x2, y2, x3, y3)


def _sine(x1, y1, x2, y2, x3, y3):
    """The signed sine of the largest angle of the triangle p1 p2 p3 (passive_sine)."""
    ux, uy, vx, vy = x2 - x1, y2 - y1, x3 - x1, y3 - y1
    cross = ux * vy - uy * vx
    d1, d2, d3 = math.hypot(ux, uy), math.hypot(vx, vy), math.hypot(x3 - x2, y3 - y2)
    longest = max(d1, max(d2, d3))
    if longest == d1:
        den = d2 * d3
    elif longest == d2:
        den = d1 * d3
    else:
        den = d1 * d2
    return cross / den if den > 0.0 else 0.0


def covered(win, t):
    """True if t lies in one of the closed intervals win (n, 2)."""
    for i in range(win.shape[0]):
        if win[i, 0] <= t and t <= win[i, 1]:
            return True
    return False


def _hand(p, qpos, qadr, k, xp, yp, tb, st):
    """The weld check of the arm whose first joint is k (0: L, 3: R) against the object frame
    (xp, yp, tb) into the peaks of st; returns its joints 2 and 3 as _point gives them."""
    a1, a2, b3 = p[P_A1], p[P_A2], p[P_B3]
    t1 = qpos[qadr[k]]
    t12 = t1 + qpos[qadr[k + 1]]
    t123 = t12 + qpos[qadr[k + 2]]
    x1, y1 = (0.0 if k == 0 else p[P_A0]) + a1 * math.cos(t1), a1 * math.sin(t1)
    x2, y2 = x1 + a2 * math.cos(t12), y1 + a2 * math.sin(t12)
    hx, hy = x2 + b3 * math.cos(t123), y2 + b3 * math.sin(t123)
    st[S_WELD_P] = max(st[S_WELD_P], math.hypot(hx - xp, hy - yp))
    off = 0.0 if k == 0 else math.pi
    st[S_WELD_R] = max(st[S_WELD_R], abs(_wrap(t123 - off - tb)))
    return x1, y1, x2, y2


def monitor_step(t, qpos, qadr, p, win, st, ext_active):
    """Monitor the state at time t (qpos[qadr[i]] = q_i); returns 1 if this step completed
    a crossing that no neighbourhood covers (the first one sets S_UNCOV_T), else 0.

    ext_active: the law's neighbourhood flag for this step when it depends on the state
    (ORed with the time windows win)."""
    a0 = p[P_A0]
    xp, yp, tb = qpos[qadr[6]], qpos[qadr[7]], qpos[qadr[8]]
    xs, ys, ths = p[P_X0] + p[P_VX] * t, p[P_Y0] + p[P_VY] * t, p[P_TH0] + p[P_W] * t
    st[S_DEV_P] = max(st[S_DEV_P], math.hypot(xp - xs, yp - ys))
    st[S_DEV_TH] = max(st[S_DEV_TH], abs(_wrap(tb - ths)))
    # the joints' points as _point computes them (joint 3's is the hand's before b3): each
    # cosine and sine once, for the weld check and the ASC measure
    xl1, yl1, xl2, yl2 = _hand(p, qpos, qadr, 0, xp, yp, tb, st)
    xr1, yr1, xr2, yr2 = _hand(p, qpos, qadr, 3, xp, yp, tb, st)
    st[S_STEPS] += 1.0
    if p[P_J1] < 0.0:
        return 0
    px = (0.0, xl1, xl2, a0, xr1, xr2)
    py = (0.0, yl1, yl2, 0.0, yr1, yr2)
    j1, j2, j3 = int(p[P_J1]), int(p[P_J2]), int(p[P_J3])
    m = _sine(px[j1], py[j1], px[j2], py[j2], px[j3], py[j3])
    active = ext_active or covered(win, t)
    st[S_MIN_ABS] = min(st[S_MIN_ABS], abs(m))
    hit = 0
    prev = st[S_PREV]
    if not math.isnan(prev) and prev != 0.0 and (m == 0.0 or (m > 0.0) != (prev > 0.0)):
        tp = st[S_PREV_T]
        tc = t if m == 0.0 else tp + (t - tp) * prev / (prev - m)
        ok = active or st[S_PREV_IN] != 0.0
        n = int(st[S_N])
        if n < MAX_CROSSINGS:
            st[S_CROSS + 2 * n] = tc
            st[S_CROSS + 2 * n + 1] = 1.0 if ok else 0.0
        st[S_N] = n + 1
        if not ok and math.isnan(st[S_UNCOV_T]):
            st[S_UNCOV_T] = tc
            hit = 1
    st[S_PREV], st[S_PREV_T], st[S_PREV_IN] = m, t, 1.0 if active else 0.0
    return hit


CHECK_ASC = 4
"""Code of :func:`step_verdict`: the step completed an ASC crossing no neighbourhood covered."""


def step_verdict(t, qpos, qvel, warn, qadr, limit, p, win, st, ext_active):
    """The health check (controller.compiled.fast.state_check: finite state, no MuJoCo
    warning, |P| <= limit) and then the monitor, in one call per step: CHECK_OK, a CHECK_*
    code of the health check, or CHECK_ASC for an uncovered crossing."""
    code = state_check(qpos, qvel, warn, qadr[6], qadr[7], limit)
    if code != CHECK_OK:
        return code
    if monitor_step(t, qpos, qadr, p, win, st, ext_active):
        return CHECK_ASC
    return CHECK_OK


def verdict_calls(ts, Q, V, warn, qadr, limit, p, win, st):
    """step_verdict at the times ts[k] on the states (Q[k], V[k]), k in order, as the compiled
    loops call it after every step; returns the number of steps whose code was not CHECK_OK
    (the loop of the verdict's timing, ``asc-testbed bench``: no Python per call)."""
    n = 0
    for k in range(ts.shape[0]):
        if step_verdict(ts[k], Q[k], V[k], warn, qadr, limit, p, win, st, False) != CHECK_OK:
            n += 1
    return n


def monitor_rows(t, rows, qadr, p, win, st):
    """monitor_step over states rows[i] (a 2D array, q_j = rows[i, qadr[j]]) at times t[i];
    returns the first row that completed an uncovered crossing, or -1."""
    for i in range(rows.shape[0]):
        if monitor_step(t[i], rows[i], qadr, p, win, st, False):
            return i
    return -1


def monitor_reset(st):
    """The state before the first step."""
    for i in range(st.shape[0]):
        st[i] = 0.0
    st[S_PREV] = math.nan
    st[S_UNCOV_T] = math.nan
    st[S_MIN_ABS] = math.inf


def warm_up() -> None:
    """Compile (or load from numba's cache) the monitor once per process, outside timings."""
    import numpy as np

    p = np.zeros(P_SIZE)
    p[P_J1:P_J3 + 1] = -1.0
    st = np.zeros(S_SIZE)
    monitor_reset(st)
    q = np.zeros(9)
    adr = np.arange(9, dtype=np.int64)
    win = np.zeros((0, 2))
    step_verdict(0.0, q, q, np.zeros(16, np.int32)[1::2], adr, 2.0, p, win, st, False)
    monitor_rows(np.zeros(1), np.zeros((1, 9)), adr, p, win, st)


jit_all(
    globals(),
    "_point _sine passive_sine _hand covered monitor_step step_verdict verdict_calls monitor_rows "
    "monitor_reset"
)
