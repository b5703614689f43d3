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
    "ControllerError",
    "ControllerLoadError",
    "EnvironmentProblem",
    "environment_line",
    "EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT", "EXIT_ENVIRONMENT",
]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_ENVIRONMENT = 0, 1, 2, 3
"""The exit statuses of every command (docs/errors.md): 0 ok; 1 a run did not complete or a
check failed; 2 bad input; 3 the environment failed (a full disk, a read-only or vanished
output folder); 128 + N after signal N (130 SIGINT, 143 SIGTERM)."""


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


class ControllerError(TestbedError):
    """A user controller misbehaved during a run (wrong output, NaN, an exception in step,
    no answer in time, a crash). The run records it as its error; a study goes on."""


class EnvironmentProblem(TestbedError):
    """The machine, not the input, stopped the work: a full disk, an output folder that is
    read-only or vanished. Exit status 3; the complete runs of a study are kept."""


def environment_line(exc: OSError) -> str:
    """One line for an OSError of the environment: the path and the cause."""
    where = f"{exc.filename}: " if exc.filename else ""
    return f"{where}{exc.strerror or exc}"


class ControllerLoadError(TestbedError):
    """A controller named by control.controller cannot be loaded (missing module, symbol,
    library, wrong ABI version, a create that failed): bad input, exit status 2."""
