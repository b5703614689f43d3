"""The controller's clock and motors: ticks, zero-order hold, delay, saturation.

With ``control.rate_hz = f > 0`` and the simulator's timestep h, a tick falls every
D = 1 / (f h) steps (a whole number, checked by the scenario); the torque computed at tick i
(step i D) is applied from step i D + L on, L = delay_s / h, and held until the next command
arrives (zero-order hold). Before the first delayed command arrives the command of t = 0 is
applied (the controller is taken to have held the start pose before t = 0). The motors clip
every command to ±torque_limit; the applied, clipped torque is what the run reports.

The commands wait in a ring of R = L // D + 2 slots: the command applied at step k is that of
tick j = max(0, (k − L) // D).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controller.compiled.fast import AVAILABLE, _jit
from controller.params import Scenario

__all__ = ["Clock", "motor_limits", "applied_tick", "NO_LIMIT"]

NO_LIMIT = math.inf


@dataclass(frozen=True)
class Clock:
    """Ticks and delay of a scenario's controller in steps of the simulator's timestep."""

    rate_hz: float
    """0: continuous (the law at every integrator stage)."""
    decimation: int
    """Steps per tick D (1 when continuous)."""
    delay_steps: int
    """Steps L from a tick to the application of its command."""

    @classmethod
    def of(cls, scenario: Scenario, timestep: float | None = None) -> Clock:
        h = scenario.sim.timestep if timestep is None else timestep
        c = scenario.control
        D = int(round(1.0 / (c.rate_hz * h))) if c.rate_hz > 0.0 else 1
        return cls(float(c.rate_hz), D, int(round(c.delay_s / h)))

    @property
    def continuous(self) -> bool:
        return self.rate_hz == 0.0

    @property
    def ring_size(self) -> int:
        """Slots R of the command ring."""
        return self.delay_steps // self.decimation + 2

    def n_ticks(self, n_steps: int) -> int:
        """Ticks over n_steps steps (the first at step 0)."""
        return n_steps // self.decimation + 1


def motor_limits(scenario: Scenario, joints: tuple[str, ...]) -> np.ndarray:
    """|τ| limit of each motor of the run (in the order of joints), N m; inf: none."""
    lim = scenario.plant.torque_limit
    if lim is None:
        return np.full(len(joints), NO_LIMIT)
    if isinstance(lim, tuple):
        table = dict(lim)
        return np.array([table.get(j, NO_LIMIT) for j in joints], dtype=float)
    return np.full(len(joints), float(lim))


def applied_tick(k, delay_steps, decimation):
    """The tick whose command is applied at step k."""
    return max(0, (k - delay_steps) // decimation)


if AVAILABLE:
    applied_tick = _jit(applied_tick)
