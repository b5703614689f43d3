"""One run's results as one plain object, and the summary every writer reads.

Both the analytic planner and the MuJoCo runner fill a :class:`RunResult`; the writers of
summary.json, timeseries.csv, recordings and figures only read it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from controller.actuation import ActuationSet
from controller.checks import checks_passed, evaluate_checks
from controller.energy import actuator_energy, mechanical_energy_variation, net_work
from controller.formulas import wrap_array
from controller.params import Scenario
from controller.trajectory import PlannedMotion

__all__ = ["RunResult", "LAMBDA_NAMES"]

LAMBDA_NAMES = ("lam_L_x", "lam_L_y", "lam_L_m", "lam_R_x", "lam_R_y", "lam_R_m")


@dataclass
class RunResult:
    """Time series of one run, sampled at t[k] (SI units; see the field docs)."""

    scenario: Scenario
    t: np.ndarray
    """(N,) s."""
    q: np.ndarray
    """(N, 9) generalized coordinates."""
    dq: np.ndarray
    """(N, 9) velocities."""
    tau: np.ndarray
    """(N, n_S) actuator torques, N m."""
    lam: np.ndarray
    """(N, 6) wrist forces/moments from the analytic law, N, N m."""
    F0_raw: np.ndarray
    """(N,) F0 of eq. 57 with the command accelerations, N."""
    F0: np.ndarray
    """(N,) F0 acting (eq. 58 inside the neighbourhood), N."""
    in_window: np.ndarray
    """(N,) bool."""
    alpha_hat: np.ndarray
    """(N, 3) acceleration deviations α̂, rad/s²."""
    windows: list[tuple[float, float]]
    """Neighbourhoods used, s."""
    t_asc: list[float]
    """ASC crossing times of the active set on the planned motion, s."""
    completed: bool = True
    error: str | None = None
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    """Further columns (e.g. MuJoCo's wrist forces mj_lam_*)."""
    extra_summary: dict[str, object] = field(default_factory=dict)
    """Further summary keys (e.g. weld violations)."""
    joints: tuple[str, ...] | None = None
    """The joints of the tau columns; None: control.actuated. Method "switch" gives the
    union of its candidate sets (zero torque on the joints passive at a sample)."""
    files: dict[str, bytes] = field(default_factory=dict)
    """Further files of the run folder by name (e.g. controller_traceback.txt: the traceback
    of an exception inside a user controller)."""
    peaks: dict[str, object] = field(default_factory=dict)
    """Peaks and crossings over every step and law call (controller.verdict), which replace
    the sampled peaks in the summary; empty: the summary falls back to the samples."""

    @property
    def actuation(self) -> ActuationSet:
        """The joints of the tau columns (the motors of the run)."""
        return ActuationSet(tuple(self.joints or self.scenario.control.actuated))

    def planned(self) -> tuple[np.ndarray, np.ndarray]:
        """Planned (pose, q*) at the sample times (computed once per t and scenario: the
        summary, the CSV, the recording and the figures all ask for it; read-only arrays)."""
        ends = (float(self.t[0]), float(self.t[-1])) if len(self.t) else ()
        key = (id(self.t), len(self.t), ends, id(self.scenario))
        cached = self.__dict__.get("_planned")
        if cached is not None and cached[0] == key:
            return cached[1]
        plan = PlannedMotion(self.scenario.system, self.scenario.trajectory)
        out = (plan.pose(self.t)[0], plan.joints(self.t)[0])
        for a in out:
            a.flags.writeable = False
        self.__dict__["_planned"] = (key, out)
        return out

    def path_deviation(self) -> np.ndarray:
        """|P - P*|, (N,), m."""
        pose, _ = self.planned()
        return np.hypot(*(self.q[:, 6:8] - pose[:, :2]).T)

    def orientation_deviation(self) -> np.ndarray:
        """|θb - θb*| wrapped, (N,), rad."""
        pose, _ = self.planned()
        d = self.q[:, 8] - pose[:, 2]
        return np.abs(wrap_array(d))

    def omega(self) -> np.ndarray:
        """Rates of the actuated joints, (N, n_S), rad/s."""
        return self.dq[:, list(self.actuation.indices)]

    def summary(self) -> dict[str, object]:
        """The summary.json content (JSON-ready; floats in SI units).

        Energies are integrated over the samples (trapezoidal rule); the peaks and the verdict
        come from every step and every law call (:attr:`peaks`) when the run provides them.
        """
        S = self.actuation
        ok = np.all(np.isfinite(self.tau), axis=1)
        dev = self.path_deviation()
        finite_F0 = self.F0[np.isfinite(self.F0)]
        out: dict[str, object] = {
            "actuated": list(S.joints),
            "method": self.scenario.control.method,
            "t_asc_s": [round(x, 9) for x in self.t_asc],
            "window_s": list(self.windows[0]) if self.windows else None,
            "windows_s": [list(w) for w in self.windows],
            "energy_J": float(actuator_energy(self.t[ok], self.tau[ok], self.omega()[ok])),
            "net_work_J": float(net_work(self.t[ok], self.tau[ok], self.omega()[ok])),
            "energy_abs_net_power_J": float(
                mechanical_energy_variation(self.t[ok], self.tau[ok], self.omega()[ok])
            ),
            "max_abs_torque_Nm": {
                j: float(np.max(np.abs(self.tau[ok, i]))) if ok.any() else None
                for i, j in enumerate(S.joints)
            },
            "max_abs_F0_N": float(np.max(np.abs(finite_F0))) if finite_F0.size else None,
            "max_path_deviation_m": float(np.max(dev)) if dev.size else None,
            "max_orientation_deviation_rad": float(np.max(self.orientation_deviation()))
            if dev.size
            else None,
            "t_end_s": float(self.t[-1]) if self.t.size else 0.0,
            "n_samples": int(self.t.size),
            "completed": bool(self.completed),
            "error": self.error,
        }
        out.update(self.peaks)
        out.update(self.extra_summary)
        checks = evaluate_checks(self.scenario.checks, out, self.simulator == "mujoco")
        out["checks"] = checks
        out["checks_passed"] = checks_passed(checks)
        return out

    @property
    def simulator(self) -> str:
        """"mujoco" for a MuJoCo run, "analytic" for the planner."""
        sim = str(self.extra_summary.get("simulator", ""))
        return "mujoco" if sim.startswith("mujoco") else "analytic"

    def columns(self) -> dict[str, np.ndarray]:
        """The timeseries.csv columns, in order."""
        pose, qs = self.planned()
        cols: dict[str, np.ndarray] = {"t": self.t}
        for i, j in enumerate(self.actuation.joints):
            cols[f"tau_{j}"] = self.tau[:, i]
        for i, name in enumerate(LAMBDA_NAMES):
            cols[name] = self.lam[:, i]
        cols["F0_raw"] = self.F0_raw
        cols["F0"] = self.F0
        cols["in_window"] = self.in_window.astype(int)
        for i in range(3):
            cols[f"alpha_hat_R{i + 1}"] = self.alpha_hat[:, i]
        cols["dev_P"] = self.path_deviation()
        cols["dev_theta_b"] = self.orientation_deviation()
        cols["x_p"], cols["y_p"], cols["theta_b"] = self.q[:, 6], self.q[:, 7], self.q[:, 8]
        cols["x_p_plan"], cols["y_p_plan"], cols["theta_b_plan"] = pose.T
        from controller.params import JOINTS

        for i, j in enumerate(JOINTS):
            cols[f"q_{j}"] = self.q[:, i]
        for i, j in enumerate(JOINTS):
            cols[f"dq_{j}"] = self.dq[:, i]
        cols.update(self.extra)
        return cols
