r"""The analytic plant of a controller of the contract (``asc-testbed plan``): no MuJoCo.

The closed chain is integrated in its three independent coordinates θR (the right arm's
joints) with the plant's own parameters (``scenario.plant_system``, the [plant] damping and
armature), by classical RK4 with the step h = ``sim.plan_timestep``:

    (Jᵀ M̄ J) θ̈R = Jᵀ (B τ − M̄ c − h − D q̇),     q̇ = J θ̇R,  q̈ = J θ̈R + c,

the reduced dynamics of :func:`controller.reduced.forward_dynamics` (M̄ = M + diag(armature),
D = diag(damping) on the six arm joints; both zero by default). It is regular at every ASC
(Jᵀ M̄ J is the kinetic energy's matrix). The state is θR, θ̇R; the whole chain q, q̇ follows
from them (controller.kinematics.right_arm_to_chain: arm R's forward kinematics gives the
object, arm L's inverse kinematics its joints), so the closure holds to rounding at every step.

Per plan step k (D steps per tick, L steps of delay; the MuJoCo plant's clock,
experiments/sim/contract_run.py):

1. if k = i D is a tick: the observation (every joint through
   :func:`controller.realtime.sensors.measure_joints`; the wrist wrench λ at B and D of the
   state at the tick with the torques applied in the step before (zero before the first
   step), plus ``[sensors]`` wrist noise; those torques); the controller; its torques clipped
   to ``[plant] torque_limit`` and queued for step i D + L;
2. the command of tick j = max(0, (k − L) // D) is held over the whole step (all four RK4
   stages: a zero-order hold);
3. λ of the state at the step's start with that command, from M̄ q̈ + h + D q̇ = B τ + Φ_qᵀ λ
   (λ = (Φ_q Φ_qᵀ)⁻¹ Φ_q (M̄ q̈ + h + D q̇ − B τ): the paper's λ, the force and moment of the
   object side on link 2 at the wrist), and from it the internal force F0 of the actuated set
   along its passive joints' line (:func:`experiments.sim.contract_run.judge_pair`; for a
   redundant set λR along link 2R) and its peak; the RK4 step; the new state judged: finite,
   arm L able to close the chain (else the KinematicsError's line with the time), in the
   workspace, the monitor (ASC crossings of the actuated set, which are not errors for a user
   controller; |P − P*|, |θb − θb*|).

Decided (not in an issue): the observation's wrench is λ at the tick's own state, the left
limit at t_i of the force a wrist sensor would read (the MuJoCo plant reads its sensors of one
MuJoCo step earlier: MuJoCo computes force sensors before it integrates); the recorded lam of
a sample at step k is λ at state k with the torques of step k (as MuJoCo's samples).
[plant] frictionloss (MuJoCo's dry friction) has no analytic model here and is rejected.

Compiled with numba when available (:mod:`controller.compiled`): one call per tick advances
the D steps; the same Python functions run uncompiled otherwise.
"""

from __future__ import annotations

import math

import numpy as np

from controller.actuation import ActuationSet
from controller.compiled.chain import (
    _A0,
    _A1,
    _A2,
    _A3,
    _B1,
    _B2,
    _B3,
    _G,
    _I3,
    _M1,
    _M2,
    _M3,
    _SIGL,
    _SING,
    BUF_DDQ,
    BUF_DQ,
    BUF_OUT,
    BUF_Q,
    N_PARAMS,
    _chain,
    _jpos,
    _m_dddq,
    _rows_jac,
    _solve,
    _solve_sym3,
    jit_all,
)
from controller.compiled.fast import CHECK_NOT_FINITE, CHECK_OK, CHECK_WORKSPACE
from controller.compiled.monitor import CHECK_ASC, step_verdict
from controller.compiled.monitor import warm_up as monitor_warm_up
from controller.errors import KinematicsError, ScenarioError
from controller.kinematics import SINGULAR_SIN_THETA2, right_arm_to_chain
from controller.params import JOINTS, Scenario, SystemParams
from controller.realtime.clock import applied_tick, motor_limits
from controller.realtime.sensors import (
    S_SIZE,
    joint_noise_table,
    measure_joints,
    sensor_params,
    wrench_noise_table,
)
from controller.result import RunResult
from controller.verdict import CALL_SIZE, CMD, SAT, Monitor, call_peaks
from experiments.plugins.base import Supplier, make_spec, open_controller
from experiments.sim.contract_run import (
    WORKSPACE_LIMIT_M,
    TickedPlant,
    _planned_asc,
    clock_ring,
    drive,
    judge_pair,
)
from experiments.sim.model import home_state

__all__ = ["AnalyticPlant", "run_analytic", "plant_params", "accelerations", "wrist_lambda"]

CHAIN_FAILED = 100
"""Code of the step loop: arm L cannot close the chain (out of reach, or singular) at the
state in the failure record."""

# scratch layout of the work array (after the chain buffer of BUF_OUT floats)
_WB, _WJT, _WMJ, _WJ, _WN, _WR, _WE = 0, 9, 63, 90, 117, 153, 162
_WSIZE = 165


def plant_params(sys: SystemParams, sigma_L: int) -> np.ndarray:
    """The parameter vector of the compiled chain blocks (controller/compiled/chain.py
    layout) for the plant's geometry and masses (SI units) and arm L's elbow sign."""
    p = np.zeros(N_PARAMS)
    p[[_A0, _A1, _A2, _A3, _B1, _B2, _B3]] = sys.a0, sys.a1, sys.a2, sys.a3, sys.b1, sys.b2, sys.b3
    p[[_M1, _M2, _M3, _G, _I3]] = sys.m1, sys.m2, sys.m3, sys.g, sys.inertia3
    p[_SIGL] = float(sigma_L)
    p[_SING] = SINGULAR_SIN_THETA2
    return p


def _accel(p, t1, t2, t3, d1, d2, d3, tau, act, damp, arm, buf, wk):
    """θ̈R (into wk[_WE:_WE + 3]) of the state (θR, θ̇R) under the torques tau on the joints
    act (q indices); the chain's q, q̇ and c (q̈ at θ̈R = 0) stay in buf, J and M̄ J in wk.
    Returns 0, or the status of arm L's inverse kinematics (1 out of reach, 2 singular)."""
    st = _chain(p, t1, t2, t3, d1, d2, d3, 0.0, 0.0, 0.0, buf)
    if st != 0:
        return st
    b, JT = wk[_WB:_WB + 9], wk[_WJT:_WJT + 54]
    MJ, J = wk[_WMJ:_WMJ + 27], wk[_WJ:_WJ + 27]
    _rows_jac(p, buf, b, JT)  # b = M c + h
    _m_dddq(p, buf, MJ, J)  # M J and J, column by column
    for j in range(6):
        b[j] += damp[j] * buf[BUF_DQ + j] + arm[j] * buf[BUF_DDQ + j]
        for i in range(3):
            MJ[9 * i + j] += arm[j] * J[9 * i + j]
    n00 = n01 = n02 = n11 = n12 = n22 = 0.0
    g0 = g1 = g2 = 0.0
    for r in range(9):
        j0, j1, j2 = J[r], J[9 + r], J[18 + r]
        n00 += j0 * MJ[r]
        n01 += j0 * MJ[9 + r]
        n02 += j0 * MJ[18 + r]
        n11 += j1 * MJ[9 + r]
        n12 += j1 * MJ[18 + r]
        n22 += j2 * MJ[18 + r]
        g0 -= j0 * b[r]
        g1 -= j1 * b[r]
        g2 -= j2 * b[r]
    for m in range(act.shape[0]):
        a = act[m]
        g0 += J[a] * tau[m]
        g1 += J[9 + a] * tau[m]
        g2 += J[18 + a] * tau[m]
    e0, e1, e2 = _solve_sym3(n00, n01, n02, n11, n12, n22, g0, g1, g2)
    wk[_WE], wk[_WE + 1], wk[_WE + 2] = e0, e1, e2
    return 0


def _lambda(p, tau, act, damp, arm, buf, wk, lam):
    """λ (6,) after :func:`_accel` of the same state and torques: q̈ = J θ̈R + c into buf,
    then the least-squares (exact) solution of Φ_qᵀ λ = M̄ q̈ + h + D q̇ − B τ."""
    J = wk[_WJ:_WJ + 27]
    e0, e1, e2 = wk[_WE], wk[_WE + 1], wk[_WE + 2]
    for r in range(9):
        buf[BUF_DDQ + r] += J[r] * e0 + J[9 + r] * e1 + J[18 + r] * e2
    b, JT = wk[_WB:_WB + 9], wk[_WJT:_WJT + 54]
    _rows_jac(p, buf, b, JT)  # b = M q̈ + h, JT = Φ_qᵀ (9 x 6)
    for j in range(6):
        b[j] += damp[j] * buf[BUF_DQ + j] + arm[j] * buf[BUF_DDQ + j]
    for m in range(act.shape[0]):
        b[act[m]] -= tau[m]
    N, r6 = wk[_WN:_WN + 36], wk[_WR:_WR + 6]
    for a in range(6):
        acc = 0.0
        for r in range(9):
            acc += JT[6 * r + a] * b[r]
        r6[a] = acc
        for c in range(6):
            acc = 0.0
            for r in range(9):
                acc += JT[6 * r + a] * JT[6 * r + c]
            N[6 * a + c] = acc
    _solve(N, r6, 6)
    for a in range(6):
        lam[a] = r6[a]


def _force(p, buf, lam, j_to, j_from):
    """F0: λR (the force of the object side on arm R at D) along the unit vector from joint
    j_from to joint j_to of the chain state in buf, N (0 if the joints coincide)."""
    xt, yt = _jpos(p, buf, j_to)
    xf, yf = _jpos(p, buf, j_from)
    dx, dy = xt - xf, yt - yf
    n = math.sqrt(dx * dx + dy * dy)
    if n < 1e-12:
        return 0.0
    return (lam[3] * dx + lam[4] * dy) / n


def state_lambda(p, y, tau, act, damp, arm, buf, wk, lam):
    """q, q̇ (into buf) and λ of the state y = (θR, θ̇R) under tau; returns the chain status."""
    st = _accel(p, y[0], y[1], y[2], y[3], y[4], y[5], tau, act, damp, arm, buf, wk)
    if st != 0:
        return st
    _lambda(p, tau, act, damp, arm, buf, wk, lam)
    return 0


def queue_command(i, tau_cmd, lim, stats, ring, tick_cmd):
    """Tick i's command: recorded, clipped to ±lim (the commanded peaks and the saturation
    counts of controller.verdict's per-call layout), its applied peaks, into the ring."""
    R = ring.shape[0]
    for m in range(tau_cmd.shape[0]):
        x = tau_cmd[m]
        tick_cmd[i, m] = x
        a = abs(x)
        if a > stats[CMD + m] and math.isfinite(a):
            stats[CMD + m] = a
        if a > lim[m]:
            x = lim[m] if x > 0.0 else -lim[m]
            stats[SAT + m] += 1.0
        ring[i % R, m] = x
        if abs(x) > stats[m]:
            stats[m] = abs(x)
    stats[7] += 1.0


def observe_kernel(i, t, p, y, tau, act, damp, arm, buf, wk, lam, jq, q_true, dq_true, sp, sst,
                   jnoise, q_meas, dq_meas, wnoise, obs, off):  # fmt: skip
    """The flat observation of tick i at time t (module step 1) into obs; off holds the
    offsets of q, dq, wrench, tau_applied, q_true, dq_true (-1: not observed). Returns the
    chain status of the state y."""
    if state_lambda(p, y, tau, act, damp, arm, buf, wk, lam) != 0:
        return 1
    for j in range(jq.shape[0]):
        q_true[j] = buf[BUF_Q + jq[j]]
        dq_true[j] = buf[BUF_DQ + jq[j]]
    measure_joints(i, q_true, dq_true, sp, sst, jnoise, q_meas, dq_meas)
    obs[0] = float(i)
    obs[1] = t
    n = jq.shape[0]
    row = min(i, wnoise.shape[0] - 1)
    for j in range(n):
        obs[off[0] + j] = q_meas[j]
        obs[off[1] + j] = dq_meas[j]
    for c in range(6):
        obs[off[2] + c] = lam[c] + wnoise[row, c]
    for m in range(tau.shape[0]):
        obs[off[3] + m] = tau[m]
    if off[4] >= 0:
        for j in range(n):
            obs[off[4] + j] = q_true[j]
            obs[off[5] + j] = dq_true[j]
    return 0


def plant_steps(k, stop, n_steps, every, h, p, act, damp, arm, ring, L, D, y, j_to, j_from,
                mp, mwin, mst, active, qadr, warn, buf, wk, tau, lam, yt, kk,
                s_t, s_q, s_dq, s_tau, s_lam, s_f0, io):  # fmt: skip
    """Advance the plant from step k to step stop (module steps 2-3), sampling the states at
    k % every == 0 and the last one (k = n_steps, which is sampled, not stepped). active:
    the controller's own "active" diagnostic of the tick, which marks an ASC crossing of
    these steps as covered (information only).

    io (float64): [0] the step reached, [1] the number of samples, [2] the peak |F0|, [3]
    the time of a failure, s; y holds the state reached, yt[0:6] the state where arm L could
    not close the chain (CHAIN_FAILED: a state of the step or an RK4 stage's). Returns
    CHECK_OK, CHECK_NOT_FINITE, CHECK_WORKSPACE or CHAIN_FAILED.
    """
    R = ring.shape[0]
    na = act.shape[0]
    ns = int(io[1])
    f_peak = io[2]
    code = CHECK_OK
    while k < stop:
        j = applied_tick(k, L, D) % R
        for m in range(na):
            tau[m] = ring[j, m]
        t = k * h
        if _accel(p, y[0], y[1], y[2], y[3], y[4], y[5], tau, act, damp, arm, buf, wk) != 0:
            for i in range(6):
                yt[i] = y[i]
            code = CHAIN_FAILED
            io[3] = t
            break
        for i in range(3):
            kk[i] = y[3 + i]
            kk[3 + i] = wk[_WE + i]
        _lambda(p, tau, act, damp, arm, buf, wk, lam)
        f = _force(p, buf, lam, j_to, j_from)
        if k % every == 0 or k == n_steps:
            s_t[ns] = t
            for i in range(9):
                s_q[ns, i] = buf[BUF_Q + i]
                s_dq[ns, i] = buf[BUF_DQ + i]
            for m in range(na):
                s_tau[ns, m] = tau[m]
            for i in range(6):
                s_lam[ns, i] = lam[i]
            s_f0[ns] = f
            ns += 1
        if k == n_steps:
            k += 1
            break
        # stages 2-4 of RK4 (kk accumulates k1 + 2 k2 + 2 k3 + k4)
        failed = False
        for stage in range(3):
            c = 0.5 * h if stage < 2 else h
            w = 1.0 if stage == 2 else 2.0
            finite = True
            for i in range(3):
                ki_v = (kk[i] if stage == 0 else yt[6 + i])
                ki_a = (kk[3 + i] if stage == 0 else yt[9 + i])
                yt[i] = y[i] + c * ki_v
                yt[3 + i] = y[3 + i] + c * ki_a
                if not (math.isfinite(yt[i]) and math.isfinite(yt[3 + i])):
                    finite = False
            if not finite:
                code = CHECK_NOT_FINITE
                break
            if _accel(p, yt[0], yt[1], yt[2], yt[3], yt[4], yt[5], tau, act, damp, arm,
                      buf, wk) != 0:  # fmt: skip
                failed = True
                break
            for i in range(3):
                yt[6 + i] = yt[3 + i]
                yt[9 + i] = wk[_WE + i]
                kk[i] += w * yt[6 + i]
                kk[3 + i] += w * yt[9 + i]
        if failed or code != CHECK_OK:
            if failed:
                code = CHAIN_FAILED
            io[3] = t
            break
        if math.isfinite(f) and abs(f) > f_peak:
            f_peak = abs(f)
        for i in range(6):
            y[i] += h / 6.0 * kk[i]
        k += 1
        t = k * h
        finite = True
        for i in range(6):
            if not math.isfinite(y[i]):
                finite = False
        if not finite:
            code = CHECK_NOT_FINITE
            io[3] = t
            break
        if _chain(p, y[0], y[1], y[2], y[3], y[4], y[5], 0.0, 0.0, 0.0, buf) != 0:
            for i in range(6):
                yt[i] = y[i]
            code = CHAIN_FAILED
            io[3] = t
            break
        v = step_verdict(t, buf[BUF_Q:BUF_Q + 9], buf[BUF_DQ:BUF_DQ + 9], warn, qadr,
                         WORKSPACE_LIMIT_M, mp, mwin, mst, active)  # fmt: skip
        if v != CHECK_OK and v != CHECK_ASC:
            code = v
            io[3] = t
            break
    io[0] = k
    io[1] = ns
    io[2] = f_peak
    return code


jit_all(globals(), "_accel _lambda _force state_lambda queue_command observe_kernel plant_steps")


# -- Python-level helpers (tests and the plant) ----------------------------------------------
def _arrays(scenario: Scenario, joints: tuple[str, ...]):
    """(p, act, damping, armature) of a scenario's plant for the motors joints."""
    sys = scenario.plant_system
    p = plant_params(sys, int(scenario.trajectory.elbows[0]))
    act = np.array([JOINTS.index(j) for j in joints], dtype=np.int64)
    damp = np.array(scenario.plant.damping, dtype=float)
    arm = np.array(scenario.plant.armature, dtype=float)
    return p, act, damp, arm


def accelerations(scenario: Scenario, thR, dthR, tau, joints: tuple[str, ...] | None = None):
    """θ̈R (3,) of the plant at (θR, θ̇R) under the torques tau (order of joints, default
    control.actuated), rad/s² (the compiled right-hand side of the integrator).

    Raises:
        KinematicsError: arm L cannot close the chain at this state.
    """
    joints = tuple(scenario.control.actuated) if joints is None else tuple(joints)
    p, act, damp, arm = _arrays(scenario, joints)
    buf, wk = np.zeros(BUF_OUT), np.zeros(_WSIZE)
    y = np.concatenate([np.asarray(thR, float), np.asarray(dthR, float)])
    st = _accel(p, y[0], y[1], y[2], y[3], y[4], y[5], np.asarray(tau, float), act, damp, arm,
                buf, wk)  # fmt: skip
    if st != 0:
        _raise_chain(scenario.plant_system, y, int(scenario.trajectory.elbows[0]), None)
    return wk[_WE:_WE + 3].copy()


def wrist_lambda(scenario: Scenario, thR, dthR, tau, joints: tuple[str, ...] | None = None):
    """(q (9,), q̇ (9,), λ (6,)): the plant's chain state and wrist wrench at (θR, θ̇R) under
    the torques tau (the paper's λ: N, N, N m at B then D, world frame).

    Raises:
        KinematicsError: arm L cannot close the chain at this state.
    """
    joints = tuple(scenario.control.actuated) if joints is None else tuple(joints)
    p, act, damp, arm = _arrays(scenario, joints)
    buf, wk, lam = np.zeros(BUF_OUT), np.zeros(_WSIZE), np.zeros(6)
    y = np.concatenate([np.asarray(thR, float), np.asarray(dthR, float)])
    if state_lambda(p, y, np.asarray(tau, float), act, damp, arm, buf, wk, lam) != 0:
        _raise_chain(scenario.plant_system, y, int(scenario.trajectory.elbows[0]), None)
    return buf[BUF_Q:BUF_Q + 9].copy(), buf[BUF_DQ:BUF_DQ + 9].copy(), lam


def _raise_chain(sys: SystemParams, y: np.ndarray, sigma_L: int, t: float | None) -> None:
    """The KinematicsError of a state where arm L cannot close the chain."""
    right_arm_to_chain(sys, y[:3], y[3:], np.zeros(3), sigma_L, t=t)
    when = "" if t is None else f" at t = {t:.4f} s"
    raise KinematicsError(f"arm L cannot close the chain{when}", arm="L", t=t)


def _whole(x: float, h: float) -> int | None:
    """x / h if it is a whole number (to 1e-9 relative), else None."""
    n = x / h
    r = round(n)
    return int(r) if abs(n - r) <= 1e-9 * max(1.0, abs(n)) else None


def plan_clock(scenario: Scenario, h: float) -> tuple[int, int]:
    """(D, L): plan steps per tick and of delay for the plan step h, s.

    Raises:
        ScenarioError: the control period or the delay is not a whole number of plan steps.
    """
    c = scenario.control
    if not (h > 0.0 and math.isfinite(h)):
        raise ScenarioError(f"[sim] plan_timestep = {h:g} s must be a positive number")
    D = 1
    if c.rate_hz > 0.0:
        period = 1.0 / c.rate_hz
        n = _whole(period, h)
        if n is None or n < 1:
            raise ScenarioError(
                f"[control] rate_hz = {c.rate_hz:g}: a tick of {period:.6g} s is "
                f"{period / h:.6g} plan steps of {h:g} s (sim.plan_timestep), not a whole "
                "number; choose a rate whose period is a multiple of sim.plan_timestep"
            )
        D = n
    L = _whole(c.delay_s, h) if c.delay_s > 0.0 else 0
    if L is None:
        raise ScenarioError(
            f"[control] delay_s = {c.delay_s:g} s is not a multiple of the plan step "
            f"sim.plan_timestep = {h:g} s"
        )
    return D, L


def _check_plant(scenario: Scenario) -> None:
    fl = scenario.plant.frictionloss
    if any(v != 0.0 for v in fl):
        bad = ", ".join(f"{j} = {v:g}" for j, v in zip(JOINTS, fl, strict=True) if v != 0.0)
        raise ScenarioError(
            f"[plant] frictionloss ({bad} N m): the analytic plant has no model of dry "
            "friction; run it in MuJoCo (asc-testbed run) or set plant.frictionloss to zeros"
        )


class AnalyticPlant(TickedPlant):
    """The analytic plant of a scenario, advanced tick by tick (the module's steps 1-3); the
    interface of :class:`experiments.sim.contract_run.MujocoPlant`, so that
    :func:`experiments.sim.contract_run.drive` runs it unchanged.

    Usage: ``reset(n_diag)``, then while not ``done``: ``obs = observe()`` and
    ``advance(tau, diag)``; finally ``result(name, diagnostics)``.

    Args:
        scenario: the resolved scenario (the plant from [plant], the clock from [control] on
            the plan step sim.plan_timestep, the sensors from [sensors]).
        record_dt: sampling interval of the result, s.
        t_end: stop time, s (default the motion's duration).

    Raises:
        ScenarioError: the control period or delay is not a whole number of plan steps, or
            the plant has dry friction.
    """

    simulator = "analytic"

    def __init__(self, scenario: Scenario, record_dt: float = 0.001, t_end: float | None = None):
        self.scenario = scenario
        self.h = h = float(scenario.sim.plan_timestep)
        self.D, self.L = plan_clock(scenario, h)
        _check_plant(scenario)
        T = scenario.trajectory.duration if t_end is None else t_end
        self.n_steps = int(round(T / h))
        self.every = max(1, int(round(record_dt / h)))
        self.n_ticks = self.n_steps // self.D + 1
        self.spec = spec = make_spec(scenario, n_ticks=self.n_ticks, timestep=h)
        joints = spec.actuated
        self.nj, self.na = spec.n_joints, spec.n_actuated
        self.jq = np.array([JOINTS.index(n) for n in spec.joints], np.int64)
        self.p, self.act, self.damp, self.arm = _arrays(scenario, joints)
        self.sigma_L = int(scenario.trajectory.elbows[0])
        self.lim = motor_limits(scenario, joints)
        to, frm = judge_pair(joints)
        self.j_to, self.j_from = JOINTS.index(to), JOINTS.index(frm)
        self.sp = sensor_params(scenario.sensors, 1.0 / spec.period_s)
        self.jnoise = joint_noise_table(scenario.sensors, self.n_ticks, self.nj)
        self.wnoise = wrench_noise_table(scenario.sensors, self.n_ticks)
        slc = spec.obs_slices
        self.off = np.array([slc[k].start if k in slc else -1 for k in
                             ("q", "dq", "wrench", "tau_applied", "q_true", "dq_true")],
                            dtype=np.int64)  # fmt: skip
        self.qadr = np.arange(9, dtype=np.int64)
        self.warn = np.zeros(1, dtype=np.int32)
        self.buf, self.wk = np.zeros(BUF_OUT), np.zeros(_WSIZE)
        self.yt, self.kk = np.zeros(12), np.zeros(6)
        self.io = np.zeros(4)
        monitor_warm_up()

    # -- the loop ---------------------------------------------------------------------------
    def reset(self, n_diag: int = 0) -> None:
        """The start state (the plant's own consistent pose at the plan's start), empty
        buffers, the sensors' state."""
        q0, dq0 = home_state(self.scenario)
        self.y = np.concatenate([q0[3:6], dq0[3:6]]).astype(float)
        self.k = 0
        self.error: str | None = None
        self.sst = np.zeros(max(S_SIZE, 3 * self.nj + 1))
        self.obs = np.zeros(self.spec.n_obs)
        self.q_true, self.dq_true = np.zeros(self.nj), np.zeros(self.nj)
        self.q_meas, self.dq_meas = np.zeros(self.nj), np.zeros(self.nj)
        self.lam = np.zeros(6)
        self.tau = np.zeros(self.na)
        """The torques applied in the last step (zero before the first)."""
        self.ring = np.zeros((clock_ring(self.D, self.L), self.na))
        self.tick_cmd = np.zeros((self.n_ticks, self.na))
        self.tick_diag = np.full((self.n_ticks, n_diag), np.nan)
        self.stats = np.zeros(CALL_SIZE)
        self.io[:] = 0.0
        self.sample_s = 0.0
        self.mon = Monitor(self.scenario.plant_system, self.scenario.trajectory,
                           ActuationSet(tuple(self.spec.actuated)), [], verdict=False)  # fmt: skip
        m = self.n_steps // self.every + 2
        self.s_t, self.s_f0 = np.zeros(m), np.zeros(m)
        self.s_q, self.s_dq = np.zeros((m, 9)), np.zeros((m, 9))
        self.s_tau, self.s_lam = np.zeros((m, self.na)), np.zeros((m, 6))
        self.active_index: int | None = None
        """The controller's "active" diagnostic (its index; set by drive), which marks a
        crossing as covered (information, not a verdict: crossing an ASC never fails a user
        controller)."""
        if _chain(self.p, *self.y, 0.0, 0.0, 0.0, self.buf) != 0:
            self.error = self._chain_error(0.0, self.y)
            return
        self.mon.step(0.0, self.buf[BUF_Q:BUF_Q + 9].copy(), self.qadr)

    @property
    def time(self) -> float:
        """The time of the current state, s."""
        return min(self.k, self.n_steps) * self.h

    def observe(self) -> np.ndarray:
        """The flat observation of the current tick (a view, valid until the next call;
        after the motion's end, a Gymnasium env's last observation, the last tick's)."""
        i = min(self.k // self.D, self.n_ticks - 1)
        if observe_kernel(i, i * self.spec.period_s, self.p, self.y, self.tau, self.act,
                          self.damp, self.arm, self.buf, self.wk, self.lam, self.jq,
                          self.q_true, self.dq_true, self.sp, self.sst, self.jnoise,
                          self.q_meas, self.dq_meas, self.wnoise, self.obs,
                          self.off) != 0:  # fmt: skip
            # not reached: every state the loop accepts closes the chain
            raise KinematicsError(self._chain_error(self.time, self.y))
        return self.obs

    def advance(self, tau_cmd: np.ndarray, diag: np.ndarray | None = None) -> None:
        """Queue the tick's command (clipped to the motors) and integrate to the next tick,
        judging every step; the last call also samples the final state."""
        i = self.k // self.D
        queue_command(i, np.asarray(tau_cmd, dtype=float), self.lim, self.stats, self.ring,
                      self.tick_cmd)  # fmt: skip
        if diag is not None and diag.size:
            self.tick_diag[i] = diag
        ai = self.active_index
        active = bool(ai is not None and diag is not None and diag[ai] == diag[ai]
                      and diag[ai] != 0.0)  # fmt: skip
        stop = min((i + 1) * self.D, self.n_steps + 1)
        mon = self.mon
        code = plant_steps(self.k, stop, self.n_steps, self.every, self.h, self.p, self.act,
                           self.damp, self.arm, self.ring, self.L, self.D, self.y, self.j_to,
                           self.j_from, mon.params, mon.win, mon.state, active, self.qadr,
                           self.warn,
                           self.buf, self.wk, self.tau, self.lam, self.yt, self.kk, self.s_t,
                           self.s_q, self.s_dq, self.s_tau, self.s_lam, self.s_f0,
                           self.io)  # fmt: skip
        self.k = int(self.io[0])
        if code != CHECK_OK:
            t = float(self.io[3])
            if code == CHAIN_FAILED:
                self.error = self._chain_error(t, self.yt[:6])
            elif code == CHECK_NOT_FINITE:
                self.error = f"the analytic state is not finite at t = {t:.4f} s"
            elif code == CHECK_WORKSPACE:
                self.error = (f"the object left the workspace (|P| > {WORKSPACE_LIMIT_M} m) "
                              f"at t = {t:.4f} s")  # fmt: skip
            else:
                self.error = f"health check {code} at t = {t:.4f} s"

    def _chain_error(self, t: float, y: np.ndarray) -> str:
        try:
            _raise_chain(self.scenario.plant_system, np.array(y), self.sigma_L, None)
        except KinematicsError as exc:
            return (f"{exc}: the chain does not close on arm L's elbow branch "
                    f"(sigma_L = {self.sigma_L}; the analytic plant cannot pass arm L's folded "
                    f"or stretched pose) (analytic run stopped at t = {t:.4f} s)")
        raise AssertionError("unreachable")  # pragma: no cover

    def result(self, name: str, diagnostics: tuple[str, ...]) -> RunResult:
        """The run's RunResult (see :func:`run_analytic`)."""
        self.stats[6] = self.io[2]
        n = int(self.io[1])
        return _result(self, name, diagnostics, n)


def _result(pl: AnalyticPlant, name: str, diagnostics: tuple[str, ...], n: int) -> RunResult:
    scenario, spec = pl.scenario, pl.spec
    t = pl.s_t[:n].copy()
    ticks = np.minimum(np.round(t / pl.h).astype(np.int64) // pl.D, pl.n_ticks - 1)
    joints = spec.actuated
    extra: dict[str, np.ndarray] = {}
    for m, j in enumerate(joints):
        extra[f"tau_cmd_{j}"] = pl.tick_cmd[ticks, m]
    for m, dn in enumerate(diagnostics):
        extra[f"diag_{dn}"] = pl.tick_diag[ticks, m]
    active = np.zeros(n, dtype=bool)
    if "active" in diagnostics:
        col = extra["diag_active"]
        active = np.isfinite(col) & (col != 0.0)
    peaks = call_peaks(pl.stats, joints)
    peaks["controller_ticks"] = peaks.pop("law_calls")
    mp = pl.mon.peaks()
    peaks.update(  # no welds: the analytic chain closes exactly
        max_path_deviation_m=mp["max_path_deviation_m"],
        max_orientation_deviation_rad=mp["max_orientation_deviation_rad"],
        min_abs_asc_measure=mp["min_abs_asc_measure"],
    )
    peaks.update(pl.mon.summary())
    summary = {
        "controller": name,
        # the summary's "method": the baseline's name, else "controller" (not control.method)
        "method": scenario.control.method if scenario.control.controller is None
        else "controller",
        "controller_diagnostics": list(diagnostics),
        "simulator": "analytic",
        "timestep_s": pl.h,
        "integrator": "RK4",
        "control_period_s": spec.period_s,
    }
    f0 = pl.s_f0[:n].copy()
    return RunResult(
        scenario=scenario,
        t=t,
        q=pl.s_q[:n].copy(),
        dq=pl.s_dq[:n].copy(),
        tau=pl.s_tau[:n].copy(),
        lam=pl.s_lam[:n].copy(),
        F0_raw=f0,
        F0=f0.copy(),
        in_window=active,
        alpha_hat=np.zeros((n, 3)),
        windows=[],
        t_asc=_planned_asc(scenario, joints),
        completed=pl.error is None,
        error=pl.error,
        extra=extra,
        extra_summary=summary,
        joints=tuple(joints),
        peaks=peaks,
    )


def run_analytic(
    scenario: Scenario,
    controller=None,
    record_dt: float = 0.001,
    t_end: float | None = None,
    timing: dict[str, float] | None = None,
    supplier: Supplier | None = None,
) -> RunResult:
    """The closed loop of a controller of the contract on the analytic plant (no MuJoCo).

    Args:
        scenario: the resolved scenario (control.controller names the controller unless
            controller or supplier is given).
        controller: a Python controller instance, or a class called with the spec.
        record_dt: sampling interval of the results, s (verdicts come from every step).
        t_end: stop time, s (default the motion's duration).
        timing: filled with wall_s, sample_s, result_s, steps.
        supplier: an opened supplier (tests; the run closes it).

    Returns:
        The RunResult judged from the analytic model: tau the applied torques, lam the wrist
        wrench λ of the model, F0 the actuated set's internal force from it; extra columns
        tau_cmd_* (the commanded torques of each tick) and diag_* (the controller's
        diagnostics); summary "simulator": "analytic".

    Raises:
        ScenarioError: the clock does not fit the plan step, or the plant has dry friction.
        ControllerLoadError: the controller cannot be loaded or created.
    """
    plant = AnalyticPlant(scenario, record_dt=record_dt, t_end=t_end)
    sup = open_controller(scenario, plant.spec, controller) if supplier is None else supplier
    try:
        return drive(plant, sup, timing)
    finally:
        sup.close()
