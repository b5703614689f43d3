r"""Method "lqr": a time-varying LQR around a consistent reference, with no inverse dynamics.

After Bordalba, Porta & Ros, "A singularity-robust LQR controller for parallel robots" (IROS
2018): a trajectory that crosses a singularity is tracked by a time-varying LQR on the
linearised constrained dynamics instead of by computed torque, which needs no inverse
dynamics at the singularity.

**Reference** (``control.lqr_reference``): "optimal" (controller/methods/optimal.py, any 3-joint
set) or "consistent" (controller/methods/consistent.py, L1-L2-R1): x*(t) = (θR*, θ̇R*) and its
torques τ*(t), which are finite because the reference is consistent (the passage's own
torques in an optimal window; elsewhere the reference law's torques at the reference state,
where its PD terms vanish), tabulated every ``GRID_S``; with the gains below cached like
the passages (:func:`_cache_inputs`, controller/disk_cache.py), so that a study pays them
once per law, not per run.

**Model**: the chain's forward dynamics in θR (controller/reduced.py),
ẋ = f(x, τ) = (θ̇R, M_r⁻¹ (B_r τ − h_r)), regular at every ASC. Linearised on the reference,

    δẋ = A(t) δx + B(t) δτ,   A = ∂f/∂x (central differences, step 1e-6),
                              B = (0; M_r⁻¹ B_r) (exact),

B loses rank at the ASC (B_r is singular there): the actuators cannot accelerate the chain
along one direction for an instant. The LQR does not invert B, so that is harmless.

**Gains**: the cost ∫ (δxᵀ Q δx + δτᵀ R δτ) dt with Q = diag(q_θ I, q_θ̇ I), R = r I
(``control.lqr_weights``) over the whole motion gives the Riccati equation, integrated
backwards from P(T) = the algebraic solution at the final instant (scipy's CARE solver):

    −Ṗ = Aᵀ P + P A − P B R⁻¹ Bᵀ P + Q,   K(t) = R⁻¹ B(t)ᵀ P(t)

(scipy.integrate.solve_ivp, RK45, rtol 1e-8, on the grid, A and B linear between grid
points). The law applies

    τ = τ*(t) − K(t) (x − x*(t))

at every call (K and τ* linear in t between grid points); a controller on a clock calls it at
its ticks. The angle errors are wrapped. Decision (not in the cited paper): the default
weights (25, 0.5, 1) give about the bandwidth of the PD law of the other methods (10 rad/s,
damping 1, on a joint of 0.05 kg m²), so that the comparison is of the structure, not the
gain.

The law's other outputs (λ, F0 as the set's internal force f) come from the regular forward
dynamics at the state with these torques; its "neighbourhoods" are the reference's windows,
for the record only (it has no inverse dynamics to fail there, so a crossing outside them
does not end a run).
"""

from __future__ import annotations

from dataclasses import asdict

import numpy as np

from controller import disk_cache
from controller.actuation import selection_matrix
from controller.compiled import scalar
from controller.dynamics import bias, constraint_bias, constraint_jacobian, mass_matrix
from controller.errors import ScenarioError
from controller.internal_force import force_direction
from controller.law import ASCLaw, LawOutput, _check_finite, wrap
from controller.params import Scenario
from controller.reduced import forward_dynamics, reduced_dynamics

__all__ = ["GRID_S", "linearise", "riccati_gains", "LqrLaw"]

GRID_S = 0.001
"""Spacing of the tabulated reference, linearisation and gains, s."""


def linearise(sys, S, sigma_L: int, x: np.ndarray, tau: np.ndarray, eps: float = 1e-6):
    """(A (n, 6, 6), B (n, 6, 3)) of f(x, τ) at n points x (n, 6), τ (n, 3)."""
    n = len(x)
    A = np.zeros((n, 6, 6))
    A[:, 0:3, 3:6] = np.eye(3)
    for j in range(6):
        xp, xm = x.copy(), x.copy()
        xp[:, j] += eps
        xm[:, j] -= eps
        fp = forward_dynamics(sys, S, xp[:, :3], xp[:, 3:], tau, sigma_L)
        fm = forward_dynamics(sys, S, xm[:, :3], xm[:, 3:], tau, sigma_L)
        A[:, 3:6, j] = (fp - fm) / (2 * eps)
    Mr, _, Br = reduced_dynamics(sys, S, x[:, :3], x[:, 3:], sigma_L)
    B = np.zeros((n, 6, 3))
    B[:, 3:6, :] = np.linalg.solve(Mr, Br)
    return A, B


def riccati_gains(t: np.ndarray, A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray,
                  P_T: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(K (n, 3, 6), P (n, 6, 6)) on the grid t from −Ṗ = AᵀP + PA − PBR⁻¹BᵀP + Q integrated
    backwards from P(t[-1]) = P_T (default: the CARE solution at t[-1])."""
    from scipy.integrate import solve_ivp
    from scipy.linalg import solve_continuous_are

    Rinv = np.linalg.inv(R)
    if P_T is None:
        P_T = solve_continuous_are(A[-1], B[-1], Q, R)
    h = t[1] - t[0]

    def at(s: float):
        u = (s - t[0]) / h
        k = min(max(int(u), 0), len(t) - 2)
        w = u - k
        return (1 - w) * A[k] + w * A[k + 1], (1 - w) * B[k] + w * B[k + 1]

    def rhs(s: float, p: np.ndarray) -> np.ndarray:
        P = p.reshape(6, 6)
        As, Bs = at(s)
        PB = P @ Bs
        dP = -(As.T @ P + P @ As - PB @ Rinv @ PB.T + Q)
        return dP.ravel()

    sol = solve_ivp(rhs, (t[-1], t[0]), P_T.ravel(), t_eval=t[::-1], rtol=1e-8, atol=1e-10,
                    method="RK45")  # fmt: skip
    if not sol.success:
        raise ScenarioError(f"method 'lqr': the Riccati integration failed ({sol.message})")
    P = sol.y.T[::-1].reshape(-1, 6, 6)
    P = 0.5 * (P + np.swapaxes(P, -1, -2))
    K = np.einsum("ij,njk->nik", Rinv, np.swapaxes(B, -1, -2) @ P)
    return K, P


def _cache_inputs(scenario: Scenario, S) -> dict:
    """What the reference torques and gains of this law depend on besides the controller's
    source and version (the disk cache, controller/disk_cache.py, kind "lqr", adds those):
    the model, the motion, the control keys, the motors' limits and the grid. A robustness
    study reuses them across its plants, whose law is the same."""
    from controller.realtime.clock import motor_limits

    return {"system": asdict(scenario.system), "trajectory": asdict(scenario.trajectory),
            "control": asdict(scenario.control), "set": S.name, "grid": GRID_S,
            "limits": [float(x) for x in motor_limits(scenario, S.joints)[:3]]}  # fmt: skip


def _load(inputs: dict, n: int) -> tuple[np.ndarray, np.ndarray] | None:
    z = disk_cache.load("lqr", inputs)
    if z is None or "tau_ref" not in z or "K" not in z:
        return None
    tau, K = z["tau_ref"], z["K"]
    return (tau, K) if tau.shape == (n, 3) and K.shape == (n, 3, 6) else None


class LqrLaw(ASCLaw):
    """τ = τ*(t) − K(t) (x − x*(t)) on a consistent reference (module text)."""

    def __init__(self, scenario: Scenario):
        from dataclasses import replace

        super().__init__(scenario)
        if self.S.redundant:
            raise ScenarioError(f"method 'lqr' needs a 3-joint set, got {self.S.name}")
        c = self.ctrl
        ref_method = c.lqr_reference
        ref_scn = replace(scenario, control=replace(c, method=ref_method))
        if ref_method == "optimal":
            from controller.methods.optimal import OptimalLaw

            self.reference_law = OptimalLaw(ref_scn)
        else:
            from controller.methods.consistent import ConsistentLaw

            self.reference_law = ConsistentLaw(ref_scn)
        self.plan = self.reference_law.plan
        self.windows = list(self.reference_law.windows)
        self.guarded = False
        T = scenario.trajectory.duration
        n = int(round(T / GRID_S)) + 1
        self.t_grid = np.linspace(0.0, T, n)
        qt, qv, r = c.lqr_weights
        self.Q = np.diag([qt] * 3 + [qv] * 3)
        self.Rw = r * np.eye(3)
        # x*, τ*, K: once per process (disk_cache.memo; the plant is not in the inputs), from
        # the disk cache or solved and stored
        self.x_ref, self.tau_ref, self.K = disk_cache.memo(
            "lqr-law", {**_cache_inputs(scenario, self.S), "class": type(self).__qualname__},
            self._tables)
        self.asc_verdict = False
        from controller.compiled import fast

        fl = fast.FastLaw(self)  # the compiled law (controller/compiled/lqr.py)
        self._fast = fl if fl.supported else None

    def _tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x*, τ*, K) on t_grid: x* = (θR, θ̇R) of the reference, τ* and K from the disk cache
        (:func:`_load`) or by :func:`linearise` and :func:`riccati_gains` (then stored)."""
        q, dq, _ = self.plan.joints(self.t_grid)
        x_ref = np.concatenate([q[:, 3:6], dq[:, 3:6]], axis=1)
        inputs = _cache_inputs(self.scenario, self.S)
        cached = _load(inputs, len(self.t_grid))
        if cached is not None:
            return (x_ref, *cached)
        with disk_cache.exclusive("lqr", inputs):
            cached = _load(inputs, len(self.t_grid))  # stored by another process meanwhile
            if cached is not None:
                return (x_ref, *cached)
            tau_ref = np.array([self._reference_torque(float(t), x_ref[i])
                                for i, t in enumerate(self.t_grid)])  # fmt: skip
            A, B = linearise(self.sys, self.S, self.sigma_L, x_ref, tau_ref)
            K, _ = riccati_gains(self.t_grid, A, B, self.Q, self.Rw)
            disk_cache.store("lqr", inputs, {"tau_ref": tau_ref, "K": K})
        return x_ref, tau_ref, K

    def _default_windows(self) -> list[tuple[float, float]]:
        return []

    def kernel_mirrored(self) -> bool:
        """The kernel mirrors exactly this class (a subclass runs evaluate_reference)."""
        return type(self) is LqrLaw

    def kernel_pack(self, p: np.ndarray, put) -> None:
        """Kind "lqr" and its tables on the grid t_grid: x* (n x 6), τ* (n x 3), K (n x 3 x
        6) (controller/compiled/lqr.py)."""
        from controller.compiled.chain import _KIND, _LQH, _LQN, _LQO
        from controller.compiled.reference import KIND_LQR

        p[_KIND] = KIND_LQR
        p[_LQN], p[_LQH] = len(self.t_grid), self.t_grid[1] - self.t_grid[0]
        p[_LQO] = put(np.concatenate([self.x_ref.ravel(), self.tau_ref.ravel(), self.K.ravel()]))

    def _reference_torque(self, t: float, x: np.ndarray) -> np.ndarray:
        p = getattr(self.reference_law.plan, "passage_at", lambda _t: None)(t)
        if p is not None:
            return np.asarray(p.sample(t)[3])
        self.reference_law.reset()
        return np.asarray(self.reference_law.evaluate(t, x[:3], x[3:]).tau)

    def _at(self, table: np.ndarray, t: float) -> np.ndarray:
        u = t / GRID_S
        k = min(max(int(u), 0), len(self.t_grid) - 2)
        w = min(max(u - k, 0.0), 1.0)
        return (1 - w) * table[k] + w * table[k + 1]

    def evaluate(self, t: float, thR, dthR) -> LawOutput:
        """Torques and diagnostics at (t, θR, θ̇R), by the compiled step where numba is
        present (the same as :meth:`evaluate_reference`).

        Raises:
            KinematicsError: arm L cannot close the chain at this state.
        """
        if self._fast is None:
            return self.evaluate_reference(t, thR, dthR)
        th = np.asarray(thR, dtype=float)
        dth = np.asarray(dthR, dtype=float)
        _check_finite(t, th, dth)
        if self._fast.status(t, th, dth) != 0:  # arm L cannot close the chain: the Python
            return self.evaluate_reference(t, thR, dthR)  # route raises the error
        return self._fast.output()

    def evaluate_reference(self, t: float, thR, dthR) -> LawOutput:
        """The same through the vectorised modules (controller.dynamics, numpy)."""
        sys = self.sys
        thR = [float(v) for v in thR]
        dthR = [float(v) for v in dthR]
        _check_finite(t, thR, dthR)
        xr = self._at(self.x_ref, t)
        dx = np.r_[wrap(np.asarray(thR) - xr[:3]), np.asarray(dthR) - xr[3:]]
        tau = self._at(self.tau_ref, t) - self._at(self.K, t) @ dx
        q, dq, _ = (np.array(v) for v in scalar.chain_from_right(
            sys, thR, dthR, [0.0, 0.0, 0.0], self.sigma_L, t))  # fmt: skip
        Phi = constraint_jacobian(sys, q)
        Kkt = np.block([[mass_matrix(sys, q), -Phi.T], [Phi, np.zeros((6, 6))]])
        rhs = np.r_[selection_matrix(self.S) @ tau - bias(sys, q, dq), -constraint_bias(sys, q, dq)]
        sol = np.linalg.solve(Kkt, rhs)
        ddq, lam = sol[:9], sol[9:]
        f = float(force_direction(sys, self.S, q) @ lam)
        inside = self.in_window(t)
        return LawOutput(tau, lam, f, f, inside, ddq[3:6].copy(), np.zeros(3), q, dq, ddq)

    def extra_summary(self) -> dict[str, object]:
        gains = np.linalg.norm(self.K, axis=(1, 2))
        info = dict(self.reference_law.extra_summary())
        info.update({"lqr_reference": self.ctrl.lqr_reference,
                     "lqr_weights": list(self.ctrl.lqr_weights),
                     "lqr_gain_norm_range": [float(gains.min()), float(gains.max())]})  # fmt: skip
        return info
