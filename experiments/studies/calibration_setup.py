"""Helpers of the energy calibration: start-pose refit, neighbourhood definitions, references.

Used by :mod:`experiments.studies.calibrate`. For a system (b1, b2) and a start orientation θb0:
the start pose whose planned motion has the paper's ASC time and F0* = 50 N window
(:func:`fit_start`), the F0* whose threshold window is nearest the paper's wider window
(:func:`wide_threshold_F0`), the paper's |sin θ3R| < ε neighbourhood on the actual state
(:class:`StateWindowLaw`, :func:`eps_setup`) and the unmodified motion's torques
(:func:`plan_reference`).
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from controller.law import ASCLaw, LawOutput, planned_F0
from controller.params import PAPER_START, Scenario, SystemParams, TrajectoryParams
from controller.trajectory import PlannedMotion
from experiments.studies.find_start_pose import ROUNDING, features

__all__ = [
    "PAPER_NARROW_WINDOW",
    "PAPER_WIDE_WINDOW",
    "StateWindowLaw",
    "fit_start",
    "window_around",
    "wide_threshold_F0",
    "eps_setup",
    "plan_reference",
]

PAPER_WIDE_WINDOW = (2.64, 3.44)
"""The paper's wider neighbourhood, s."""
PAPER_NARROW_WINDOW = (2.84, 3.24)
"""The paper's F0* = 50 N neighbourhood, s."""

# Start poses of the family found by experiments/find_start_pose.py (README), used as first
# guesses of the refit: θb0 -> (x_p0, y_p0).
_FAMILY = {-0.05: (0.1636, 0.0611), 0.0: PAPER_START[:2], 0.35: (0.1357, -0.0325)}


class StateWindowLaw(ASCLaw):
    """The law with the neighbourhood |sin θ3R| < ε on the actual state (eq. 58's condition).

    ``windows`` (plan times where |sin θ3R*| < ε) is kept only for the planner's check that
    the planned ASC is covered and for the reference energy.
    """

    def __init__(self, scenario: Scenario, eps: float, windows: list[tuple[float, float]]):
        super().__init__(scenario, windows=windows)
        self.eps = float(eps)
        self._z: float | None = None

    def in_window(self, t: float) -> bool:
        """|sin θ3R| < ε at the state being evaluated; outside an evaluation, the plan window."""
        if self._z is None:
            return super().in_window(t)
        return abs(self._z) < self.eps

    def evaluate(self, t: float, thR, dthR) -> LawOutput:
        self._z = math.sin(float(thR[2]))
        try:
            return super().evaluate(t, thR, dthR)
        finally:
            self._z = None

def fit_start(
    system: SystemParams, theta_b0: float, elbows: tuple[int, int] = (1, 1)
) -> tuple[tuple[float, float, float], tuple[float, float, float] | None, bool]:
    """Start pose (x_p0, y_p0, θb0) whose planned motion has the paper's ASC time and window.

    Damped Gauss-Newton in (x_p0, y_p0) on the residuals (t_ASC, t0, t1) − (3.04, 2.84,
    3.24) s of ``find_start_pose.features`` (central differences, 10 µm), from the family's
    interpolated pose, rounded to 0.1 mm. Returns (start, (t_ASC, t0, t1) of its planned
    motion, ok), ok = all three within the paper's rounding (±5 ms).
    """
    keys = sorted(_FAMILY)
    guess = np.array([np.interp(theta_b0, keys, [_FAMILY[k][i] for k in keys]) for i in (0, 1)])
    traj = TrajectoryParams(elbows=elbows)
    target = np.array((3.04, *PAPER_NARROW_WINDOW))

    def res(xy: np.ndarray) -> np.ndarray | None:
        f = features(system, (xy[0], xy[1], theta_b0), elbows, traj, dt=0.001)
        return None if f is None else np.asarray(f) - target

    x, r = guess, res(guess)
    if r is None:  # the guess is off the family: best point of a ±20 mm grid (2 mm) around it
        grid = [guess + 0.002 * np.array(d) for d in itertools.product(range(-10, 11), repeat=2)]
        scored = [(float(rr @ rr), tuple(g)) for g in grid if (rr := res(g)) is not None]
        if scored:
            x = np.array(min(scored)[1])
            r = res(x)
    for _ in range(30):
        if r is None:
            break
        h = 1e-5
        cols = []
        for k in range(2):
            e = np.zeros(2)
            e[k] = h
            rp, rm = res(x + e), res(x - e)
            if rp is None or rm is None:
                break
            cols.append((rp - rm) / (2 * h))
        if len(cols) < 2:
            break
        step = np.linalg.lstsq(np.column_stack(cols), -r, rcond=None)[0]
        for damp in (1.0, 0.5, 0.25, 0.125):  # backtrack on the squared residual
            rn = res(x + damp * step)
            if rn is not None and rn @ rn < r @ r:
                x, r = x + damp * step, rn
                break
        else:
            break
        if np.max(np.abs(damp * step)) < 1e-6:
            break
    start = (round(float(x[0]), 4), round(float(x[1]), 4), float(theta_b0))
    f = features(system, start, elbows, traj, dt=0.0005)
    if f is None:  # rounding stepped over the edge of the feasible region: keep x
        start = (float(x[0]), float(x[1]), float(theta_b0))
        f = features(system, start, elbows, traj, dt=0.001)
    ok = f is not None and all(abs(a - b) <= ROUNDING for a, b in zip(f, target, strict=True))
    return start, f, ok


def window_around(t: np.ndarray, over: np.ndarray, g: np.ndarray, t_asc: float):
    """Edges (linear interpolation of g = 0) of the run of ``over`` that contains t_asc."""
    i = int(np.clip(np.searchsorted(t, t_asc), 1, len(t) - 1))
    if not over[i]:
        return None
    lo, hi = i, i
    while lo > 0 and over[lo - 1]:
        lo -= 1
    while hi < len(t) - 1 and over[hi + 1]:
        hi += 1
    if lo == 0 or hi == len(t) - 1:
        return None
    t0 = t[lo - 1] + (t[lo] - t[lo - 1]) * g[lo - 1] / (g[lo - 1] - g[lo])
    t1 = t[hi] + (t[hi + 1] - t[hi]) * g[hi] / (g[hi] - g[hi + 1])
    return float(t0), float(t1)


def wide_threshold_F0(scn: Scenario, t_asc: float) -> float:
    """F0*_w (N) whose threshold window on the planned motion is nearest [2.64, 3.44] s.

    Least squares on the two edges over F0* in [5, 50] N: a 0.25 N scan, then 0.01 N steps
    around its best (|F0| sampled every 0.5 ms and interpolated).
    """
    t = np.arange(2.0, 4.0, 0.0005)
    a = np.abs(planned_F0(scn, t))

    def c(F: float) -> float:
        w = window_around(t, a > F, F - a, t_asc)
        if w is None:
            return float("inf")
        return (w[0] - PAPER_WIDE_WINDOW[0]) ** 2 + (w[1] - PAPER_WIDE_WINDOW[1]) ** 2

    coarse = min(np.arange(5.0, 50.0, 0.25), key=c)
    fine = min(np.arange(coarse - 0.25, coarse + 0.25, 0.01), key=c)
    return round(float(fine), 2) if math.isfinite(c(fine)) else float("nan")


def eps_setup(scn: Scenario, edges: tuple[float, float], t_asc: float):
    """ε = mean |sin θ3R*| at the given plan times, and the plan window where |sin θ3R*| < ε."""
    plan = PlannedMotion(scn.system, scn.trajectory)
    eps = float(np.mean(np.abs(np.sin(plan.joints(np.array(edges))[0][:, 5]))))
    t = np.arange(0.0, scn.trajectory.duration, 0.0005)
    z = np.abs(np.sin(plan.joints(t)[0][:, 5]))
    w = window_around(t, z < eps, z - eps, t_asc)
    return eps, [w] if w is not None else []


def plan_reference(scn: Scenario, windows: list[tuple[float, float]]) -> tuple:
    """Torques and rates of the unmodified (planned) motion with L12-R1, zero in the windows."""
    law = ASCLaw(scn, windows=[])  # no neighbourhood: F0 of eq. 57, the planned torques
    plan = PlannedMotion(scn.system, scn.trajectory)
    t = plan.times(scn.sim.plan_timestep)
    qs, dqs, _ = plan.joints(t)
    inside = np.zeros(t.shape, bool)
    for a, b in windows:
        inside |= (t >= a) & (t <= b)
    tau = np.zeros((t.size, 3))
    for k in np.flatnonzero(~inside):
        tau[k] = law.evaluate(float(t[k]), qs[k, 3:6], dqs[k, 3:6]).tau
    return t, tau, dqs[:, list(law.S.indices)], ~inside
