"""The numerical law with options: the PD's coordinates, the neighbourhood, the bound rule and
the internal force, for any mechanism (docs/mechanisms.md, "The law's options").

:class:`MechanismLaw` is the law of experiments/mechanism/law.py at one state, with

* **the PD's coordinates** (``pd_joints``): the task (x, y [, θ]) by default, ẍ_d = k_p (x* −
  x) + k_d (ẋ* − ẋ); or n named joints I (n = the motors' count, independent coordinates of
  the closed chain), α = q̈*_I + k_d (q̇*_I − q̇_I) + k_p (q*_I − q_I) (hinge differences
  wrapped to (−π, π]) with [Φ_q; E_I] q̈ = [γ; α]: for the paper's pair with I = (R1, R2, R3)
  the analytic law's PD on θR (section 8). The plan in joint coordinates: q* by the inverse
  kinematics along x*(t), q̇* = A⁻¹ [0; ẋ*], q̈* = A⁻¹ [γ; −J̇_x q̇*] (A = [Φ_q; J_x], ẍ* = 0).
* **the neighbourhood** (``window``): "force", the bound acts wherever the law's |F0| > F0*
  (the default); "threshold", the time intervals where |F0| on the plan (q*, q̇*, q̈*) exceeds
  F0*, sampled every ``plan_dt`` and each edge refined by bisection to 1e-9 s (the rule of
  controller.law.threshold_windows); or one explicit interval (t0, t1).
* **the bound** (``bound``): "clip" to ±F0*, or "eq58", the paper's eq. 58 (law.bounded_force).
* **the weights** (``weights``): W of the deviation α̂ = W⁻¹ K E / (Kᵀ W⁻¹ K) in the PD's
  coordinates (eq. 56; the first n of control.weights).
* **the internal force** (``F0_line``): two passive hinges (a, b): F0 is the force through a
  along the line from b, in N (experiments/mechanism/force.py); empty: λ's component along the
  passive block's singular direction, in the closure rows' units.

Every call is logged (:attr:`MechanismLaw.calls`) so that :func:`law_summary` gives a run's
summary in the analytic route's keys (energy, peaks per motor, crossing times).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from controller.errors import KinematicsError, ScenarioError, TestbedError
from controller.formulas import wrap as wrap_angle
from experiments.mechanism.force import ForceLine
from experiments.mechanism.law import BOUNDS, LawOut, dynamics, evaluate
from experiments.mechanism.route import (
    IK_ITERATIONS,
    IK_TOL,
    Plan,
    asc_measure,
    constraint_rows,
    solve_ik,
    task,
)

__all__ = [
    "LawOptions", "MechanismLaw", "planned_state", "closed_state", "threshold_windows",
    "law_summary", "options_from_scenario", "law_for_scenario", "WINDOW_EDGE_TOL",
]  # fmt: skip

WINDOW_EDGE_TOL = 1e-9
"""Bisection tolerance of a threshold window's edges, s (controller.law.threshold_windows')."""


@dataclass(frozen=True)
class LawOptions:
    """The options of :class:`MechanismLaw` (module text); the defaults are the law of
    experiments/mechanism/run.py (task PD, bound where |F0| > F0*, clipped, singular
    direction)."""

    pd_joints: tuple[str, ...] = ()
    """The PD's independent joint coordinates; empty: the task coordinates."""
    window: str | tuple[float, float] = "force"
    """"force", "threshold" or (t0, t1) in s."""
    bound: str = "clip"
    """"clip" or "eq58"."""
    F0_line: tuple[str, ...] = ()
    """(a, b): F0 through passive hinge a along the line from b, N; empty: singular direction."""
    weights: tuple[float, ...] | None = None
    """Diagonal of W in the PD's coordinates (None: all 1)."""
    plan_dt: float = 0.001
    """Grid of the threshold windows on the plan, s (sim.plan_timestep of the analytic route)."""
    closed_state: bool = False
    """With pd_joints: the law reads only the PD joints' (q_I, q̇_I) and rebuilds the closed
    chain's state from them (:func:`closed_state`), as the analytic law rebuilds the chain
    from θR; False: the law reads the simulator's whole state (q, q̇)."""


def options_from_scenario(scenario) -> LawOptions:
    """The options of a mechanism scenario's [control] (pd_joints, window, bound, F0_line,
    weights) and sim.plan_timestep."""
    c = scenario.control
    return LawOptions(tuple(c.pd_joints), c.window, c.bound, tuple(c.F0_line),
                      tuple(float(w) for w in c.weights), float(scenario.sim.plan_timestep),
                      bool(c.closed_state))  # fmt: skip


def law_for_scenario(mech, plan: Plan, scenario) -> MechanismLaw | None:
    """The law of a mechanism scenario's [control] (module text), or None where its options
    are run_mechanism's own law (task PD, window "force", bound "clip", the singular
    direction, weights 1): then run_mechanism(kp, kd, F0_max) is that law.

    Raises:
        ScenarioError: an option that does not fit the mechanism (MechanismLaw).
    """
    o = options_from_scenario(scenario)
    own = LawOptions(weights=o.weights, plan_dt=o.plan_dt, closed_state=o.closed_state)
    if o == own and all(w == 1.0 for w in o.weights[: mech.n_task]):
        return None
    c = scenario.control
    return MechanismLaw(mech, plan, c.method, float(c.F0_max), c.kp, c.kd, o)


def closed_state(mech, data: mujoco.MjData, q: np.ndarray, qd: np.ndarray, dofs: np.ndarray,
                 E: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(q_c, q̇_c): the closed chain's state with the joints I = dofs at the measured (q_I,
    q̇_I): Φ(q_c) = 0 by Newton on [Φ_q; E_I] Δq = [−Φ; 0] from q (to IK_TOL), q̇_c from
    [Φ_q; E_I] q̇_c = [0; q̇_I] (data left at q_c).

    Raises:
        KinematicsError: no closed chain with these joints near q.
    """
    x = np.array(q, dtype=float)
    for _ in range(IK_ITERATIONS):
        data.qpos[:] = x
        phi, J = constraint_rows(mech, data)
        A = np.vstack([J, E])
        if float(np.max(np.abs(phi), initial=0.0)) < IK_TOL:
            break
        x += np.linalg.solve(A, np.concatenate([-phi, np.zeros(len(dofs))]))
    else:
        raise KinematicsError(f"{mech.path}: the chain does not close at the PD joints' "
                              f"reading {np.round(q[dofs], 6)}")  # fmt: skip
    v = np.linalg.solve(A, np.concatenate([np.zeros(J.shape[0]), qd[dofs]]))
    return x, v


def planned_state(mech, data: mujoco.MjData, plan: Plan, t: float, q_guess: np.ndarray,
                  bodies: tuple[int, ...] = ()):  # fmt: skip
    """(q*, q̇*, q̈*, the dynamics at (q*, q̇*)) of the plan at t (module text), the inverse
    kinematics from q_guess.

    Raises:
        KinematicsError: the plan is out of reach at t.
    """
    q = solve_ik(mech, data, plan.target(t), q_guess, t)
    _, J = constraint_rows(mech, data)
    _, Jx = task(mech, data)
    A = np.vstack([J, Jx])
    qd = np.linalg.solve(A, np.concatenate([np.zeros(J.shape[0]),
                                            np.asarray(plan.velocity, float)]))  # fmt: skip
    dyn = dynamics(mech, data, q, qd, bodies)
    qdd = np.linalg.solve(np.vstack([dyn.Phi_q, dyn.J_x]),
                          np.concatenate([dyn.gamma, dyn.gamma_x]))  # fmt: skip
    return q, qd, qdd, dyn


class MechanismLaw:
    """The numerical law of one run with its options (module text).

    Args:
        mech: the mechanism (experiments.mechanism.model.load_mechanism).
        plan: the task site's plan.
        method: "paper" or "none".
        F0_max: F0*, N (the rows' units without F0_line).
        kp, kd: the PD's gains, 1/s², 1/s.
        options: :class:`LawOptions`.

    Raises:
        ScenarioError: an option names a joint the mechanism does not have (or a motor where
            a passive joint is needed), joints that are not independent coordinates at the
            plan's start, or an unknown rule.
    """

    def __init__(self, mech, plan: Plan, method: str = "paper", F0_max: float = 5.0,
                 kp: float = 100.0, kd: float = 20.0,
                 options: LawOptions | None = None):  # fmt: skip
        self.mech, self.plan, self.method = mech, plan, method
        self.F0_max, self.kp, self.kd = float(F0_max), float(kp), float(kd)
        self.options = o = LawOptions() if options is None else options
        model = mech.model
        self.data = mujoco.MjData(model)  # the plan's own forward passes
        if o.bound not in BOUNDS:
            raise ScenarioError(f"control.bound must be one of {BOUNDS}, got {o.bound!r}")
        self.line = None
        if o.F0_line:
            if len(o.F0_line) != 2:
                raise ScenarioError(f"control.F0_line names two passive joints (a, b), got "
                                    f"{list(o.F0_line)}")  # fmt: skip
            self.line = ForceLine(mech, *o.F0_line)
        self.bodies = () if self.line is None else self.line.bodies
        """The bodies whose subtree Jacobians the law needs (dynamics(..., bodies=))."""
        n = mech.n_task
        self.joint_dofs = None
        if o.pd_joints:
            bad = [j for j in o.pd_joints if j not in mech.joints]
            if bad:
                raise ScenarioError(f"control.pd_joints: {mech.path} has no joint {bad[0]!r}")
            if len(o.pd_joints) != n or len(set(o.pd_joints)) != n:
                raise ScenarioError(
                    f"control.pd_joints: {n} different joints (one per degree of freedom), "
                    f"got {list(o.pd_joints)}"
                )
            self.joint_dofs = mech.dofs(o.pd_joints)
            self.E = np.zeros((n, model.nv))
            self.E[np.arange(n), self.joint_dofs] = 1.0
            hinge = mujoco.mjtJoint.mjJNT_HINGE
            self.hinge = np.array([mujoco.mjtJoint(model.joint(j).type[0]) == hinge
                                   for j in o.pd_joints])  # fmt: skip
        self._plan_q = mech.home
        self._plan_t: float | None = None
        self._plan_cache = None
        q0 = self._planned(0.0)[0]
        if self.joint_dofs is not None:
            _, J = constraint_rows(mech, self.data)
            sv = np.linalg.svd(np.vstack([J, self.E]), compute_uv=False)
            if sv[-1] < 1e-9 * sv[0]:
                raise ScenarioError(
                    f"control.pd_joints: {'-'.join(o.pd_joints)} are not independent "
                    f"coordinates of the closed chain at the plan's start (q = {np.round(q0, 4)})"
                )
        if isinstance(o.window, str):
            if o.window not in ("force", "threshold"):
                raise ScenarioError(f'control.window for a mechanism: "force", "threshold" or '
                                    f"[t0, t1], got {o.window!r}")  # fmt: skip
            self.windows = (threshold_windows(self) if o.window == "threshold" and
                            method == "paper" else [])  # fmt: skip
        else:
            self.windows = [(float(o.window[0]), float(o.window[1]))]
        self.calls: list[tuple] = []
        """Every call: (t, q, q̇ of the simulator, τ, F0, active)."""
        self.error: str | None = None
        """Why the law had no answer at a call (the first time), else None."""

    def _planned(self, t: float):
        if self._plan_t != t:
            self._plan_cache = planned_state(self.mech, self.data, self.plan, t, self._plan_q,
                                             self.bodies)  # fmt: skip
            self._plan_q, self._plan_t = self._plan_cache[0], t
        return self._plan_cache

    def in_window(self, t: float) -> bool:
        """True if t lies in one of the time neighbourhoods (closed intervals)."""
        return any(a <= t <= b for a, b in self.windows)

    def command(self, t: float, q: np.ndarray, qd: np.ndarray, dyn) -> np.ndarray:
        """The PD's command: ẍ_d (task) or α (joints) (module text)."""
        if self.joint_dofs is None:
            e = self.plan.target(t) - dyn.x
            if e.size == 3:
                e[2] = math.atan2(math.sin(e[2]), math.cos(e[2]))
            return self.kp * e + self.kd * (np.asarray(self.plan.velocity, float) - dyn.J_x @ qd)
        qs, qds, qdds, _ = self._planned(t)
        I = self.joint_dofs  # noqa: E741
        e = qs[I] - q[I]
        e = np.where(self.hinge, [wrap_angle(float(x)) for x in e], e)
        return qdds[I] + self.kd * (qds[I] - qd[I]) + self.kp * e

    def __call__(self, t: float, q: np.ndarray, qd: np.ndarray, dyn, data: mujoco.MjData):
        """The law's output at (t, q, q̇), dyn = dynamics(mech, data, q, q̇, self.bodies) (data
        left at the state). Where the law has no answer (the chain does not close at the PD
        joints' reading, the plan is out of reach, the line's joints coincide) its torques are
        NaN, which ends a run (experiments/mechanism/run.py), and :attr:`error` says why."""
        qm, qdm = q, qd  # the simulator's state (logged)
        try:
            if self.options.closed_state and self.joint_dofs is not None:
                q, qd = closed_state(self.mech, data, q, qd, self.joint_dofs, self.E)
                dyn = dynamics(self.mech, data, q, qd, self.bodies)
            cmd = self.command(t, q, qd, dyn)
            coords = None if self.joint_dofs is None else (self.E, np.zeros(len(self.joint_dofs)))
            line = None if self.line is None else self.line.terms(self.mech, data, dyn)
            active = None if self.options.window == "force" else self.in_window(t)
            o = self.options
            out = evaluate(self.mech, dyn, cmd, self.method, self.F0_max, o.weights,
                           coords=coords, active=active, bound=o.bound, line=line)  # fmt: skip
        except (TestbedError, np.linalg.LinAlgError) as exc:
            if self.error is None:
                self.error = f"t = {t:.4f} s: {exc}"
            nan = np.full(self.mech.n_task, math.nan)
            return LawOut(nan, np.full(self.mech.model.nv, math.nan), nan, math.nan, math.nan,
                          math.nan)  # fmt: skip
        self.calls.append((t, qm.copy(), qdm.copy(), out.tau.copy(), out.F0, out.active))
        return out

    def planned_force(self, t: float, q_guess: np.ndarray | None = None):
        """(F0 of the plan at t, q*): the internal force at (q*, q̇*, q̈*)."""
        data = self.data
        q, qd, qdd, dyn = planned_state(self.mech, data, self.plan, t,
                                        self._plan_q if q_guess is None else q_guess,
                                        self.bodies)  # fmt: skip
        line = None if self.line is None else self.line.terms(self.mech, data, dyn)
        out = evaluate(self.mech, dyn, np.zeros(self.mech.n_task), "none", line=line)
        return out.F0_raw, q


def threshold_windows(law: MechanismLaw) -> list[tuple[float, float]]:
    """The intervals where |F0| of the plan exceeds F0* (module text; the edges by bisection
    to WINDOW_EDGE_TOL from the grid's inverse kinematics)."""
    dt, T, F = law.options.plan_dt, law.plan.duration, law.F0_max
    t = np.arange(int(round(T / dt)) + 1) * dt
    qs, over = [], []
    q = law.mech.home
    for tk in t:
        f, q = law.planned_force(float(tk), q)
        qs.append(q)
        over.append(abs(f) > F)

    def edge(i_lo: int, rising: bool) -> float:
        lo, hi = float(t[i_lo]), float(t[i_lo + 1])
        while hi - lo > WINDOW_EDGE_TOL:
            mid = 0.5 * (lo + hi)
            if (abs(law.planned_force(mid, qs[i_lo])[0]) > F) == rising:
                hi = mid
            else:
                lo = mid
        return 0.5 * (lo + hi)

    from controller.law import END_MARGIN_S

    out, i, n = [], 0, len(t)
    while i < n:
        if not over[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and over[j + 1]:
            j += 1
        t0 = float(t[0]) if i == 0 else edge(i - 1, True)
        # at the plan's end: END_MARGIN_S past it (controller.law._threshold_windows)
        t1 = float(t[-1]) + END_MARGIN_S if j == n - 1 else edge(j, False)
        out.append((t0, t1))
        i = j + 1
    return out


@dataclass
class _Calls:
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    F0: np.ndarray
    extra: dict = field(default_factory=dict)


def _calls(law: MechanismLaw, t_end: float | None) -> _Calls:
    rows = [c for c in law.calls if t_end is None or c[0] <= t_end + 1e-12]
    return _Calls(np.array([c[0] for c in rows]), np.array([c[1] for c in rows]),
                  np.array([c[2] for c in rows]), np.array([c[3] for c in rows]),
                  np.array([c[4] for c in rows]))  # fmt: skip


def law_summary(run, law: MechanismLaw, every: int = 4, t_end: float | None = None) -> dict:
    """A run's summary in the analytic route's keys (controller.result.RunResult.summary)
    from the law's calls up to t_end (default all; every call is one simulator step, the
    law held over it):

    energy_J: ∫ Σ |τ_i ω_i| dt by the trapezoidal rule over every ``every``-th call (the
    analytic route's samples, 1 ms at its 0.25 ms step); max_abs_torque_Nm: per motor joint
    over every call; max_abs_F0_N over every call; max_path_deviation_m: |x − x*| of the
    task position over every call; asc_crossings_s: each crossing of the run
    (run.crossings, the step after which the ASC measure changed sign) interpolated
    linearly in the measure between the step's two states (the analytic monitor's rule, with
    the numerical measure experiments.mechanism.route.asc_measure); completed; windows_s.
    """
    from controller.energy import actuator_energy

    mech = law.mech
    c = _calls(law, t_end)
    act = mech.dofs(mech.actuated)
    k = np.arange(0, len(c.t), every)
    if t_end is not None and len(c.t) and (len(c.t) - 1) % every:
        k = np.append(k, len(c.t) - 1)
    energy = float(actuator_energy(c.t[k], c.tau[k], c.qd[k][:, act])) if len(k) else 0.0
    data = mujoco.MjData(mech.model)
    dev = 0.0
    for tk, qk in zip(c.t, c.q, strict=True):
        data.qpos[:] = qk
        mujoco.mj_kinematics(mech.model, data)
        x = data.site_xpos[mech.model.site(mech.task_site).id][:2]
        dev = max(dev, float(np.linalg.norm(law.plan.target(float(tk))[:2] - x)))
    cross = []
    h = float(mech.model.opt.timestep)
    for tc in run.crossings:
        if t_end is not None and tc > t_end + 1e-12:
            continue
        i = int(np.argmin(np.abs(c.t - (tc - h))))
        if i + 1 < len(c.t):
            m0 = asc_measure(mech, data, c.q[i])
            m1 = asc_measure(mech, data, c.q[i + 1])
            cross.append(float(c.t[i] + (c.t[i + 1] - c.t[i]) * m0 / (m0 - m1)))
        else:  # the run's last step: no state after it in the calls
            cross.append(float(tc))
    return {
        "completed": bool(run.completed),
        "error": run.error,
        "law_error": law.error,
        "windows_s": [list(w) for w in law.windows],
        "energy_J": energy,
        "max_abs_torque_Nm": {j: float(np.max(np.abs(c.tau[:, i]))) if len(c.t) else None
                              for i, j in enumerate(mech.actuated)},  # fmt: skip
        "max_abs_F0_N": float(np.max(np.abs(c.F0))) if len(c.t) else None,
        "max_path_deviation_m": dev,
        "asc_crossings_s": cross,
        "law_calls": len(c.t),
    }
