"""The analytic planner: the modified motion integrated without MuJoCo (paper, section 8).

The law is integrated in the independent coordinates θR with classical RK4 at the scenario's
timestep; the samples are the law's first RK4 stage at each grid point, so a sample holds
exactly the torques the law commands in that state. The run starts on the planned motion.
"""

from __future__ import annotations

import numpy as np

from controller.asc import all_crossings, asc_measure
from controller.errors import TestbedError
from controller.law import ASCLaw, LawOutput
from controller.params import Scenario
from controller.result import RunResult
from controller.trajectory import PlannedMotion

__all__ = ["simulate", "planned_asc_times", "unprotected_asc_error", "actual_asc_error"]


def planned_asc_times(scenario: Scenario, sets=None) -> dict[str, list[float]]:
    """ASC crossing times of the actuation sets (default: all 20) on the planned motion, s."""
    from controller.actuation import NONREDUNDANT_SETS

    plan = PlannedMotion(scenario.system, scenario.trajectory)
    t = plan.times(min(scenario.sim.plan_timestep, 0.01))
    return all_crossings(
        scenario.system, t, lambda tt: plan.joints(tt)[0], sets or NONREDUNDANT_SETS
    )


def _active_asc(scenario: Scenario, law: ASCLaw) -> list[float]:
    if law.S.redundant:
        return []
    return planned_asc_times(scenario, (law.S,))[law.S.name]


def unprotected_asc_error(
    law: ASCLaw, t_asc: list[float], tau: np.ndarray, t_last: float | None = None
) -> str | None:
    """The error text for an ASC of the planned motion that no neighbourhood covers, or None.

    There the torques the motion requires are unbounded (they grow like 1/sin θ3R), so the
    run's torques near that time are not a result, whatever their sampled peak.
    """
    bare = [ta for ta in t_asc if not law.in_window(ta) and (t_last is None or ta <= t_last)]
    if not bare:
        return None
    peak = float(np.max(np.abs(tau))) if tau.size else float("nan")
    return (
        f"ASC of {law.S.name} at t = {bare[0]:.4f} s on the planned motion with no "
        f"neighbourhood (method {law.ctrl.method!r}): the required torques are unbounded "
        f"(sampled peak |tau| = {peak:.4g} N m)"
    )


def actual_asc_error(
    law: ASCLaw, t: np.ndarray, q: np.ndarray, in_window: np.ndarray, tau: np.ndarray
) -> str | None:
    """The error text for an ASC that the run's actual state crosses outside every
    neighbourhood, or None.

    The neighbourhoods are placed around the ASCs of the *planned* motion, but the chain
    deviates from the plan (the paper's method lets it sag), so its actual crossing of the
    ASC (a sign change of det [B_S | Φ_qᵀ] between two samples) can move out of the window;
    there the torques are unbounded again however the sampled peak looks. Checked for the
    methods "paper" and "none" on non-redundant sets (the other methods handle the ASC
    themselves); a crossing counts as covered if either of its two samples is in the window.
    """
    if law.ctrl.method not in ("paper", "none") or law.S.redundant or len(t) < 2:
        return None
    m = np.sign(asc_measure(law.sys, law.S, q))
    k = np.flatnonzero((m[1:] * m[:-1]) < 0)
    bare = [i for i in k if not (in_window[i] or in_window[i + 1])]
    if not bare:
        return None
    i = bare[0]
    tc = 0.5 * float(t[i] + t[i + 1])  # to within half a sample interval
    lo, hi = max(0, i - 50), min(len(t), i + 52)
    peak = float(np.max(np.abs(tau[lo:hi]))) if tau.size else float("nan")
    wins = ", ".join(f"[{a:.4f}, {b:.4f}]" for a, b in law.windows) or "none"
    return (
        f"the chain crossed the ASC of {law.S.name} at t = {tc:.4f} s outside the "
        f"neighbourhood ({wins} s; method {law.ctrl.method!r}): the torques there are "
        f"unbounded (sampled peak |tau| near it = {peak:.4g} N m)"
    )


def simulate(scenario: Scenario, law: ASCLaw | None = None) -> RunResult:
    """Integrate the closed loop analytically over the scenario's duration.

    A law error (unreachable pose, singular torque solve) ends the run: the result then has
    completed = False, the reason and time in error, and the samples up to that point.
    """
    if law is None:
        from controller.methods import make_law

        law = make_law(scenario)
    plan = law.plan
    dt = scenario.sim.plan_timestep
    t_grid = plan.times(dt)
    q0, dq0, _ = plan.joints(np.asarray(0.0))
    y = np.concatenate([q0[3:6], dq0[3:6]])

    def f(t: float, y: np.ndarray) -> tuple[np.ndarray, LawOutput]:
        out = law.evaluate(t, y[:3], y[3:])
        return np.concatenate([y[3:], out.ddq[3:6]]), out

    rec: list[LawOutput] = []
    error = None
    for k, t in enumerate(t_grid):
        try:
            k1, out = f(t, y)
            rec.append(out)
            if k == len(t_grid) - 1:
                break
            k2, _ = f(t + dt / 2, y + dt / 2 * k1)
            k3, _ = f(t + dt / 2, y + dt / 2 * k2)
            k4, _ = f(t + dt, y + dt * k3)
        except TestbedError as exc:
            error = f"{exc} (analytic run stopped at t = {t:.4f} s)"
            break
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if not np.all(np.isfinite(y)):
            error = f"state is not finite at t = {t + dt:.4f} s"
            break
    n = len(rec)
    t_asc = _active_asc(scenario, law)
    if error is None:
        t_last = float(t_grid[n - 1]) if n else None
        error = unprotected_asc_error(law, t_asc, np.array([r.tau for r in rec]), t_last)
    if error is None and n:
        error = actual_asc_error(
            law, t_grid[:n], np.array([r.q for r in rec]).reshape(n, 9),
            np.array([r.in_window for r in rec], dtype=bool),
            np.array([r.tau for r in rec]).reshape(n, len(law.S.joints)),
        )
    return RunResult(
        scenario=scenario,
        t=t_grid[:n],
        q=np.array([r.q for r in rec]).reshape(n, 9),
        dq=np.array([r.dq for r in rec]).reshape(n, 9),
        tau=np.array([r.tau for r in rec]).reshape(n, len(law.S.joints)),
        lam=np.array([r.lam for r in rec]).reshape(n, 6),
        F0_raw=np.array([r.F0_raw for r in rec]),
        F0=np.array([r.F0 for r in rec]),
        in_window=np.array([r.in_window for r in rec], dtype=bool),
        alpha_hat=np.array([r.alpha_hat for r in rec]).reshape(n, 3),
        windows=law.windows,
        t_asc=t_asc,
        completed=error is None,
        error=error,
        extra=law.extra_columns(rec),
        extra_summary=law.extra_summary(),
        joints=law.S.joints,
    )
