"""The analytic planner: the modified motion integrated without MuJoCo (paper, section 8).

The law is integrated in the independent coordinates θR with classical RK4 at the scenario's
timestep; the samples are the law's first RK4 stage at each grid point, so a sample holds
exactly the torques the law commands in that state. The run starts on the planned motion.

The verdict is decided at every step (controller.verdict): each grid point's state goes
through the per-step monitor, and every law call (four per step) through the torque and F0
peaks; a crossing of the ASC of the law's set outside every neighbourhood ends the run.
"""

from __future__ import annotations

import numpy as np

from controller.asc import all_crossings
from controller.errors import TestbedError
from controller.law import ASCLaw, LawOutput
from controller.params import Scenario
from controller.result import RunResult
from controller.trajectory import PlannedMotion
from controller.verdict import CALL_SIZE, Monitor, call_peaks, uncovered_error, update_call_peaks

__all__ = ["simulate", "planned_asc_times", "active_asc_times"]


def planned_asc_times(scenario: Scenario, sets=None) -> dict[str, list[float]]:
    """ASC crossing times of the actuation sets (default: all 20) on the planned motion, s."""
    from controller.actuation import NONREDUNDANT_SETS

    plan = PlannedMotion(scenario.system, scenario.trajectory)
    t = plan.times(min(scenario.sim.plan_timestep, 0.01))
    return all_crossings(
        scenario.system, t, lambda tt: plan.joints(tt)[0], sets or NONREDUNDANT_SETS
    )


def active_asc_times(scenario: Scenario, law: ASCLaw) -> list[float]:
    """ASC crossing times of the law's monitored set on the planned motion, s (the summary's
    t_asc_s; where the neighbourhoods are placed)."""
    if law.monitored is None:
        return []
    return planned_asc_times(scenario, (law.monitored,))[law.monitored.name]


def simulate(scenario: Scenario, law: ASCLaw | None = None) -> RunResult:
    """Integrate the closed loop analytically over the scenario's duration.

    A law error (unreachable pose, singular torque solve) ends the run: the result then has
    completed = False, the reason and time in error, and the samples up to that point.
    """
    if law is None:
        from controller.methods import make_law

        law = make_law(scenario)
    law.reset()
    plan = law.plan
    dt = scenario.sim.plan_timestep
    t_grid = plan.times(dt)
    q0, dq0, _ = plan.joints(np.asarray(0.0))
    y = np.concatenate([q0[3:6], dq0[3:6]])

    joints = law.S.joints
    stats = np.zeros(CALL_SIZE)
    mon = Monitor(scenario.system, scenario.trajectory, law.monitored, law.windows)
    qadr = np.arange(9, dtype=np.int64)

    def f(t: float, y: np.ndarray) -> tuple[np.ndarray, LawOutput]:
        out = law.evaluate(t, y[:3], y[3:])
        update_call_peaks(stats, out.tau, out.F0)
        return np.concatenate([y[3:], out.ddq[3:6]]), out

    rec: list[LawOutput] = []
    error = None
    for k, t in enumerate(t_grid):
        try:
            k1, out = f(t, y)
            rec.append(out)
            if mon.step(float(t), np.asarray(out.q, dtype=float), qadr, bool(out.in_window)):
                if law.asc_verdict:
                    peak = float(np.max(stats[: len(joints)])) if stats[7] else None
                    error = f"{uncovered_error(law, mon.uncovered_t, peak)} (analytic run)"
                    break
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
    peaks = call_peaks(stats, joints)
    mp = mon.peaks()
    peaks.update(
        max_path_deviation_m=mp["max_path_deviation_m"],
        max_orientation_deviation_rad=mp["max_orientation_deviation_rad"],
        min_abs_asc_measure=mp["min_abs_asc_measure"],
    )
    peaks.update(mon.summary())
    return RunResult(
        scenario=scenario,
        t=t_grid[:n],
        q=np.array([r.q for r in rec]).reshape(n, 9),
        dq=np.array([r.dq for r in rec]).reshape(n, 9),
        tau=np.array([r.tau for r in rec]).reshape(n, len(joints)),
        lam=np.array([r.lam for r in rec]).reshape(n, 6),
        F0_raw=np.array([r.F0_raw for r in rec]),
        F0=np.array([r.F0 for r in rec]),
        in_window=np.array([r.in_window for r in rec], dtype=bool),
        alpha_hat=np.array([r.alpha_hat for r in rec]).reshape(n, 3),
        windows=law.windows,
        t_asc=active_asc_times(scenario, law),
        completed=error is None,
        error=error,
        extra=law.extra_columns(rec),
        extra_summary=law.extra_summary(),
        joints=joints,
        peaks=peaks,
    )
