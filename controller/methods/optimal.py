r"""Method "optimal": the passage through each ASC planned as an optimal-control problem.

After Bordalba, Schoels, Ros, Porta & Diehl, "Direct collocation methods for trajectory
optimization in constrained robotic systems" (IEEE T-RO 2023): the motion through the
singularity is optimised with the closed-chain dynamics and the torque limits as
constraints, so its torques are finite by construction.

**Problem** (one per ASC crossing t_c of the active set S on the plan, on the window
[t0, t1] = [t_c − W, t_c + W], W = ``control.optimal_half_width`` shrunk to fit). State
x = (θR, θ̇R), control τ_S; the dynamics are the chain's forward dynamics in θR
(controller/reduced.py), θ̈R = M_r⁻¹ (B_r τ_S − h_r), which are regular at the ASC:

    min  ∫ (τᵀτ + w |P − P*|²) dt          (w = ``optimal_deviation_weight``)
    s.t. ẋ = (θ̇R, M_r⁻¹ (B_r τ − h_r)),
         |τ_j| ≤ 0.98 x the motor limit (``plant.torque_limit``; none if unlimited),
         |P − P*(t)| ≤ ``optimal_deviation``,   |θb − θb*(t)| ≤ ``optimal_orientation_deviation``,
         |sin θ2L| ≥ 0.05 (arm L reaches),
         x(t0) = x*(t0), x(t1) = x*(t1), θ̈R(t0) = θ̈R*(t0), θ̈R(t1) = θ̈R*(t1) (C2 joins).

Because the torques are bounded and the dynamics hold, the optimised motion meets the
consistency condition at its own crossing (eq. 49 for L1-L2-R1: H0 = 0 at sin θ3R = 0).

**Transcription**: Hermite-Simpson collocation (separated form) on ``optimal_nodes``
intervals, states and controls at the nodes and midpoints; the symbolic model (positions of
the chain from θR by arm L's closed-form inverse kinematics, J and J̇ θ̇ by automatic
differentiation, M and h as in controller/dynamics.py) is built with CasADi and solved with
IPOPT. Decision: CasADi 3.8 + IPOPT (pinned): exact sparse derivatives of a symbolic
closed-chain model and a robust interior-point NLP solver, as the paper above uses; scipy's
SLSQP would need dense finite-difference Jacobians of ~500 constraints. CasADi is imported
only when a passage is solved (the law itself is numpy).

**Cache**: a solved passage is stored in the disk cache (controller/disk_cache.py, kind
"optimal": ``$ASC_TESTBED_CACHE``, default ``~/.cache/asc-testbed``, /optimal), keyed by a
SHA-256 of everything it depends on (the model, the motion, the set, the window, the limits,
these keys, the source of every file of the controller package and the package's version).
The motion's duration is not in it: the NLP sees the plan only on its window (the duration
enters through the window's edges, which are in the key), so runs of other lengths through
the same window share one solve.

**The reference and the law**: between nodes the reference is a cubic Hermite interpolant of
θR and of θ̇R (C2: θ̈R is continuous, and equal to the plan's at the joins), the torque a
quadratic through the node, midpoint and node values; the torque limit is imposed on its
Bernstein coefficients (U_k, 2 Um_k − (U_k + U_k+1)/2, U_k+1), so it holds between the points
too. The C2 joins fix the torques at the window's edges to the plan's own: where those exceed
the limit, no passage exists and the error says so before IPOPT runs. The law is the PD law
of method "none" on this reference (computed torque plus PD); its neighbourhoods are the
windows, where under feedback the actual crossing's H is small but not exactly 0, so F0 (for
another set its internal force f) is the damped solution of OptimalLaw (→ the reference's
own f*(t) at the crossing), with eq. 56's deviation where it differs from H / s.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, fields

import numpy as np
import numpy.typing as npt

from controller import disk_cache
from controller.actuation import ActuationSet
from controller.compiled import scalar
from controller.errors import ScenarioError
from controller.formulas import arm_inertia, arm_rows
from controller.kinematics import right_arm_to_chain
from controller.law import PAPER_SET, ASCLaw
from controller.params import Scenario
from controller.trajectory import PlannedMotion

__all__ = ["GUARD_FACTOR", "Passage", "passage_windows", "solve_passage", "passages",
           "OptimalReference", "OptimalLaw", "reference_forces"]  # fmt: skip

GUARD_FACTOR = 2.0
"""The clip of F0 (f) in a window, in units of the reference's own peak |F0| there."""

MU_FRACTION = 0.05
"""μ of the damped internal force in a window, in units of the peak |s| on the passage."""

TORQUE_HEADROOM = 1.0
"""The passage's torques are planned to this fraction of the motor limit: the rest is left to
the PD feedback (with 40 nodes the tracking adds ~2 % of the limit at a saturated stretch,
tests/test_optimal_lqr.py)."""

MIN_SIN_THETA2L = 0.05
"""|sin θ2L| kept above this on the optimised motion (arm L away from its singularity)."""


@dataclass(frozen=True)
class Passage:
    """One optimised window: nodes and midpoints of x = (θR, θ̇R) and τ_S, and the solve."""

    t0: float
    t1: float
    t_c: float
    t: np.ndarray
    """Node times (N + 1,), s."""
    X: np.ndarray
    """(N + 1, 6) states at the nodes."""
    A: np.ndarray
    """(N + 1, 3) θ̈R at the nodes (the dynamics at X, U), rad/s²."""
    U: np.ndarray
    """(N + 1, 3) torques at the nodes, N m."""
    Um: np.ndarray
    """(N, 3) torques at the midpoints, N m."""
    status: str
    iterations: int
    objective: float
    """∫ (τᵀτ + w |P - P*|²) dt at the optimum, (N m)² s."""
    solve_s: float
    max_deviation_m: float
    max_abs_torque_Nm: float
    max_orientation_rad: float

    def info(self) -> dict[str, object]:
        """The summary row of this passage (summary.json's optimal_passages)."""
        return {"window_s": [self.t0, self.t1], "t_asc_s": self.t_c, "status": self.status,
                "iterations": self.iterations, "objective_Nm2s": self.objective,
                "solve_s": self.solve_s, "nodes": len(self.t) - 1,
                "planned_max_path_deviation_m": self.max_deviation_m,
                "planned_max_orientation_deviation_rad": self.max_orientation_rad,
                "planned_max_abs_torque_Nm": self.max_abs_torque_Nm}  # fmt: skip

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(θR, θ̇R, θ̈R, τ) of the reference at t in [t0, t1] (module text)."""
        n = len(self.t) - 1
        h = (self.t1 - self.t0) / n
        k = min(max(int((t - self.t0) / h), 0), n - 1)
        s = (t - self.t[k]) / h
        s2, s3 = s * s, s * s * s
        h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
        d00, d10, d01, d11 = 6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s
        th0, th1 = self.X[k, :3], self.X[k + 1, :3]
        v0, v1 = self.X[k, 3:], self.X[k + 1, 3:]
        a0, a1 = self.A[k], self.A[k + 1]
        th = h00 * th0 + h10 * h * v0 + h01 * th1 + h11 * h * v1
        v = h00 * v0 + h10 * h * a0 + h01 * v1 + h11 * h * a1
        a = (d00 * v0 + d10 * h * a0 + d01 * v1 + d11 * h * a1) / h
        u = (2 * (s - 0.5) * (s - 1) * self.U[k] - 4 * s * (s - 1) * self.Um[k]
             + 2 * s * (s - 0.5) * self.U[k + 1])  # fmt: skip
        return th, v, a, u


_ARRAYS = ("t", "X", "A", "U", "Um")
"""The array fields of a Passage (stored as arrays in the cache; the rest as JSON)."""


def passage_windows(scenario: Scenario, S: ActuationSet) -> list[tuple[float, float, float]]:
    """(t0, t1, t_c) around each ASC crossing of S on the plan, half-width W shrunk to fit the
    motion and half the gap to the neighbouring crossings."""
    from controller.asc import planned_crossings

    T = scenario.trajectory.duration
    W = float(scenario.control.optimal_half_width)
    tc = planned_crossings(scenario.system, scenario.trajectory,  # planner.planned_asc_times'
                           min(scenario.sim.plan_timestep, 0.01), (S,))[S.name]  # grid
    out = []
    for k, t in enumerate(tc):
        w = min(W, t, T - t)
        if k > 0:
            w = min(w, 0.5 * (t - tc[k - 1]))
        if k + 1 < len(tc):
            w = min(w, 0.5 * (tc[k + 1] - t))
        if w <= 0.0:
            raise ScenarioError(f"method 'optimal': no room for a window at the ASC t = {t:.4f} s")
        out.append((float(t - w), float(t + w), float(t)))
    return out


def _symbolic(sys, S: ActuationSet, sigma_L: int):
    """CasADi Function (θR, θ̇R, τ) -> (θ̈R, (P, θb), sin²θ2L) of the chain (module text)."""
    import casadi as ca

    a0, a1, a2, b1, b2, b3 = sys.a0, sys.a1, sys.a2, sys.b1, sys.b2, sys.b3
    m1, m2, m3, g, I3 = sys.m1, sys.m2, sys.m3, sys.g, sys.inertia3
    th, dth, tau = ca.SX.sym("th", 3), ca.SX.sym("dth", 3), ca.SX.sym("tau", 3)
    t1, t12, t123 = th[0], th[0] + th[1], th[0] + th[1] + th[2]
    xp = a0 + a1 * ca.cos(t1) + a2 * ca.cos(t12) + b3 * ca.cos(t123)
    yp = a1 * ca.sin(t1) + a2 * ca.sin(t12) + b3 * ca.sin(t123)
    tb = t123 - math.pi
    x, y = xp - b3 * ca.cos(tb), yp - b3 * ca.sin(tb)  # wrist B, from arm L's base
    c2 = (x * x + y * y - a1 * a1 - a2 * a2) / (2 * a1 * a2)
    s2sq = 1 - c2 * c2
    s2 = sigma_L * ca.sqrt(s2sq)
    A = (a1 + a2 * c2) * x + a2 * s2 * y
    B = (a1 + a2 * c2) * y - a2 * s2 * x
    l1, l2 = ca.atan2(B, A), ca.atan2(s2, c2)
    q = ca.vertcat(l1, l2, tb - l1 - l2, th[0], th[1], th[2], xp, yp, tb)
    J = ca.jacobian(q, th)
    dq = J @ dth
    c = ca.jacobian(dq, th) @ dth  # J̇ θ̇R
    M = ca.SX.zeros(9, 9)
    h = ca.SX.zeros(9)
    for k in (0, 3):  # the arm blocks: controller/formulas.py, on SX (the kernels' source)
        q1, q2 = q[k], q[k + 1]
        c2 = ca.cos(q2)
        M[k, k], M[k, k + 1], M[k + 1, k + 1] = arm_inertia(a1, b1, b2, m1, m2, c2)
        M[k + 1, k] = M[k, k + 1]
        h[k], h[k + 1] = arm_rows(a1, b1, b2, m1, m2, g, ca.cos(q1), ca.sin(q2), c2,
                                  ca.cos(q1 + q2), dq[k], dq[k + 1], 0.0, 0.0)  # fmt: skip
    M[6, 6] = M[7, 7] = m3
    M[8, 8] = I3
    h[7] = m3 * g
    Mr = J.T @ M @ J
    hr = J.T @ (M @ c + h)
    Br = ca.horzcat(*[J[i, :].T for i in S.indices])
    ddth = ca.solve(Mr, Br @ tau - hr)
    return ca.Function("chain", [th, dth, tau], [ddth, ca.vertcat(xp, yp, tb), s2sq])


def _plan_state(plan: PlannedMotion, t: npt.ArrayLike):
    q, dq, ddq = plan.joints(np.asarray(t, dtype=float))
    return q[..., 3:6], dq[..., 3:6], ddq[..., 3:6], plan.pose(np.asarray(t, dtype=float))[0]


def _cache_inputs(scenario: Scenario, S: ActuationSet, window, limits) -> dict:
    """What a passage depends on besides the controller's source (controller.disk_cache)."""
    c = scenario.control
    motion = {k: v for k, v in asdict(scenario.trajectory).items() if k != "duration"}
    data = {"system": asdict(scenario.system), "trajectory": motion,  # no duration: module text
            "set": S.name, "window": window, "limits": [float(x) for x in limits],
            "keys": [c.optimal_deviation, c.optimal_orientation_deviation, c.optimal_nodes,
                     c.optimal_deviation_weight]}  # fmt: skip
    return data


def solve_passage(scenario: Scenario, S: ActuationSet, window: tuple[float, float, float],
                  limits: npt.ArrayLike) -> Passage:  # fmt: skip
    """Solve the window's NLP (module text) with IPOPT.

    Raises:
        ScenarioError: IPOPT finds no feasible passage (the message says which window and
            what IPOPT reported; a larger optimal_deviation or torque limit may help).
    """
    import casadi as ca

    sys, tr, c = scenario.system, scenario.trajectory, scenario.control
    sigma_L = int(tr.elbows[0])
    F = _symbolic(sys, S, sigma_L)
    t0, t1, tc = window
    N = int(c.optimal_nodes)
    h = (t1 - t0) / N
    tn = t0 + h * np.arange(N + 1)
    tm = tn[:-1] + 0.5 * h
    plan = PlannedMotion(sys, tr)
    thn, dthn, ddthn, posen = _plan_state(plan, tn)
    _, _, _, posem = _plan_state(plan, tm)
    lim = TORQUE_HEADROOM * np.asarray(limits, dtype=float)
    from controller.reduced import inverse_dynamics

    for k, t_join in ((0, t0), (N, t1)):  # C2 joins fix τ there: the plan's own torques
        tau_join = inverse_dynamics(sys, S, thn[k], dthn[k], ddthn[k], sigma_L)
        over = np.abs(tau_join) > lim
        if np.any(over):
            j = int(np.argmax(over))
            raise ScenarioError(
                f"method 'optimal': the plan needs |τ_{S.joints[j]}| = {abs(tau_join[j]):.3g} "
                f"N m > the limit {lim[j]:.3g} N m at t = {t_join:.4f} s, the edge of the "
                f"window around the ASC at {tc:.4f} s, where the passage joins it; widen "
                "control.optimal_half_width or raise the torque limit"
            )
    opti = ca.Opti()
    X, Xm = opti.variable(6, N + 1), opti.variable(6, N)
    U, Um = opti.variable(3, N + 1), opti.variable(3, N)
    Fn, Fm = F.map(N + 1), F.map(N)
    an, Pn, sn = Fn(X[:3, :], X[3:, :], U)
    am, Pm, sm = Fm(Xm[:3, :], Xm[3:, :], Um)
    fn = ca.vertcat(X[3:, :], an)
    fm = ca.vertcat(Xm[3:, :], am)
    opti.subject_to(Xm == 0.5 * (X[:, :-1] + X[:, 1:]) + h / 8 * (fn[:, :-1] - fn[:, 1:]))
    opti.subject_to(X[:, 1:] - X[:, :-1] == h / 6 * (fn[:, :-1] + 4 * fm + fn[:, 1:]))
    opti.subject_to(X[:, 0] == np.r_[thn[0], dthn[0]])
    opti.subject_to(X[:, N] == np.r_[thn[-1], dthn[-1]])
    opti.subject_to(an[:, 0] == ddthn[0])
    opti.subject_to(an[:, N] == ddthn[-1])
    dn = ca.sum1((Pn[:2, :] - posen[:, :2].T) ** 2)
    dm = ca.sum1((Pm[:2, :] - posem[:, :2].T) ** 2)
    dev, dev_b = float(c.optimal_deviation), float(c.optimal_orientation_deviation)
    opti.subject_to(dn <= dev * dev)
    opti.subject_to(dm <= dev * dev)
    bn, bm = Pn[2, :] - posen[:, 2][None, :], Pm[2, :] - posem[:, 2][None, :]
    bn, bm = ca.atan2(ca.sin(bn), ca.cos(bn)), ca.atan2(ca.sin(bm), ca.cos(bm))  # wrapped
    opti.subject_to(opti.bounded(-dev_b, bn, dev_b))
    opti.subject_to(opti.bounded(-dev_b, bm, dev_b))
    opti.subject_to(sn >= MIN_SIN_THETA2L**2)
    opti.subject_to(sm >= MIN_SIN_THETA2L**2)
    for j in range(3):
        if math.isfinite(lim[j]):
            opti.subject_to(opti.bounded(-lim[j], U[j, :], lim[j]))
            # the quadratic through (U_k, Um_k, U_k+1) stays in the hull of its Bernstein
            # coefficients U_k, b1, U_k+1 (this also bounds Um = (U_k + 2 b1 + U_k+1) / 4)
            b1 = 2 * Um[j, :] - 0.5 * (U[j, :-1] + U[j, 1:])
            opti.subject_to(opti.bounded(-lim[j], b1, lim[j]))
    w = float(c.optimal_deviation_weight)
    cost_n = ca.sum1(U**2) + w * dn
    cost_m = ca.sum1(Um**2) + w * dm
    opti.minimize(h / 6 * (ca.sum2(cost_n[:, :-1]) + 4 * ca.sum2(cost_m) + ca.sum2(cost_n[:, 1:])))
    # initial guess: the plan, torques 0 (the plan's own are unbounded at the ASC)
    opti.set_initial(X, np.vstack([thn.T, dthn.T]))
    thm, dthm, _, _ = _plan_state(plan, tm)
    opti.set_initial(Xm, np.vstack([thm.T, dthm.T]))
    opti.set_initial(U, 0.0)
    opti.set_initial(Um, 0.0)
    opti.solver("ipopt", {"print_time": False, "show_eval_warnings": False},
                {"print_level": 0, "sb": "yes", "tol": 1e-10, "acceptable_tol": 1e-8,
                 "max_iter": 1000, "mu_strategy": "adaptive"})  # fmt: skip
    t_start = time.perf_counter()
    try:
        sol = opti.solve()
        get = sol.value
        stats = sol.stats()
    except RuntimeError:
        stats = opti.stats()
        raise ScenarioError(
            f"method 'optimal': no feasible passage through the ASC at t = {tc:.4f} s in "
            f"[{t0:.4f}, {t1:.4f}] s (IPOPT: {stats.get('return_status', '?')}); allow a "
            "larger control.optimal_deviation or torque limit, or a wider window"
        ) from None
    solve_s = time.perf_counter() - t_start
    Xv, Uv, Umv = np.asarray(get(X)).T, np.asarray(get(U)).T, np.asarray(get(Um)).T
    if Uv.ndim == 1:
        Uv, Umv = Uv[:, None], Umv[:, None]
    Av = np.asarray(get(an)).T
    devs = np.sqrt(np.r_[np.atleast_1d(get(dn)), np.atleast_1d(get(dm))])
    dev_bs = np.abs(np.r_[np.atleast_1d(get(bn)), np.atleast_1d(get(bm))])
    return Passage(t0, t1, tc, tn, Xv, Av, Uv, Umv, str(stats["return_status"]),
                   int(stats["iter_count"]), float(get(opti.f)), solve_s,
                   float(devs.max()),
                   float(np.abs(np.r_[Uv.ravel(), Umv.ravel()]).max()), float(dev_bs.max()))


def passages(scenario: Scenario, S: ActuationSet | None = None) -> list[Passage]:
    """Every window's passage, from the cache or solved (and then cached)."""
    from controller.realtime.clock import motor_limits

    S = S or ActuationSet(tuple(scenario.control.actuated))
    lim = motor_limits(scenario, S.joints)[:3]
    out = []
    for w in passage_windows(scenario, S):
        inputs = _cache_inputs(scenario, S, w, lim)
        p = _cached_passage(inputs)
        if p is None:
            with disk_cache.exclusive("optimal", inputs):
                p = _cached_passage(inputs)  # solved by another process while this one waited
                if p is None:
                    p = solve_passage(scenario, S, w, lim)
                    meta = {f.name: getattr(p, f.name) for f in fields(Passage)
                            if f.name not in _ARRAYS}  # fmt: skip
                    disk_cache.store("optimal", inputs, {**{k: getattr(p, k) for k in _ARRAYS},
                                                         "meta": json.dumps(meta)})  # fmt: skip
        out.append(p)
    return out


def _cached_passage(inputs: dict) -> Passage | None:
    """The passage stored under these inputs, or None (a miss)."""
    z = disk_cache.load("optimal", inputs)
    if z is None or not all(k in z for k in (*_ARRAYS, "meta")):
        return None
    return Passage(**{k: z[k] for k in _ARRAYS}, **json.loads(str(z["meta"])))


class OptimalReference:
    """The plan with each window replaced by its passage (PlannedMotion's joints/times)."""

    def __init__(self, base: PlannedMotion, passages_: list[Passage], sigma_L: int):
        self.base = base
        self.passages = tuple(passages_)
        self.sigma_L = sigma_L

    @property
    def system(self):
        return self.base.system

    @property
    def trajectory(self):
        return self.base.trajectory

    def times(self, timestep: float) -> np.ndarray:
        return self.base.times(timestep)

    def passage_at(self, t: float) -> Passage | None:
        for p in self.passages:
            if p.t0 <= t <= p.t1:
                return p
        return None

    def right(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(θR, θ̇R, θ̈R) of the reference at t."""
        p = self.passage_at(t)
        if p is not None:
            return p.sample(t)[:3]
        q, dq, ddq = self.base.joints(np.asarray(t, dtype=float))
        return q[3:6], dq[3:6], ddq[3:6]

    def joints(self, t: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, q̇, q̈), each (..., 9); exactly the plan outside the windows."""
        t = np.asarray(t, dtype=float)
        q, dq, ddq = self.base.joints(t)
        flat = t.reshape(-1)
        inside = [i for i, x in enumerate(flat) if self.passage_at(float(x)) is not None]
        if not inside:
            return q, dq, ddq
        q, dq, ddq = (a.reshape(-1, 9).copy() for a in (q, dq, ddq))
        R = np.array([np.concatenate(self.right(float(flat[i]))) for i in inside])
        qc, dqc, ddqc = right_arm_to_chain(self.system, R[:, :3], R[:, 3:6], R[:, 6:], self.sigma_L)
        q[inside], dq[inside], ddq[inside] = qc, dqc, ddqc
        shape = t.shape + (9,)
        return q.reshape(shape), dq.reshape(shape), ddq.reshape(shape)


def reference_forces(scenario: Scenario, S: ActuationSet, p: Passage,
                     ts: npt.ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(f, s) of the passage at the times ts (default 400 points of its window).

    f (N): λ from the regular forward dynamics [[M, -Φ_qᵀ], [Φ_q, 0]] [q̈; λ] =
    [B τ - h; -Φ̇_q q̇] with the passage's torques, f = g · λ (controller/internal_force.py;
    F0 for L1-L2-R1). s: the law's denominator of f = H / s at the passage's state, a2 a3
    sin θ3R (m²) for L1-L2-R1 (eq. 57), else Consistency.s (eq. 57').
    """
    from controller.actuation import selection_matrix
    from controller.dynamics import bias, constraint_bias, constraint_jacobian, mass_matrix
    from controller.internal_force import Consistency, force_direction

    sys, sigma_L = scenario.system, int(scenario.trajectory.elbows[0])
    if ts is None:
        ts = p.t0 + (p.t1 - p.t0) * (np.arange(400) + 0.5) / 400
    ts = np.asarray(ts, dtype=float)
    f, s = np.empty(len(ts)), np.empty(len(ts))
    B = selection_matrix(S)
    th, v, _, u = (np.array(x) for x in zip(*(p.sample(float(t)) for t in ts), strict=True))
    q, dq, _ = right_arm_to_chain(sys, th, v, np.zeros_like(th), sigma_L)  # vectorised
    Phi = constraint_jacobian(sys, q)
    n = len(ts)
    K = np.zeros((n, 15, 15))
    K[:, :9, :9] = mass_matrix(sys, q)
    K[:, :9, 9:] = -np.swapaxes(Phi, -1, -2)
    K[:, 9:, :9] = Phi
    rhs = np.concatenate([u @ B.T - bias(sys, q, dq), -constraint_bias(sys, q, dq)], axis=-1)
    lam = np.linalg.solve(K, rhs[..., None])[..., 0][:, 9:]
    f[:] = np.einsum("ni,ni->n", force_direction(sys, S, q), lam)
    if S == PAPER_SET:
        s[:] = sys.a2 * sys.a3 * np.sin(th[:, 2])
    else:
        s[:] = [Consistency(sys, S, qi).s for qi in q]
    return f, s


def law_tables(scenario: Scenario, S: ActuationSet, grid: int):
    """(passages, tables) of the law: every window's passage (:func:`passages`) and its
    (ts, f*(ts), μ) on grid + 1 points (:func:`reference_forces`), read-only, built once per
    process for each passage's inputs (controller.disk_cache.memo: the runs of a study on
    random plants share them; the plant is not in a passage's inputs)."""
    from controller.realtime.clock import motor_limits

    lim = motor_limits(scenario, S.joints)[:3]
    inputs = {"passages": [_cache_inputs(scenario, S, w, lim)
                           for w in passage_windows(scenario, S)], "grid": int(grid)}  # fmt: skip

    def compute():
        found = tuple(passages(scenario, S))
        tables = []
        for p in found:
            ts = np.linspace(p.t0, p.t1, grid + 1)
            f, s = reference_forces(scenario, S, p, ts)
            tables.append((ts, f, MU_FRACTION * float(np.abs(s).max())))
        return found, tuple(tables)

    return disk_cache.memo("optimal-law", inputs, compute)


class OptimalLaw(ASCLaw):
    r"""Computed torque plus PD on the optimised reference; in the windows F0 (f) is the
    damped solution of  min (s f − H)² + μ² (f − f*(t))²,

        f = (s H + μ² f*(t)) / (s² + μ²),        μ = MU_FRACTION · max |s| on the passage,

    with f*(t) the reference's own force (:func:`reference_forces`), then clipped to
    ±GUARD_FACTOR x its peak. Away from the crossing (|s| ≫ μ) f = H / s, exact tracking; at
    the crossing f = f*(t), where H / s of the actual state (H small but not 0 under
    feedback) would be a spike; eq. 56 deviates α where f ≠ H / s."""

    GRID = 2000
    """Points of each window's f*(t) table (linear interpolation)."""

    def __init__(self, scenario: Scenario):
        super().__init__(scenario)
        if self.S.redundant:
            raise ScenarioError(f"method 'optimal' needs a 3-joint set, got {self.S.name}")
        found, tables = law_tables(scenario, self.S, self.GRID)
        self.passages = list(found)
        self.windows = [(p.t0, p.t1) for p in self.passages]
        self.plan = OptimalReference(self.plan, self.passages, self.sigma_L)
        self.guarded = bool(self.passages)
        self._tables = list(tables)
        peaks = [float(np.abs(f).max()) for _, f, _ in self._tables]
        self.F0_bound = GUARD_FACTOR * max(peaks) if peaks else self.F0_bound
        self.info = [{**p.info(), "planned_max_abs_F0_N": pk, "guard_F0_N": GUARD_FACTOR * pk,
                      "mu": tb[2]}
                     for p, pk, tb in zip(self.passages, peaks, self._tables, strict=True)]
        self._t = 0.0

    def evaluate(self, t: float, thR, dthR):
        self._t = float(t)
        return super().evaluate(t, thR, dthR)

    def evaluate_reference(self, t: float, thR, dthR):
        self._t = float(t)
        return super().evaluate_reference(t, thR, dthR)

    def reference_force(self, t: float) -> tuple[float, float]:
        """(f*(t), μ) of the window containing t, N and the unit of s; (0, 0) outside."""
        for ts, f, mu in self._tables:
            if ts[0] <= t <= ts[-1]:
                return float(np.interp(t, ts, f)), mu
        return 0.0, 0.0

    def _default_windows(self) -> list[tuple[float, float]]:
        return []  # set in __init__ from the passages

    def bounded_F0(self, H0: float, z: float) -> float:
        """The guard for L1-L2-R1: F0 of eq. 57 clipped to ±F0_bound, N."""
        return self.bounded_force(H0, self.sys.a2 * self.sys.a3 * z)

    def bounded_force(self, H: float, s: float) -> float:
        """The damped force of the class text, clipped to ±F0_bound, N (finite at s = 0)."""
        fr, mu = self.reference_force(self._t)
        den = s * s + mu * mu
        if den == 0.0:
            return math.copysign(self.F0_bound, H) if H != 0.0 else 0.0
        return max(-self.F0_bound, min(self.F0_bound, (s * H + mu * mu * fr) / den))

    def planned_joints(self, t: float):
        """(q, q̇, q̈) of the reference at t, as 9-lists."""
        p = self.plan.passage_at(t)
        if p is None:
            return super().planned_joints(t)
        th, v, a, _ = p.sample(t)
        return scalar.chain_from_right(self.sys, list(th), list(v), list(a), self.sigma_L, t)

    def extra_summary(self) -> dict[str, object]:
        return {"optimal_passages": self.info, "guard_F0_N": self.F0_bound}

    def kernel_mirrored(self) -> bool:
        """The kernel mirrors exactly this class (a subclass runs its Python law)."""
        return type(self) is OptimalLaw

    def kernel_pack(self, p: np.ndarray, put) -> None:
        """Rule "damped" and the passages: PAS_SIZE floats of header each (t0, t1, N, the
        offsets of its nodes and of its force table, the table's length, μ), the nodes
        (N + 1 rows of NODE_SIZE: t, θR, θ̇R, θ̈R) and the force table (times, then f*)
        (controller/compiled/reference.py passage_sample, reference_force)."""
        from controller.compiled.chain import _NPAS, _OPAS, _RULE
        from controller.compiled.reference import PAS_SIZE, RULE_DAMPED

        p[_RULE] = RULE_DAMPED
        heads = np.zeros((len(self.passages), PAS_SIZE))
        p[_NPAS] = len(self.passages)
        p[_OPAS] = put(heads)  # filled below (put reads it when p is assembled)
        for i, (ps, (ts, f, mu)) in enumerate(zip(self.passages, self._tables, strict=True)):
            nodes = np.column_stack([ps.t, ps.X, ps.A])
            heads[i] = (ps.t0, ps.t1, len(ps.t) - 1, put(nodes), put(np.r_[ts, f]), len(ts), mu)
