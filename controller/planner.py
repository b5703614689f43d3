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

from controller.errors import TestbedError
from controller.law import ASCLaw, LawOutput
from controller.params import Scenario
from controller.result import RunResult
from controller.verdict import CALL_SIZE, Monitor, call_peaks, uncovered_error, update_call_peaks

__all__ = ["simulate", "planned_asc_times", "active_asc_times"]


def planned_asc_times(scenario: Scenario, sets=None) -> dict[str, list[float]]:
    """ASC crossing times of the actuation sets (default: all 20) on the planned motion, s."""
    from controller.actuation import NONREDUNDANT_SETS
    from controller.asc import planned_crossings

    return planned_crossings(scenario.system, scenario.trajectory,
                             min(scenario.sim.plan_timestep, 0.01),
                             tuple(sets or NONREDUNDANT_SETS))  # fmt: skip


def active_asc_times(scenario: Scenario, law: ASCLaw) -> list[float]:
    """ASC crossing times of the law's monitored set on the planned motion, s (the summary's
    t_asc_s; where the neighbourhoods are placed)."""
    if law.monitored is None:
        return []
    return planned_asc_times(scenario, (law.monitored,))[law.monitored.name]


def simulate(scenario: Scenario, law: ASCLaw | None = None, fast: bool = True) -> RunResult:
    """Integrate the closed loop analytically over the scenario's duration.

    A law error (unreachable pose, singular torque solve) ends the run: the result then has
    completed = False, the reason and time in error, and the samples up to that point.

    fast: where the compiled kernel covers the law (controller.compiled.fast.FastLaw), the
    whole loop runs compiled (controller/compiled/plan.py, ~50x faster); where the kernel
    stops on a status only the Python law answers, the run is integrated again in Python.
    """
    if law is None:
        from controller.methods import make_law

        law = make_law(scenario)
    if fast:
        res = _simulate_compiled(scenario, law)
        if res is not None:
            return res
    return _simulate_python(scenario, law)


def _result(scenario, law, t, rows: dict, error, stats, mon, rec=None) -> RunResult:
    joints = law.S.joints
    n = len(t)
    peaks = call_peaks(stats, joints)
    mp = mon.peaks()
    peaks.update(
        max_path_deviation_m=mp["max_path_deviation_m"],
        max_orientation_deviation_rad=mp["max_orientation_deviation_rad"],
        min_abs_asc_measure=mp["min_abs_asc_measure"],
    )
    peaks.update(mon.summary())
    return RunResult(
        scenario=scenario, t=t,
        q=rows["q"].reshape(n, 9), dq=rows["dq"].reshape(n, 9),
        tau=rows["tau"].reshape(n, len(joints)), lam=rows["lam"].reshape(n, 6),
        F0_raw=rows["F0_raw"], F0=rows["F0"], in_window=rows["in_window"],
        alpha_hat=rows["alpha_hat"].reshape(n, 3),
        windows=law.windows, t_asc=active_asc_times(scenario, law),
        completed=error is None, error=error,
        extra=law.extra_columns(rec() if rec is not None else []),
        extra_summary=law.extra_summary(), joints=joints, peaks=peaks,
    )  # fmt: skip


def _simulate_compiled(scenario: Scenario, law: ASCLaw) -> RunResult | None:
    """The loop of controller/compiled/plan.py; None where it does not apply."""
    from controller.compiled import fast as cf

    if not cf.AVAILABLE:
        return None
    fl = cf.FastLaw(law)
    if not fl.supported:
        return None
    from controller.compiled import plan as cp

    law.reset()
    dt = scenario.sim.plan_timestep
    t_grid = law.plan.times(dt)
    q0, dq0, _ = law.plan.joints(np.asarray(0.0))
    y = np.concatenate([q0[3:6], dq0[3:6]]).astype(float)
    rows = np.zeros((len(t_grid), cf.BUF_OUT))
    stats = np.zeros(CALL_SIZE)
    mon = Monitor(scenario.system, scenario.trajectory, law.monitored, law.windows)
    code, n = cp.plan_loop(t_grid, float(dt), y, fl.params, fl.windows, fl.buf,
                           rows, stats, mon.params, mon.win, mon.state,
                           np.arange(9, dtype=np.int64), bool(law.asc_verdict))  # fmt: skip
    if code == cp.LOOP_KERNEL:
        return None
    fl.sync()  # the kernel's state (a switching law's events) into the law
    error = None
    if code == cp.LOOP_UNCOVERED:
        peak = float(np.max(stats[: len(law.S.joints)])) if stats[7] else None
        error = f"{uncovered_error(law, mon.uncovered_t, peak)} (analytic run)"
    elif code == cp.LOOP_NOT_FINITE:
        error = f"state is not finite at t = {t_grid[n - 1] + dt:.4f} s"
    r = rows[:n]
    cols = {"q": r[:, cf.BUF_Q:cf.BUF_Q + 9], "dq": r[:, cf.BUF_DQ:cf.BUF_DQ + 9],
            "tau": r[:, cf.BUF_TAU:cf.BUF_TAU + len(law.S.joints)],
            "lam": r[:, cf.BUF_LAM:cf.BUF_LAM + 6],
            "F0_raw": r[:, cf.BUF_F0R].copy(), "F0": r[:, cf.BUF_F0].copy(),
            "in_window": r[:, cf.BUF_IN] != 0.0,
            "alpha_hat": r[:, cf.BUF_AHAT:cf.BUF_AHAT + 3]}  # fmt: skip
    rec = None
    if type(law).extra_columns is not ASCLaw.extra_columns:
        def rec():
            return [fl.row_output(row) for row in r]
    return _result(scenario, law, t_grid[:n], {k: np.array(v) for k, v in cols.items()},
                   error, stats, mon, rec)  # fmt: skip


def _simulate_python(scenario: Scenario, law: ASCLaw) -> RunResult:
    """The loop in Python, calling law.evaluate four times per step."""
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
    cols = {"q": np.array([r.q for r in rec]), "dq": np.array([r.dq for r in rec]),
            "tau": np.array([r.tau for r in rec]), "lam": np.array([r.lam for r in rec]),
            "F0_raw": np.array([r.F0_raw for r in rec]), "F0": np.array([r.F0 for r in rec]),
            "in_window": np.array([r.in_window for r in rec], dtype=bool),
            "alpha_hat": np.array([r.alpha_hat for r in rec])}  # fmt: skip
    return _result(scenario, law, t_grid[:n], cols, error, stats, mon, lambda: rec)
