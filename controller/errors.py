"""Package-specific exceptions.

Every error the testbed raises on purpose derives from :class:`TestbedError`, so a CLI can turn
it into one ``error: ...`` line with exit status 2 while real bugs still show a traceback.
"""

from __future__ import annotations

__all__ = [
    "TestbedError",
    "ScenarioError",
    "KinematicsError",
    "ActuationError",
    "SimulationError",
]


class TestbedError(Exception):
    """Base class of every deliberate error of the testbed."""

    __test__ = False  # not a pytest test class despite the name


class ScenarioError(TestbedError):
    """A scenario file or override is malformed, unknown or out of range."""


class KinematicsError(TestbedError):
    """A pose is unreachable or kinematically singular (sin θ2j = 0) for one arm.

    Attributes:
        arm: "L" or "R".
        t: time of the offending sample in s, or None for a single pose.
    """

    def __init__(self, message: str, arm: str | None = None, t: float | None = None):
        super().__init__(message)
        self.arm = arm
        self.t = t


class ActuationError(TestbedError):
    """An actuation set is invalid, or its torque solve is singular (an ASC)."""


class SimulationError(TestbedError):
    """A closed-loop run diverged, produced NaN or left the workspace."""
