"""The control law: PD command accelerations, the paper's ASC method, state → torques (section 7).

The chain has 3 degrees of freedom; its independent coordinates are the right arm's joints θR
(eq. 49 is written in them). Each evaluation takes only (t, θR, θ̇R), rebuilds the consistent
state of the chain by kinematics, and returns the actuator torques:

1. PD command (section 8): α = θ̈R*(t) + kd (θ̇R* - θ̇R) + kp (θR* - θR).
2. Outside the neighbourhood (eq. 57): θ̈R = α, F0 = H0 / (a2 a3 sin θ3R).
3. Inside it (method "paper"): F0 bounded by eq. 58, and θ̈R = α + α̂ with the weighted
   minimum-norm deviation α̂ = Ŵ⁻¹ K E0 / (Kᵀ Ŵ⁻¹ K) (eq. 56, v_i = Π_{k≠i} w_k), where
   E0 = a2 a3 F0 sin θ3R - H0 (eq. 51), so that eq. 49 holds with the bounded F0.
4. Torques: for L12-R1 by the paper's route (eqs. 47-48 for λR, 41-42 for λL, then 34-36),
   which stays finite at sin θ3R = 0.

For every other set of three joints, steps 2-4 are the same method written for the set's own
internal force f (the force along the line of its passive joints, controller/internal_force.py:
eq. 49' H = s f, eq. 58' for f_b, eq. 56' for α̂); for L12-R1 that is exactly the above. For a
redundant set (method "none" only) the torques are the weighted minimum norm of
:func:`controller.actuation.solve_torques`.

Decision (not in the paper): the neighbourhood with window = "threshold" is the interval
around each ASC of the planned motion where |F0| of eq. 57, evaluated on the planned motion
(α = θ̈R*), exceeds F0*; edges refined by bisection to 1e-9 s.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from controller.actuation import ActuationSet, solve_torques
from controller.asc import asc_sine
from controller.compiled import scalar
from controller.dynamics import bias, constraint_jacobian, mass_matrix
from controller.errors import ActuationError, ScenarioError, SimulationError
from controller.f0 import f0_bounded, f0_raw, h0_coefficients
from controller.formulas import axial_force, signed_ratio, wrap_array
from controller.formulas import wrap as wrap_angle
from controller.internal_force import (
    Consistency,
    bounded_force,
    force_direction,
    planned_internal_force,
)
from controller.kinematics import right_arm_to_chain
from controller.params import Scenario
from controller.trajectory import PlannedMotion

__all__ = [
    "PAPER_SET", "LawOutput", "ASCLaw", "threshold_windows", "state_thresholds", "wrap",
    "KERNEL_COPIES",
]

PAPER_SET = ActuationSet(("L1", "L2", "R1"))
"""The actuation set of section 7 for which the method "paper" is derived."""

KERNEL_COPIES = ("evaluate", "command", "planned_joints", "in_window", "_deviation",
                 "_evaluate_set", "_is_active", "bounded_F0", "bounded_force", "_general")
"""The methods of :class:`ASCLaw` whose work the compiled kernel (controller/compiled/fast.py)
copies: a subclass that overrides one of them is not mirrored (it runs its Python law)."""


wrap = wrap_array
"""Angle(s) wrapped to (-π, π] (controller.formulas.wrap_array; re-exported here)."""


@dataclass(frozen=True)
class LawOutput:
    """Everything one evaluation of the law produces (SI units)."""

    tau: np.ndarray
    """Actuator torques (n_S,), N m, in the order of the actuation set."""
    lam: np.ndarray
    """Wrist forces/moments [λ1L λ2L λ3L λ1R λ2R λ3R], N, N m."""
    F0_raw: float
    """F0 of eq. 57 with the command α (±inf exactly at the ASC), N. For another 3-joint
    set its internal force f of eq. 57' (controller/internal_force.py), for a redundant set
    the force of λR along link 2R."""
    F0: float
    """F0 (or f) acting on the chain (eq. 58 in the neighbourhood, eq. 57 outside), N."""
    in_window: bool
    """True inside the ASC neighbourhood with method "paper"."""
    alpha: np.ndarray
    """PD command accelerations of θR (3,), rad/s²."""
    alpha_hat: np.ndarray
    """Deviations α̂ (3,), rad/s² (zero outside the neighbourhood)."""
    q: np.ndarray
    """Consistent state (9,) rebuilt from θR."""
    dq: np.ndarray
    """Consistent velocities (9,)."""
    ddq: np.ndarray
    """Accelerations (9,) that the torques produce."""


class ASCLaw:
    """The law of one scenario: construct once, evaluate every step.

    Args:
        scenario: the resolved scenario.
        windows: neighbourhoods [(t0, t1), ...] in s; None computes them as the scenario says
            (explicit window, or threshold on the planned motion).
    """

    def __init__(self, scenario: Scenario, windows: list[tuple[float, float]] | None = None):
        self.scenario = scenario
        self.sys = scenario.system
        self.ctrl = scenario.control
        self.S = ActuationSet(tuple(self.ctrl.actuated))
        self.plan = PlannedMotion(self.sys, scenario.trajectory)
        self.sigma_L = int(scenario.trajectory.elbows[0])
        if self.ctrl.method == "paper" and self.S.redundant:
            raise ScenarioError(
                f"control.method = 'paper' bounds the internal force of a 3-joint set, not of "
                f"the redundant {self.S.name}"
            )
        self.guarded = self.ctrl.method == "paper"
        """True if the neighbourhoods apply eq. 58 and eq. 56 (subclasses may set it)."""
        self.F0_bound = float(self.ctrl.F0_max)
        """F0* of eq. 58 in the neighbourhoods, N (subclasses may set another bound)."""
        w = np.asarray(self.ctrl.weights, dtype=float)
        self._winv = 1.0 / w
        self.state_window = self.ctrl.window == "state" and self.guarded
        """True for window "state": active while the ASC measure of the state is small."""
        self.epsilon = self.epsilon_off = None
        if self.state_window:
            self.epsilon, self.epsilon_off = state_thresholds(scenario)
        self._active = False
        if windows is None:
            windows = self._default_windows()
        self.windows = [(float(a), float(b)) for a, b in windows]
        self.monitored = None if self.S.redundant else self.S
        """The set whose ASC crossings the run watches at every step (controller.verdict)."""
        self.asc_verdict = self.ctrl.method in ("paper", "none", "consistent", "optimal")
        """True if a crossing of the monitored set's ASC outside every neighbourhood fails the
        run (the torques of this law are unbounded there); subclasses that handle the ASC
        otherwise (switching) set it False."""

    def _default_windows(self) -> list[tuple[float, float]]:
        if self.ctrl.method != "paper" or self.ctrl.window == "state":
            return []
        if self.ctrl.window == "threshold":
            return threshold_windows(self.scenario)
        t0, t1 = self.ctrl.window
        return [(float(t0), float(t1))]

    def in_window(self, t: float) -> bool:
        """True if t lies in one of the time neighbourhoods (closed intervals)."""
        return any(a <= t <= b for a, b in self.windows)

    def reset(self) -> None:
        """The state at t = 0 (stateful laws: the state window's flag)."""
        self._active = False

    def _is_active(self, t: float, q) -> bool:
        """Whether the method acts at (t, state q): a time window, or the hysteresis of the
        state window on |s_S(q)| (controller.asc.asc_sine): on below epsilon, off above
        epsilon_off."""
        if not self.guarded:
            return False
        if not self.state_window:
            return self.in_window(t)
        m = abs(float(asc_sine(self.sys, self.S, np.asarray(q, dtype=float))))
        self._active = m < (self.epsilon_off if self._active else self.epsilon)
        return self._active

    def planned_joints(self, t: float):
        """(q*, q̇*, q̈*) of the plan at time t, as 9-lists."""
        tr = self.scenario.trajectory
        pose = [p + v * t for p, v in zip(tr.start, tr.velocity, strict=False)]
        return scalar.object_ik(self.sys, pose, tr.velocity, (0.0, 0.0, 0.0), tr.elbows, t)

    def command(self, t: float, thR, dthR) -> np.ndarray:
        """PD command accelerations α of θR, rad/s²."""
        qs, dqs, ddqs = self.planned_joints(t)
        kp, kd = self.ctrl.kp, self.ctrl.kd
        return np.array(
            [
                ddqs[3 + i] + kd * (dqs[3 + i] - dthR[i]) + kp * _wrap1(qs[3 + i] - thR[i])
                for i in range(3)
            ]
        )

    def _deviation(self, t: float, K, K0: float, z: float, alpha, q=None):
        """(F0_raw, F0, active, α̂) for the command α at a state q with eq. 49 terms K, K0, z."""
        sys = self.sys
        H0 = float(K[0] * alpha[0] + K[1] * alpha[1] + K[2] * alpha[2] + K0)
        F0r = float(f0_raw(sys, H0, z))
        active = self._is_active(t, q)
        if not active:
            return F0r, F0r, False, np.zeros(3)
        F0 = self.bounded_F0(H0, z)
        E0 = sys.a2 * sys.a3 * F0 * z - H0  # eq. 51
        wk = self._winv * np.asarray(K, dtype=float)
        den = float(wk @ np.asarray(K, dtype=float))
        if not den > 0.0:  # K1R = K2R = K3R = 0: no acceleration changes H0
            raise ActuationError(f"eq. 56 is degenerate at t = {t:.4f} s: K1R = K2R = K3R = 0")
        return F0r, F0, True, wk * (E0 / den)  # eq. 56

    def evaluate(self, t: float, thR, dthR) -> LawOutput:
        """Torques and diagnostics at time t for the right-arm state (θR, θ̇R) (fast path).

        Raises:
            KinematicsError: the left arm cannot close the chain at this state.
            ActuationError: the general torque solve is singular (an ASC with method "none").
        """
        sys = self.sys
        thR = [float(v) for v in thR]
        dthR = [float(v) for v in dthR]
        _check_finite(t, thR, dthR)
        alpha = self.command(t, thR, dthR)
        if self.S != PAPER_SET and not self.S.redundant:
            return self._evaluate_set(t, thR, dthR, alpha)
        q, dq, ddq = scalar.chain_from_right(sys, thR, dthR, alpha, self.sigma_L, t)
        K1, K2, K3, K0, z = scalar.h0_terms(sys, q, dq)
        F0r, F0, active, alpha_hat = self._deviation(t, (K1, K2, K3), K0, z, alpha, q)
        if active:
            q, dq, ddq = scalar.chain_from_right(sys, thR, dthR, alpha + alpha_hat, self.sigma_L, t)
        if self.S == PAPER_SET:
            _check_bounded(t, F0, z, self.ctrl.method)
            tau, lam = scalar.paper_route(sys, q, dq, ddq, F0)
            tau, lam = np.array(tau), np.array(lam)
        else:
            tau, lam = self._general(t, q, dq, ddq)
            F0r = F0 = _axial_force(q, lam)
        return LawOutput(
            tau, lam, F0r, F0, active, alpha, alpha_hat, np.array(q), np.array(dq), np.array(ddq)
        )

    def evaluate_reference(self, t: float, thR: npt.ArrayLike, dthR: npt.ArrayLike) -> LawOutput:
        """The same as :meth:`evaluate` through the vectorised reference modules (slow)."""
        sys = self.sys
        thR = np.asarray(thR, dtype=float)
        dthR = np.asarray(dthR, dtype=float)
        _check_finite(t, thR, dthR)
        qs, dqs, ddqs = self.plan.joints(np.asarray(t, dtype=float))
        k = self.ctrl
        alpha = ddqs[3:6] + k.kd * (dqs[3:6] - dthR) + k.kp * wrap(qs[3:6] - thR)
        if self.S != PAPER_SET and not self.S.redundant:
            return self._reference_set(t, thR, dthR, alpha)
        q, dq, _ = right_arm_to_chain(sys, thR, dthR, np.zeros(3), self.sigma_L, t=t)
        K, K0, z = h0_coefficients(sys, q, dq)
        F0r, F0, active, alpha_hat = self._deviation(t, K, float(K0), float(z), alpha, q)
        q, dq, ddq = right_arm_to_chain(sys, thR, dthR, alpha + alpha_hat, self.sigma_L, t=t)
        if self.S == PAPER_SET:
            _check_bounded(t, F0, float(z), self.ctrl.method)
            tau, lam = paper_route_torques(self.scenario, q, dq, ddq, F0)
        else:
            tau, lam = self._general(t, q, dq, ddq)
            F0r = F0 = _axial_force(q, lam)
        return LawOutput(tau, lam, F0r, F0, active, alpha, alpha_hat, q, dq, ddq)

    def evaluate_general(self, t: float, thR, dthR) -> LawOutput:
        """The general route of every 3-joint set (what evaluate does for all sets but
        L12-R1), also for L12-R1, where it equals evaluate (tests/test_internal_force.py)."""
        thR = [float(v) for v in thR]
        dthR = [float(v) for v in dthR]
        _check_finite(t, thR, dthR)
        return self._evaluate_set(t, thR, dthR, self.command(t, thR, dthR))

    def _evaluate_set(self, t: float, thR, dthR, alpha) -> LawOutput:
        """evaluate for a 3-joint set other than L12-R1: its internal force f
        (controller/internal_force.py), eqs. 49', 57', 58', 56'."""
        sys, S = self.sys, self.S
        q, dq, ddq = (np.array(x) for x in
                      scalar.chain_from_right(sys, thR, dthR, alpha, self.sigma_L, t))  # fmt: skip
        c = Consistency(sys, S, q)
        M = mass_matrix(sys, q)
        b = M @ ddq + bias(sys, q, dq)
        H = c.H(b)
        f_raw = signed_ratio(H, c.s)
        f, alpha_hat = f_raw, np.zeros(3)
        active = self._is_active(t, q)
        if active:
            K = np.empty(3)
            for i in range(3):  # ∂q̈/∂θ̈R_i: the chain's accelerations at zero velocity
                e = np.zeros(3)
                e[i] = 1.0
                dd = scalar.chain_from_right(sys, thR, (0.0, 0.0, 0.0), e, self.sigma_L, t)[2]
                K[i] = c.H(M @ np.array(dd))
            f = self.bounded_force(H, c.s)
            wk = self._winv * K
            den = float(wk @ K)
            if not den > 0.0:
                raise ActuationError(f"eq. 56' is degenerate at t = {t:.4f} s: K = 0")
            alpha_hat = wk * ((c.s * f - H) / den)  # eqs. 51', 56'
            q, dq, ddq = (np.array(x) for x in scalar.chain_from_right(
                sys, thR, dthR, alpha + alpha_hat, self.sigma_L, t))  # fmt: skip
            b = M @ ddq + bias(sys, q, dq)
        elif not math.isfinite(f_raw):
            raise ActuationError(
                f"ASC of {S.name} at t = {t:.4f} s: its internal force f of eq. 57' is "
                f"unbounded and no neighbourhood covers t (method {self.ctrl.method!r})"
            )
        lam = c.lam(b, f)
        tau = c.torques(b, lam)
        if not np.all(np.isfinite(tau)):
            raise ActuationError(f"torques of {S.name} are not finite at t = {t:.4f} s")
        return LawOutput(tau, lam, f_raw, f, active, np.asarray(alpha), alpha_hat, q, dq, ddq)

    def _reference_set(self, t: float, thR, dthR, alpha) -> LawOutput:
        """evaluate_reference for a 3-joint set other than L12-R1, by another route: the 9x9
        solve of controller.actuation for f(α) = g · λ, which is affine in α at a fixed state;
        its slopes k_i = f(α + e_i) − f(α); the bound as the law's bounded_force with H = s f,
        s of internal_force.Consistency (eq. 58' depends on f alone: f / (1 + (f / 2F*)²);
        the damped force of "optimal" sees s); eq. 56' as
        α̂ = Ŵ⁻¹ k (f_b − f) / (kᵀ Ŵ⁻¹ k) (the same deviation: K = s k, E = s (f_b − f)).
        Singular exactly at an ASC (raises ActuationError there)."""
        sys, S = self.sys, self.S

        def solve(a):
            q, dq, ddq = right_arm_to_chain(sys, thR, dthR, a, self.sigma_L, t=t)
            tau, lam = solve_torques(sys, S, q, dq, ddq)
            return tau, lam, float(force_direction(sys, S, q) @ lam), (q, dq, ddq)

        tau, lam, f_raw, state = solve(alpha)
        f, alpha_hat = f_raw, np.zeros(3)
        active = self._is_active(t, state[0])
        if active:
            k = np.array([solve(alpha + np.eye(3)[i])[2] - f_raw for i in range(3)])
            s = Consistency(sys, S, state[0]).s  # the law's bound of (H, s) = (s f, s)
            f = self.bounded_force(f_raw * s, s)
            wk = self._winv * k
            alpha_hat = wk * ((f - f_raw) / float(wk @ k))
            tau, lam, _, state = solve(alpha + alpha_hat)
        return LawOutput(tau, lam, f_raw, f, active, np.asarray(alpha), alpha_hat, *state)

    def bounded_force(self, H: float, s: float) -> float:
        """f acting in a neighbourhood of a set other than L12-R1, N: eq. 58' with F* =
        F0_bound."""
        return bounded_force(H, s, self.F0_bound)

    def bounded_F0(self, H0: float, z: float) -> float:
        """F0 acting in a neighbourhood, N: eq. 58 with F0* = F0_bound (subclasses: a guard)."""
        return float(f0_bounded(self.sys, H0, z, self.F0_bound))

    def extra_columns(self, outputs: list[LawOutput]) -> dict[str, np.ndarray]:
        """Method-specific timeseries columns for the recorded outputs (none here)."""
        return {}

    def kernel_columns(self, rows: np.ndarray) -> dict[str, np.ndarray] | None:
        """:meth:`extra_columns` of samples that are all kernel rows (rows: (n, BUF_OUT),
        as :meth:`kernel_output` reads one), read off the rows at once instead of through
        n LawOutputs; None (here): build them from the LawOutputs. A run uses it only where
        the class that defines it also defines extra_columns and kernel_output (a subclass
        that changes either of those alone gets its own)."""
        return None

    def extra_summary(self) -> dict[str, object]:
        """Method-specific summary keys (none here; see controller/methods.py)."""
        return {}

    # --- the compiled kernel's view of the law (controller/compiled/fast.py) --------------
    def kernel_mirrored(self) -> bool:
        """True if the compiled kernel computes exactly this law from what
        :meth:`kernel_pack` writes. Here (methods "paper" and "none", any set): as long as
        the class overrides none of :data:`KERNEL_COPIES`. Each law class of
        controller/methods answers for exactly its own class (a subclass, which may change
        anything, runs its Python law unless it says otherwise)."""
        cls = type(self)
        return all(getattr(cls, name) is getattr(ASCLaw, name) for name in KERNEL_COPIES)

    def kernel_pack(self, p: np.ndarray, put) -> None:
        """Write the law's method into the kernel's parameters: p (N_PARAMS,; layout of
        controller/compiled/chain.py, its common part already filled) takes the law's kind
        p[_KIND] and neighbourhood rule p[_RULE] (controller/compiled/reference.py KIND_*,
        RULE_*) and its tables' counts and offsets; ``put(array) -> offset`` appends a table
        to the tail of p (controller.compiled.reference.pack). Here: the PD law of a 3-joint
        set writes nothing (kind PD, rule eq. 58); on a redundant set (method "none") the
        minimum-norm torques with all weights 1 (kind redundant: the set's rows of q, then
        the weights)."""
        if not self.S.redundant:
            return
        from controller.compiled.chain import _KIND, _OMETH
        from controller.compiled.reference import KIND_REDUNDANT

        p[_KIND] = KIND_REDUNDANT
        p[_OMETH] = put(np.r_[self.S.indices, np.ones(len(self.S.joints))])

    def kernel_output(self, out: LawOutput, row: np.ndarray) -> LawOutput:
        """The law's output of one kernel buffer row (row: its first BUF_OUT floats; out: the
        LawOutput read off it): out itself here."""
        return out

    def kernel_sync(self, buf: np.ndarray) -> None:
        """Take the kernel's state after calls (buf: FastLaw.buf): the state window's flag."""
        from controller.compiled.chain import BUF_ACTIVE

        self._active = bool(buf[BUF_ACTIVE] != 0.0)

    def _general(self, t, q, dq, ddq):
        tau, lam = solve_torques(self.sys, self.S, np.asarray(q), np.asarray(dq), np.asarray(ddq))
        if not np.all(np.isfinite(tau)):
            raise ActuationError(f"torques of {self.S.name} are not finite at t = {t:.4f} s")
        return tau, lam


def _check_finite(t: float, thR, dthR) -> None:
    if not all(math.isfinite(float(v)) for v in (*thR, *dthR)):
        raise SimulationError(f"the state θR, θ̇R is not finite at t = {t:.4f} s")


def _check_bounded(t: float, F0: float, z: float, method: str) -> None:
    """L12-R1 outside a neighbourhood exactly at sin θ3R = 0: F0 of eq. 57 is ±inf, so no
    finite torques exist (an ASC); the general 9x9 solve would return round-off garbage."""
    if not math.isfinite(F0):
        raise ActuationError(
            f"ASC of {PAPER_SET.name} at t = {t:.4f} s: sin θ3R = {z:.3g}, F0 of eq. 57 is "
            f"{F0} and no neighbourhood covers t (method {method!r})"
        )


def _axial_force(q, lam) -> float:
    """λR along link 2R, N: the F0 of eqs. 47-48, read off the actual wrist force (any set;
    controller.formulas.axial_force, the kernel's too)."""
    return axial_force(float(q[3] + q[4]), float(lam[3]), float(lam[4]))


_wrap1 = wrap_angle
"""One angle (float) wrapped to (-π, π] (controller.formulas.wrap, the kernel's _wrap)."""


def paper_route_torques(
    scenario: Scenario, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, F0: float
) -> tuple[np.ndarray, np.ndarray]:
    """Torques (T1L, T2L, T1R) and λ of L12-R1 for a given F0 (eqs. 34-48), finite at the ASC.

    λ3L = λ3R = 0 (eq. 30 with T3j = 0); λR from eqs. 47-48 with F2R = M2R / a2;
    λL = -(λR + F) with F = (m3 ẍp, m3 ÿp + m3 g) (eqs. 41-42); the torques are the residuals
    of the joint rows of M q̈ + h = B τ + Φ_qᵀ λ (eqs. 34-36).
    """
    sys = scenario.system
    b = mass_matrix(sys, q) @ ddq + bias(sys, q, dq)
    t12 = q[3] + q[4]
    c12, s12 = np.cos(t12), np.sin(t12)
    F2R = b[4] / sys.a2
    lam_R = np.array([-F2R * s12 + F0 * c12, F2R * c12 + F0 * s12])
    F = np.array([b[6], b[7]])
    lam_L = -(lam_R + F)
    lam = np.array([lam_L[0], lam_L[1], 0.0, lam_R[0], lam_R[1], 0.0])
    gen = constraint_jacobian(sys, q).T @ lam
    tau = np.array([b[0] - gen[0], b[1] - gen[1], b[3] - gen[3]])
    return tau, lam


def state_thresholds(scenario: Scenario) -> tuple[float, float]:
    """(epsilon, epsilon_off) of window "state": control.epsilon, or by default the mean
    |s_S| of the planned motion at the edges of the threshold windows of F0* (so that on the
    plan the state window opens and closes where the threshold window does); 0.1 if the plan
    has no threshold window. epsilon_off: control.epsilon_off, or 1.1 epsilon."""
    c = scenario.control
    eps = c.epsilon
    if eps is None:
        T = scenario.trajectory.duration  # (an edge past the plan's end is taken at T)
        edges = [min(t, T) for w in threshold_windows(scenario) for t in w]
        if edges:
            plan = PlannedMotion(scenario.system, scenario.trajectory)
            q = plan.joints(np.array(edges))[0]
            S = ActuationSet(tuple(c.actuated))
            eps = float(np.mean(np.abs(asc_sine(scenario.system, S, q))))
        else:
            eps = DEFAULT_EPSILON
    off = c.epsilon_off if c.epsilon_off is not None else min(0.999, 1.1 * eps)
    return float(eps), float(max(off, eps))


DEFAULT_EPSILON = 0.1
"""epsilon of a state window when the plan has no threshold window to take it from."""


def planned_F0(scenario: Scenario, t: npt.ArrayLike) -> np.ndarray:
    """F0 of eq. 57 on the planned motion (α = θ̈R*), N, at times t (vectorised)."""
    plan = PlannedMotion(scenario.system, scenario.trajectory)
    qs, dqs, ddqs = plan.joints(t)
    K, K0, z = h0_coefficients(scenario.system, qs, dqs)
    H0 = np.einsum("...i,...i->...", K, ddqs[..., 3:6]) + K0
    return f0_raw(scenario.system, H0, z)


@functools.lru_cache(maxsize=64)
def _planned_force_grid(system, trajectory, joints: tuple[str, ...], dt: float) -> np.ndarray:
    """|F0| (|f| for another set) of the plan on the grid k dt, read-only: it depends on the
    motion only, so the threshold windows of many F0* (a sweep) share one evaluation."""
    sc = Scenario(system=system, trajectory=trajectory)
    t = np.arange(int(round(trajectory.duration / dt)) + 1) * dt
    S = ActuationSet(joints)
    f = np.abs(planned_F0(sc, t) if S == PAPER_SET else planned_internal_force(sc, S, t))
    f.setflags(write=False)
    return f


def threshold_windows(scenario: Scenario, dt: float | None = None) -> list[tuple[float, float]]:
    """Neighbourhoods where |F0| (eq. 57; for another 3-joint set its internal force f of
    eq. 57', controller/internal_force.py) on the planned motion exceeds F0*, in s.

    Sampled on the simulation grid, each edge refined by bisection to 1e-9 s; a window that
    reaches the plan's end closes at T + END_MARGIN_S (beyond the roundoff of the clock).
    Computed once per process for each (system, motion, set, F0*, dt): the plant is not in it.
    """
    dt = scenario.sim.plan_timestep if dt is None else dt
    return list(_threshold_windows(scenario.system, scenario.trajectory,
                                   tuple(scenario.control.actuated),
                                   float(scenario.control.F0_max), float(dt)))  # fmt: skip


END_MARGIN_S = 1e-6
"""How far past the plan's end a threshold window that reaches it closes, s: far above the
roundoff of a clock summed from time steps (~1e-12 s over 10^5 steps), far below a step."""


@functools.lru_cache(maxsize=256)
def _threshold_windows(system, trajectory, joints: tuple[str, ...], F0_max: float,
                       dt: float) -> tuple[tuple[float, float], ...]:  # fmt: skip
    scenario = Scenario(system=system, trajectory=trajectory)
    T = trajectory.duration
    t = np.arange(int(round(T / dt)) + 1) * dt
    S = ActuationSet(joints)
    if S == PAPER_SET:
        force = planned_F0
    else:

        def force(sc: Scenario, tt: np.ndarray) -> np.ndarray:
            return planned_internal_force(sc, S, tt)

    over = _planned_force_grid(scenario.system, scenario.trajectory, S.joints, float(dt)) > F0_max

    def g(tt: float) -> bool:
        return bool(abs(force(scenario, np.array([tt]))[0]) > F0_max)

    def edge(lo: float, hi: float, rising: bool) -> float:
        while hi - lo > 1e-9:
            mid = 0.5 * (lo + hi)
            if g(mid) == rising:
                hi = mid
            else:
                lo = mid
        return 0.5 * (lo + hi)

    out = []
    i, n = 0, len(t)
    while i < n:
        if not over[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and over[j + 1]:
            j += 1
        t0 = t[0] if i == 0 else edge(t[i - 1], t[i], True)
        # a window that reaches the plan's end closes END_MARGIN_S past it: the simulated
        # clock, a sum of time steps, ends a few 1e-12 s either side of T, and a window
        # closed at T exactly left the last step's law calls out of it (the unbounded F0
        # of eq. 57 there: 373 N and 57 N m at the final state of a 3 s friction run)
        t1 = t[-1] + END_MARGIN_S if j == n - 1 else edge(t[j], t[j + 1], False)
        out.append((float(t0), float(t1)))
        i = j + 1
    return tuple(out)
