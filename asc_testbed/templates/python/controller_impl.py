"""My controller for asc-testbed: a PD on the plan at the actuated joints (a starting point).

The contract (asc-testbed's docs/your-controller.md): the testbed creates ``Controller(spec)``
once per run, calls ``reset(seed)`` before the run and ``step(obs)`` at every tick of the
controller clock (``control.rate_hz`` in scenario.toml); ``step`` returns the torques of the
motors ``spec.actuated``, in that order, N m. The torques are clipped to the motors' limits
([plant] torque_limit) and held until the next tick.

``spec`` (asc_testbed.ControllerSpec): ``joints`` (the measured joints, the order of obs.q),
``actuated`` (the motors), ``period_s``, ``params`` (the scenario's [control.params]),
``plan(t)`` (the planned joint angles "q", rates "dq", accelerations "ddq" in the order of
``joints``, and the object's "pose"), ``plan_table``, ``system`` (lengths, masses).
``obs`` (asc_testbed.Observation): ``tick``, ``t`` (s), ``q`` (rad), ``dq`` (rad/s) through
the sensors, ``wrench`` (the wrist forces and moments at B and D, N and N m),
``tau_applied`` (N m).

This file is named controller_impl.py, not controller.py: ``controller`` is a package of the
testbed.
"""

from __future__ import annotations

import numpy as np


class Controller:
    """τ_m = kp (q*_j − q_j) + kd (q̇*_j − q̇_j) for each motor m at joint j.

    [control.params]: kp (N m/rad), kd (N m s/rad).
    """

    diagnostics = ("tracking_error_rad",)
    """Recorded beside the testbed's columns as diag_tracking_error_rad (max |q* − q| over
    the motors' joints, rad); the testbed never judges by it."""

    def __init__(self, spec):
        self.spec = spec
        try:
            self.kp = float(spec.params["kp"])
            self.kd = float(spec.params["kd"])
        except KeyError as exc:
            raise ValueError(
                f"[control.params] needs {exc.args[0]!r}: kp (N m/rad) and kd (N m s/rad)"
            ) from None
        self.motor_joint = np.array([spec.joints.index(j) for j in spec.actuated])

    def reset(self, seed: int) -> None:
        """Nothing to clear: this law has no state (seed: the scenario's [sensors] seed)."""

    def step(self, obs):
        ref = self.spec.plan(obs.t)
        j = self.motor_joint
        e = ref["q"][j] - obs.q[j]
        tau = self.kp * e + self.kd * (ref["dq"][j] - obs.dq[j])
        return tau, {"tracking_error_rad": float(np.max(np.abs(e)))}
