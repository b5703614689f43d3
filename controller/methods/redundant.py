"""Method "redundant": more actuated joints than degrees of freedom (paper section 7, remedy i).

With 4 to 6 actuated joints the 9 equations of motion (*) of :mod:`controller.actuation`,

    [B_S | Φ_qᵀ] [τ_S; λ] = M q̈ + h,

have n_S + 6 > 9 unknowns. The torques are the weighted minimum-norm distribution

    τ_S = argmin Σ_j w_j τ_j²  subject to (*),

at every instant, with the PD command of the plan as q̈ (no deviation: the chain follows the
planned motion, through the ASCs of every 3-joint subset, e.g. sin θ3R = 0 of L1-L2-R1). The
solve is :func:`controller.actuation.solve_torques` with ``weights``: the same path that
``method = "none"`` takes for a 4-6 joint set, which is the special case w = 1.

Decision (not in the paper): the weights w_j are ``control.torque_weights`` (all 1 by default;
a larger w_j shifts load away from joint j). "Minimum energy" in the sense of ∫Σ|τω|dt is not
minimised instant by instant; Σ w τ² is the usual convex stand-in (with w_j = 1/k_j² for motor
constants k_j it is the copper loss).

:func:`best_extra_joint` is the choice of the joint to add to a non-redundant set (used by
``asc-testbed compare``): the passive joint whose addition keeps the set best conditioned over
the planned motion.
"""

from __future__ import annotations

import numpy as np

from controller.actuation import ActuationSet, solve_torques
from controller.conditioning import inverse_condition
from controller.errors import ActuationError, ScenarioError
from controller.law import ASCLaw
from controller.params import JOINTS, Scenario
from controller.trajectory import PlannedMotion

__all__ = ["RedundantLaw", "best_extra_joint"]


class RedundantLaw(ASCLaw):
    """The PD law with weighted minimum-norm torques of a 4-6 joint set (no deviation)."""

    def __init__(self, scenario: Scenario):
        super().__init__(scenario)
        if not self.S.redundant:
            raise ScenarioError(
                f"method 'redundant' needs 4-6 actuated joints, got {self.S.name}"
            )
        w = dict(zip(JOINTS, scenario.control.torque_weights, strict=True))
        self.torque_weights = np.array([w[j] for j in self.S.joints], dtype=float)
        """w_j of the actuated joints, in the order of the set."""

    def _general(self, t, q, dq, ddq):
        tau, lam = solve_torques(
            self.sys, self.S, np.asarray(q), np.asarray(dq), np.asarray(ddq),
            weights=self.torque_weights,
        )
        if not np.all(np.isfinite(tau)):
            raise ActuationError(f"torques of {self.S.name} are not finite at t = {t:.4f} s")
        return tau, lam

    def extra_summary(self) -> dict[str, object]:
        return {"torque_weights": [float(x) for x in self.torque_weights]}

    def kernel_mirrored(self) -> bool:
        """The kernel mirrors exactly this class (a subclass runs its Python law)."""
        return type(self) is RedundantLaw

    def kernel_pack(self, p: np.ndarray, put) -> None:
        """Kind "redundant": the set's rows of q, then its torque weights
        (controller/compiled/redundant.py)."""
        from controller.compiled.chain import _KIND, _OMETH
        from controller.compiled.reference import KIND_REDUNDANT

        p[_KIND] = KIND_REDUNDANT
        p[_OMETH] = put(np.r_[self.S.indices, np.asarray(self.torque_weights, dtype=float)])


def best_extra_joint(scenario: Scenario, dt: float = 0.01) -> str:
    """The passive joint j of the (non-redundant) actuated set that maximises
    min_t c_{S+j}(q*(t)) over the planned motion (c of :mod:`controller.conditioning`).

    Raises:
        ScenarioError: the actuated set is already redundant.
    """
    S = ActuationSet(tuple(scenario.control.actuated))
    if S.redundant:
        raise ScenarioError(f"{S.name} is already redundant; no joint to add")
    plan = PlannedMotion(scenario.system, scenario.trajectory)
    q = plan.joints(plan.times(min(dt, scenario.trajectory.duration)))[0]
    worst = {
        j: float(inverse_condition(scenario.system, ActuationSet((*S.joints, j)), q).min())
        for j in S.unactuated
    }
    return max(worst, key=lambda j: worst[j])
