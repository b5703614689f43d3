"""The planned motion of the object and of the joints (paper, section 8).

The object moves with constant velocities from its start pose, x_p*(t) = x_p0 + ẋ_p* t, etc.;
the joints' planned motion follows by the closed-form inverse kinematics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from controller.kinematics import object_to_joints
from controller.params import SystemParams, TrajectoryParams

__all__ = ["PlannedMotion"]


@dataclass(frozen=True)
class PlannedMotion:
    """Planned object pose and joint motion as functions of time."""

    system: SystemParams
    trajectory: TrajectoryParams

    def pose(self, t: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(pose, dpose, ddpose) of the object, each (..., 3) = (x_p, y_p, θb) and rates."""
        t = np.asarray(t, dtype=float)[..., None]
        p0 = np.asarray(self.trajectory.start, dtype=float)
        v = np.asarray(self.trajectory.velocity, dtype=float)
        pose = p0 + v * t
        return pose, np.broadcast_to(v, pose.shape).copy(), np.zeros_like(pose)

    def joints(self, t: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q*, q̇*, q̈*), each (..., 9), by inverse kinematics of :meth:`pose`.

        Raises:
            KinematicsError: the planned pose leaves an arm's workspace or makes it singular,
                naming the arm and the first time.
        """
        pose, dpose, ddpose = self.pose(t)
        return object_to_joints(
            self.system, pose, dpose, ddpose, self.trajectory.elbows, t=np.asarray(t, float)
        )

    def times(self, timestep: float) -> np.ndarray:
        """The sample grid 0, dt, ..., duration."""
        n = int(round(self.trajectory.duration / timestep))
        return np.arange(n + 1) * timestep
