"""Method "pd": the baseline with no model and no feed-forward, a joint PD on the plan.

At every tick, for each actuated joint j (N m):

    τ_j = kp (q*_j(t) − q_j) + kd (q̇*_j(t) − q̇_j)

with q*, q̇* the planned joint motion (inverse kinematics of the planned object motion) and
kp = control.pd_kp (N m/rad), kd = control.pd_kd (N m s/rad). It knows nothing of the chain's
dynamics, of gravity or of the ASC: the object sags under gravity for the whole motion, and
the torques stay bounded everywhere because the law never inverts the actuation matrix. It is
the floor any ASC method must beat (docs/methods.md).

It is a controller of the contract (controller/contract.py): it runs through the same loop,
clock, sensors and judge as a user's controller (experiments/sim/contract_run.py), at every
simulator step when control.rate_hz = 0.
"""

from __future__ import annotations

import numpy as np

from controller.contract import ControllerSpec, Observation

__all__ = ["JointPD"]


class JointPD:
    """The joint PD on the plan (see the module docstring).

    Args:
        spec: the run's spec (joints, motors, the plan).
        kp: position gain, N m/rad.
        kd: velocity gain, N m s/rad.
    """

    diagnostics = ("max_abs_joint_error_rad",)

    def __init__(self, spec: ControllerSpec, kp: float, kd: float):
        self.spec = spec
        self.kp, self.kd = float(kp), float(kd)
        self.idx = np.array([spec.joints.index(j) for j in spec.actuated], dtype=int)

    def reset(self, seed: int) -> None:
        """No state."""

    def step(self, obs: Observation):
        p = self.spec.plan(obs.t)
        e = p["q"][self.idx] - obs.q[self.idx]
        tau = self.kp * e + self.kd * (p["dq"][self.idx] - obs.dq[self.idx])
        return tau, {"max_abs_joint_error_rad": float(np.max(np.abs(e)))}
