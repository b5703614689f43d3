"""Verdicts of a run, decided on every step of the simulated trajectory (never on samples).

A run's recorded samples (``timeseries.csv``) may be sparse: the benchmark keeps two per run.
What decides a run therefore lives here and is updated at every integrator step, from the
state after the step (:func:`controller.compiled.monitor.monitor_step`), and at every call of
the law (the torques it commands, every RK4 stage):

* **ASC crossings** of the monitored actuation set: every sign change of the measure s_S of
  :func:`controller.asc.asc_sine` (the chain's three unactuated joints pass through a line),
  at the time interpolated between the two steps (to well within one step), with whether a
  neighbourhood was active at either step. With methods "paper", "none", "consistent" and
  "optimal" (computed torque) a crossing that no neighbourhood covers ends the run as failed:
  there the torques that the law needs grow without bound, however bounded the torques of the
  steps before look ("lqr" and "switch" have no inverse dynamics at the crossing).
* **Peaks** over the whole run: |τ_j| per joint and |F0| over every law call; |P - P*|,
  |θb - θb*| and the weld violation (position, rotation; MuJoCo runs) over every step.

The summary (``summary.json``) reports these peaks, so a check such as
``max_abs_torque_Nm`` of :mod:`controller.checks` sees every step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from controller.actuation import ActuationSet
from controller.compiled import monitor as cm
from controller.params import JOINTS, SystemParams, TrajectoryParams

__all__ = [
    "Monitor", "Crossing", "CALL_SIZE", "CMD", "SAT", "call_peaks", "update_call_peaks",
    "clip_and_count", "uncovered_error",
]

CALL_SIZE = 20
"""Layout of the per-call peaks array: the applied (clipped) |τ| of up to six motors in the
run's motor order (0-5), |F0| (6), the number of calls (7), the commanded |τ| before the
motors' clip (8-13) and the number of calls whose command each motor clipped (14-19)."""
CMD, SAT = 8, 14
"""Offsets of the commanded peaks and of the saturation counts in the per-call array."""


@dataclass(frozen=True)
class Crossing:
    """One sign change of the ASC measure of the monitored set."""

    t: float
    """Time, s (linear interpolation between the two steps)."""
    covered: bool
    """True if a neighbourhood was active at either of the two steps."""


@dataclass
class Monitor:
    """The per-step monitor of one run.

    Args:
        system: the simulated plant's geometry (a0, a1, a2, b3 are used).
        trajectory: the planned motion (P*, θb* for the deviations).
        monitored: the non-redundant set whose ASC crossings are watched, or None.
        windows: the time neighbourhoods (closed intervals), s.
        verdict: True if an uncovered crossing fails the run.
    """

    system: SystemParams
    trajectory: TrajectoryParams
    monitored: ActuationSet | None
    windows: list[tuple[float, float]]
    verdict: bool = True
    params: np.ndarray = field(init=False)
    state: np.ndarray = field(init=False)
    win: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        p = np.zeros(cm.P_SIZE)
        s = self.system
        p[cm.P_A0:cm.P_B3 + 1] = s.a0, s.a1, s.a2, s.b3
        p[cm.P_X0:cm.P_TH0 + 1] = self.trajectory.start
        p[cm.P_VX:cm.P_W + 1] = self.trajectory.velocity
        if self.monitored is not None and not self.monitored.redundant:
            p[cm.P_J1:cm.P_J3 + 1] = [JOINTS.index(j) for j in self.monitored.unactuated]
        else:
            p[cm.P_J1:cm.P_J3 + 1] = -1.0
        self.params = p
        self.win = np.array(self.windows, dtype=float).reshape(-1, 2)
        self.state = np.zeros(cm.S_SIZE)
        cm.monitor_reset(self.state)

    def step(self, t: float, qpos: np.ndarray, qadr: np.ndarray, active: bool = False) -> bool:
        """Monitor the state at t; True if it completed an uncovered crossing (first time)."""
        return bool(cm.monitor_step(t, qpos, qadr, self.params, self.win, self.state, active))

    @property
    def crossings(self) -> list[Crossing]:
        """Every crossing so far (at most controller.compiled.monitor.MAX_CROSSINGS)."""
        n = min(int(self.state[cm.S_N]), cm.MAX_CROSSINGS)
        c = self.state[cm.S_CROSS:cm.S_CROSS + 2 * n].reshape(n, 2)
        return [Crossing(float(t), bool(k)) for t, k in c]

    @property
    def uncovered_t(self) -> float | None:
        """Time of the first crossing that no neighbourhood covered, s, or None."""
        t = float(self.state[cm.S_UNCOV_T])
        return None if math.isnan(t) else t

    def peaks(self) -> dict[str, float | None]:
        """Peaks over every monitored step (SI units); None before the first step."""
        st = self.state
        if st[cm.S_STEPS] == 0:
            return dict.fromkeys(
                ("max_path_deviation_m", "max_orientation_deviation_rad",
                 "max_weld_violation_m", "max_weld_violation_rad", "min_abs_asc_measure"),
            )  # fmt: skip
        m = float(st[cm.S_MIN_ABS])
        return {
            "max_path_deviation_m": float(st[cm.S_DEV_P]),
            "max_orientation_deviation_rad": float(st[cm.S_DEV_TH]),
            "max_weld_violation_m": float(st[cm.S_WELD_P]),
            "max_weld_violation_rad": float(st[cm.S_WELD_R]),
            "min_abs_asc_measure": None if math.isinf(m) else m,
        }

    def summary(self) -> dict[str, object]:
        """The monitor's summary keys: crossings and the number of steps monitored."""
        return {
            "asc_monitored_set": None if self.monitored is None else self.monitored.name,
            "asc_crossings": [{"t_s": c.t, "covered": c.covered} for c in self.crossings],
            "steps_monitored": int(self.state[cm.S_STEPS]),
        }


def call_peaks(stats: np.ndarray, joints: tuple[str, ...]) -> dict[str, object]:
    """Peaks over every law call from a per-call peaks array (layout CALL_SIZE):
    max_abs_torque_Nm (applied), max_abs_commanded_torque_Nm (before the motors' clip),
    saturated_fraction (of the calls, i.e. of the run's time, at which each motor clipped),
    max_abs_F0_N, law_calls."""
    n = int(stats[7])
    if n == 0:
        none = dict.fromkeys(joints)
        return {"max_abs_torque_Nm": none, "max_abs_commanded_torque_Nm": none,
                "saturated_fraction": none, "max_abs_F0_N": None, "law_calls": 0}  # fmt: skip
    return {
        "max_abs_torque_Nm": {j: float(stats[i]) for i, j in enumerate(joints)},
        "max_abs_commanded_torque_Nm": {j: float(stats[CMD + i]) for i, j in enumerate(joints)},
        "saturated_fraction": {j: float(stats[SAT + i]) / n for i, j in enumerate(joints)},
        "max_abs_F0_N": float(stats[6]),
        "law_calls": n,
    }


def clip_and_count(stats: np.ndarray, tau, limits: np.ndarray) -> np.ndarray:
    """The applied torques: tau clipped to ±limits, with the commanded peaks and the
    saturation counts added to stats (the Python twin of controller.compiled.fast.clip_motors
    and call_peaks)."""
    tau = np.array(tau, dtype=float)
    a = np.abs(tau)
    n = len(tau)
    fin = np.isfinite(a)
    stats[CMD:CMD + n] = np.where(fin & (a > stats[CMD:CMD + n]), a, stats[CMD:CMD + n])
    over = a > limits[:n]
    stats[SAT:SAT + n] += over
    return np.clip(tau, -limits[:n], limits[:n])


def update_call_peaks(stats: np.ndarray, tau, F0: float) -> None:
    """Add one law call's applied torques and F0 to the per-call peaks (the Python twin of the
    kernels' update; non-finite values, which end a run anyway, are not peaks)."""
    for i, v in enumerate(tau):
        a = abs(float(v))
        if math.isfinite(a) and a > stats[i]:
            stats[i] = a
    a = abs(float(F0))
    if math.isfinite(a) and a > stats[6]:
        stats[6] = a
    stats[7] += 1.0


def uncovered_error(law, t_cross: float, peak_tau: float | None) -> str:
    """The error text of a run whose state crossed the monitored set's ASC at t_cross with no
    neighbourhood active (law: the run's law, for its set, windows and method)."""
    wins = ", ".join(f"[{a:.4f}, {b:.4f}]" for a, b in law.windows)
    where = f"outside the neighbourhood ({wins} s" if wins else "with no neighbourhood ("
    peak = "-" if peak_tau is None else f"{peak_tau:.4g}"
    return (
        f"the chain crossed the ASC of {law.monitored.name} at t = {t_cross:.4f} s {where}"
        f"{'; ' if wins else ''}method {law.ctrl.method!r}): the torques there are unbounded "
        f"(peak |tau| so far {peak} N m)"
    )
