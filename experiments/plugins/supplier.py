"""The interface every supplier of a controller implements (Python, C, ZeroMQ): what the run's
loop talks to, on the flat arrays of controller/contract.py."""

from __future__ import annotations

import numpy as np

__all__ = ["Supplier"]


class Supplier:
    """A controller for one run, on flat arrays.

    Attributes:
        name: how messages name it (the control.controller string or the class).
        diagnostics: names of the diagnostics its step fills, in order.
        traceback: the formatted traceback of the last exception inside the controller
            (saved as controller_traceback.txt in the run folder), or None.
    """

    name: str = "controller"
    diagnostics: tuple[str, ...] = ()
    traceback: str | None = None

    def reset(self, seed: int) -> None:
        raise NotImplementedError

    def step(self, obs: np.ndarray, tau: np.ndarray, diag: np.ndarray) -> None:
        """Fill tau (n_actuated,) and diag (len(diagnostics),) for the flat observation obs.

        Raises:
            ControllerError: the controller failed or returned bad torques.
        """
        raise NotImplementedError

    def close(self) -> None:
        """Release the controller (destroy, close sockets); safe to call twice."""
