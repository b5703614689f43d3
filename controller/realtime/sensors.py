"""Sensor models: what the law sees of the plant at a controller tick ([sensors]).

At tick k (time t_k = k / rate) the law receives, for the three joints it reads (θR):

    θ_m = Q(θ + n_θ),   Q(x) = δ round(x / δ),  δ = 2π / encoder_counts   (Q = identity at 0)
    v   = θ̇ + n_v                                 velocity = "exact"
    v   = (θ_m,k − θ_m,k−1) · rate                  velocity = "difference" (first tick: θ̇)
    θ̇_m = v                                        velocity_filter_hz = 0
    θ̇_m,k = θ̇_m,k−1 + a (v − θ̇_m,k−1),  a = 1 − exp(−2π f_c / rate)   first-order low-pass

with n_θ ~ N(0, position_noise_rad²) and n_v ~ N(0, velocity_noise_rad_s²) drawn before the
run from numpy's PCG64 generator seeded with ``seed`` (:func:`noise_table`), one row of six per
tick, so the draws are the same in every executor and on every machine. Decisions (not in an
issue): the noise is added before the encoder's rounding; velocity noise is added in both
velocity modes; the first tick of "difference" uses the true rates (there is no earlier angle);
the filter starts at the first estimate.
"""

from __future__ import annotations

import math

import numpy as np

from controller.compiled.fast import AVAILABLE, _jit
from controller.params import SensorParams

__all__ = [
    "P_SIZE", "S_SIZE", "sensor_params", "noise_table", "measure", "exact",
    "measure_joints", "joint_noise_table", "wrench_noise_table",
]

P_DELTA, P_DIFF, P_ALPHA, P_RATE, P_EXACT = range(5)
P_SIZE = 5
S_PREV, S_FILT, S_STARTED = 0, 3, 6
S_SIZE = 7


def exact(sensors: SensorParams) -> bool:
    """True if the joint sensors return the true state (the default; the wrist readings'
    noise does not enter)."""
    return sensors == SensorParams(seed=sensors.seed,
                                   wrist_force_noise_N=sensors.wrist_force_noise_N,
                                   wrist_moment_noise_Nm=sensors.wrist_moment_noise_Nm)


def sensor_params(sensors: SensorParams, rate_hz: float) -> np.ndarray:
    """The parameter array of :func:`measure` for a scenario's [sensors] at rate_hz."""
    p = np.zeros(P_SIZE)
    p[P_DELTA] = 2.0 * math.pi / sensors.encoder_counts if sensors.encoder_counts else 0.0
    p[P_DIFF] = 1.0 if sensors.velocity == "difference" else 0.0
    fc = sensors.velocity_filter_hz
    p[P_ALPHA] = 1.0 - math.exp(-2.0 * math.pi * fc / rate_hz) if fc > 0.0 and rate_hz else 1.0
    p[P_RATE] = rate_hz
    p[P_EXACT] = 1.0 if exact(sensors) else 0.0
    return p


def noise_table(sensors: SensorParams, n_ticks: int) -> np.ndarray:
    """(n_ticks, 6): the noise of every tick, angles (rad) then rates (rad/s)."""
    sd = np.array([sensors.position_noise_rad] * 3 + [sensors.velocity_noise_rad_s] * 3)
    if not np.any(sd > 0.0):
        return np.zeros((n_ticks, 6))
    rng = np.random.Generator(np.random.PCG64(sensors.seed))
    return rng.standard_normal((n_ticks, 6)) * sd


def measure(k, th0, th1, th2, d0, d1, d2, p, st, noise, out):
    """The reading at tick k of the true angles (th0..2) and rates (d0..2): out[0:3] = θ_m,
    out[3:6] = θ̇_m; st holds the previous angle reading and the filtered rates."""
    if p[P_EXACT] != 0.0:
        out[0], out[1], out[2] = th0, th1, th2
        out[3], out[4], out[5] = d0, d1, d2
        return
    delta = p[P_DELTA]
    row = min(k, noise.shape[0] - 1)
    for i in range(3):
        th = th0 if i == 0 else th1 if i == 1 else th2
        d = d0 if i == 0 else d1 if i == 1 else d2
        x = th + noise[row, i]
        m = delta * math.floor(x / delta + 0.5) if delta > 0.0 else x
        if p[P_DIFF] != 0.0 and st[S_STARTED] != 0.0:
            v = (m - st[S_PREV + i]) * p[P_RATE] + noise[row, 3 + i]
        else:
            v = d + noise[row, 3 + i]
        if st[S_STARTED] != 0.0:
            v = st[S_FILT + i] + p[P_ALPHA] * (v - st[S_FILT + i])
        st[S_PREV + i] = m
        st[S_FILT + i] = v
        out[i] = m
        out[3 + i] = v
    st[S_STARTED] = 1.0


if AVAILABLE:
    measure = _jit(measure)


def measure_joints(k, q, dq, p, st, noise, out_q, out_dq):
    """The reading at tick k of n joints' true angles q and rates dq (the rule of
    :func:`measure` for any number of joints): noise has 2n columns (angles, then rates), st
    3n + 1 entries (previous angle readings, filtered rates, started flag)."""
    n = q.shape[0]
    if p[P_EXACT] != 0.0:
        for i in range(n):
            out_q[i] = q[i]
            out_dq[i] = dq[i]
        return
    delta = p[P_DELTA]
    row = min(k, noise.shape[0] - 1)
    started = st[2 * n] != 0.0
    for i in range(n):
        x = q[i] + noise[row, i]
        m = delta * math.floor(x / delta + 0.5) if delta > 0.0 else x
        if p[P_DIFF] != 0.0 and started:
            v = (m - st[i]) * p[P_RATE] + noise[row, n + i]
        else:
            v = dq[i] + noise[row, n + i]
        if started:
            v = st[n + i] + p[P_ALPHA] * (v - st[n + i])
        st[i] = m
        st[n + i] = v
        out_q[i] = m
        out_dq[i] = v
    st[2 * n] = 1.0


def joint_noise_table(sensors: SensorParams, n_ticks: int, n: int) -> np.ndarray:
    """(n_ticks, 2n): the noise of every tick for n joints, angles (rad) then rates (rad/s)."""
    sd = np.array([sensors.position_noise_rad] * n + [sensors.velocity_noise_rad_s] * n)
    if not np.any(sd > 0.0):
        return np.zeros((n_ticks, 2 * n))
    rng = np.random.Generator(np.random.PCG64(sensors.seed))
    return rng.standard_normal((n_ticks, 2 * n)) * sd


def wrench_noise_table(sensors: SensorParams, n_ticks: int) -> np.ndarray:
    """(n_ticks, 6): the noise of the two wrist force/torque readings (fx, fy, mz at B, then
    at D), N and N m, from its own PCG64 stream (seed, 1) so that it does not shift the
    joints' draws."""
    sd = np.array([sensors.wrist_force_noise_N] * 2 + [sensors.wrist_moment_noise_Nm])
    sd = np.concatenate([sd, sd])
    if not np.any(sd > 0.0):
        return np.zeros((n_ticks, 6))
    rng = np.random.Generator(np.random.PCG64([sensors.seed, 1]))
    return rng.standard_normal((n_ticks, 6)) * sd


if AVAILABLE:
    measure_joints = _jit(measure_joints)
