"""The law on a clock (control.rate_hz > 0): sensors, law, motors and delay at each tick.

Per simulator step k (from the state at the step's start):

1. if k is a tick (k = i D): read the sensors (controller/realtime/sensors.py) on the true
   θR, θ̇R, evaluate the law on the reading, clip its torques to the motors' limits
   (counting every clipped joint) and put them into slot i of the command ring;
2. apply the command of tick j = max(0, (k − L) // D) (controller/realtime/clock.py) for the
   whole step: the simulator's controls stay constant over its integrator stages, a
   zero-order hold of the tick's command.

The law sees only the sensors' reading; the simulator only the applied torques. For the
compiled law of L1-L2-R1 (controller/compiled/fast.py) everything of a step is one compiled
call (:func:`discrete_kernel`); any other law runs the same sequence in Python with the same
compiled sensor model, so both paths are equal where the laws are (tests/test_realtime.py).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from controller.compiled import fast
from controller.errors import TestbedError
from controller.params import Scenario
from controller.realtime.clock import Clock, applied_tick, motor_limits
from controller.realtime.sensors import S_SIZE, measure, noise_table, sensor_params
from controller.verdict import clip_and_count, update_call_peaks

__all__ = ["DiscreteController", "discrete_kernel"]


def discrete_kernel(k, t, qpos, qvel, idx, p, win, buf, sp, sst, noise, lim, ring, D, L,
                    ctrl, stats, meas):  # fmt: skip
    """One step of the compiled discrete controller: θR = qpos[idx[0:3]], θ̇R = qvel[idx[3:6]],
    ctrl[idx[6:6 + n]] the n = p[_NTAU] motors (lim and the ring's rows: N_TAU_MAX). Returns
    the law's status of a tick at k (its reading stays in meas for the Python law's answer),
    else STATUS_OK."""
    R = ring.shape[0]
    if k % D == 0:
        i = k // D
        measure(i, qpos[idx[0]], qpos[idx[1]], qpos[idx[2]], qvel[idx[3]], qvel[idx[4]],
                qvel[idx[5]], sp, sst, noise, meas)  # fmt: skip
        st = fast._law(t, meas[0], meas[1], meas[2], meas[3], meas[4], meas[5], p, win, buf)
        if st != fast.STATUS_OK:
            return st
        n = int(p[fast._NTAU])
        fast.clip_motors(buf, lim, stats, n)
        fast.call_peaks(buf, stats, n)
        for m in range(n):
            ring[i % R, m] = buf[fast.BUF_TAU + m]
    j = applied_tick(k, L, D) % R
    for m in range(int(p[fast._NTAU])):
        ctrl[idx[6 + m]] = ring[j, m]
    return fast.STATUS_OK


if fast.AVAILABLE:
    discrete_kernel = fast._jit(discrete_kernel)


class DiscreteController:
    """The scenario's law on its clock, for one run.

    Args:
        law: the law (its evaluate for every method; the compiled twin fl for L1-L2-R1).
        scenario: the resolved scenario ([control] rate_hz, delay_s; [sensors]; [plant]
            torque_limit).
        joints: the run's motors, in the order of the law's torques.
        n_steps: the run's simulator steps; timestep: the simulator's step, s.
        stats: the run's per-call peaks (controller.verdict.CALL_SIZE): one call per tick.
        fl: the compiled law (controller.compiled.fast.FastLaw) when it covers the law.
    """

    def __init__(self, law, scenario: Scenario, joints, n_steps: int, timestep: float,
                 stats: np.ndarray, fl=None):  # fmt: skip
        self.law = law
        self.clock = Clock.of(scenario, timestep)
        if self.clock.continuous:
            raise ValueError("DiscreteController needs control.rate_hz > 0")
        self.sp = sensor_params(scenario.sensors, self.clock.rate_hz)
        self.sst = np.zeros(S_SIZE)
        self.noise = noise_table(scenario.sensors, self.clock.n_ticks(n_steps))
        self.lim = motor_limits(scenario, tuple(joints))
        self.n = len(joints)
        self.lim_k = np.full(fast.N_TAU_MAX, np.inf)
        self.lim_k[: self.n] = self.lim
        """The limits padded to the kernel's N_TAU_MAX slots."""
        self.ring = np.zeros((self.clock.ring_size, fast.N_TAU_MAX))
        """Commands of the latest ticks (the first n columns used)."""
        self.stats = stats
        self.meas = np.zeros(6)
        self.fl = fl if fl is not None and fl.supported else None
        self.out = None
        """The law's output at the latest tick (Python path; the kernel's is fl.buf)."""

    @property
    def active(self) -> bool:
        """The state window's flag at the latest tick."""
        if self.fl is not None:
            return bool(self.fl.buf[fast.BUF_ACTIVE] != 0.0)
        return bool(getattr(self.law, "_active", False))

    def step(self, k: int, t: float, qpos, qvel, idx: np.ndarray, ctrl) -> None:
        """Tick (if k is one) and write the command applied during step k into ctrl.

        idx: int64 (6 + n): qpos addresses of θR, qvel addresses of θ̇R, ctrl indices of the
        motors (in the order of joints).

        Raises:
            TestbedError: the law's error at the reading of a tick (arm out of reach, ...).
        """
        c = self.clock
        if self.fl is not None:
            fl = self.fl
            st = discrete_kernel(k, t, qpos, qvel, idx, fl.params, fl.windows, fl.buf, self.sp,
                                 self.sst, self.noise, self.lim_k, self.ring, c.decimation,
                                 c.delay_steps, ctrl, self.stats, self.meas)  # fmt: skip
            if st == fast.STATUS_OK:
                return
            out = fl.fallback(st, t, self.meas[:3].copy(), self.meas[3:].copy())
            self._store(k, out)
        elif k % c.decimation == 0:
            i = k // c.decimation
            measure(i, *(float(qpos[a]) for a in idx[0:3]), *(float(qvel[a]) for a in idx[3:6]),
                    self.sp, self.sst, self.noise, self.meas)  # fmt: skip
            try:
                out = self.law.evaluate(t, self.meas[:3].copy(), self.meas[3:].copy())
            except TestbedError:
                raise
            self._store(k, out)
        j = applied_tick(k, c.delay_steps, c.decimation) % self.ring.shape[0]
        ctrl[idx[6:6 + self.n]] = self.ring[j, : self.n]

    def _store(self, k: int, out) -> None:
        """The Python law's answer of a tick: clip, count, into the ring."""
        tau = clip_and_count(self.stats, out.tau, self.lim)
        update_call_peaks(self.stats, tau, out.F0)
        self.ring[(k // self.clock.decimation) % self.ring.shape[0], : self.n] = tau
        self.out = replace(out, tau=tau) if not np.array_equal(tau, out.tau) else out
        if self.fl is not None:  # the kernel's buffer no longer holds this tick's output
            self.fl = None
