"""Compiled analytic planner: the RK4 loop of :func:`controller.planner.simulate` around the
law kernel, in one numba call (no Python per law call).

``plan_loop`` does exactly what the Python loop does: at each grid point t_k the law at the
state y (its output is the sample: row k of ``rows``, the kernel buffer's first BUF_OUT
floats), the per-call peaks, the per-step monitor on the sample's chain state with the law's
neighbourhood flag, then the three other RK4 stages (each a law call, into the peaks) and
y ← y + dt/6 (k1 + 2 k2 + 2 k3 + k4), with ẏ = (θ̇R, θ̈R) and θ̈R = α + α̂ (the accelerations the
law realises, buf[BUF_DDQ + 3 .. 5]).

It stops early and returns a code where the Python loop would do something else:
LOOP_UNCOVERED (the monitor found an uncovered crossing; the caller writes the same error),
LOOP_NOT_FINITE (the state after a step), or LOOP_KERNEL (the kernel returned a non-OK status:
an error of the law or a case only the Python law answers); for LOOP_KERNEL the planner
integrates the whole run again with the Python law, so its errors and results are the Python
law's own. tests/test_planner.py compares both loops.
"""

from __future__ import annotations

import math

from controller.compiled import fast
from controller.compiled import monitor as cm

__all__ = ["LOOP_OK", "LOOP_UNCOVERED", "LOOP_NOT_FINITE", "LOOP_KERNEL", "plan_loop"]

LOOP_OK, LOOP_UNCOVERED, LOOP_NOT_FINITE, LOOP_KERNEL = 0, 1, 2, 3


def _stage(t, y, p, win, buf, stats, kk):
    """One law call at (t, y): the peaks, kk = ẏ; returns the kernel's status."""
    st = fast._law(t, y[0], y[1], y[2], y[3], y[4], y[5], p, win, buf)
    if st != fast.STATUS_OK:
        return st
    fast.call_peaks(buf, stats, int(p[fast._NTAU]))
    for i in range(3):
        kk[i] = y[3 + i]
        kk[3 + i] = buf[fast.BUF_DDQ + 3 + i]
    return st


def plan_loop(t_grid, dt, y, p, win, buf, rows, stats, mp, mwin, mst, qadr, verdict):
    """The loop (module text); y (6,) is updated in place. Returns (code, n): n samples in
    rows."""
    n = t_grid.shape[0]
    k1 = y.copy()
    k2 = y.copy()
    k3 = y.copy()
    k4 = y.copy()
    ys = y.copy()
    for k in range(n):
        t = t_grid[k]
        if _stage(t, y, p, win, buf, stats, k1) != fast.STATUS_OK:
            return LOOP_KERNEL, k
        for j in range(fast.BUF_OUT):
            rows[k, j] = buf[j]
        q = buf[fast.BUF_Q:fast.BUF_Q + 9]
        if cm.monitor_step(t, q, qadr, mp, mwin, mst, buf[fast.BUF_IN] != 0.0) and verdict:
            return LOOP_UNCOVERED, k + 1
        if k == n - 1:
            return LOOP_OK, k + 1
        for i in range(6):
            ys[i] = y[i] + 0.5 * dt * k1[i]
        if _stage(t + 0.5 * dt, ys, p, win, buf, stats, k2) != fast.STATUS_OK:
            return LOOP_KERNEL, k + 1
        for i in range(6):
            ys[i] = y[i] + 0.5 * dt * k2[i]
        if _stage(t + 0.5 * dt, ys, p, win, buf, stats, k3) != fast.STATUS_OK:
            return LOOP_KERNEL, k + 1
        for i in range(6):
            ys[i] = y[i] + dt * k3[i]
        if _stage(t + dt, ys, p, win, buf, stats, k4) != fast.STATUS_OK:
            return LOOP_KERNEL, k + 1
        finite = True
        for i in range(6):
            y[i] = y[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            finite = finite and math.isfinite(y[i])
        if not finite:
            return LOOP_NOT_FINITE, k + 1
    return LOOP_OK, n


if fast.AVAILABLE:
    _stage = fast._jit(_stage)
    plan_loop = fast._jit(plan_loop)
