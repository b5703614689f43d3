"""A MuJoCo run of a controller of the contract (controller/contract.py), judged by MuJoCo.

Per simulator step k (h the timestep, D steps per tick, L steps of delay):

1. if k = i D is a tick: read every joint through the sensor model
   (:func:`controller.realtime.sensors.measure_joints`), the wrist force/torque sensors at B
   and D (the latest forward pass, plus ``[sensors]`` noise), and the torques applied in the
   step before; call the controller; check its torques (length, finite); clip them to the
   motors' limits (counting each clipped joint) and queue them for step i D + L;
2. apply the queued command of tick j = max(0, (k − L) // D) for the whole step (zero-order
   hold over the integrator's stages);
3. step MuJoCo and judge the new state (:func:`controller.compiled.monitor.step_verdict`):
   finite, no MuJoCo warning, in the workspace, the actuated set's ASC measure and its sign
   changes, the peaks of |P − P*| and of the weld violation; and the internal force F0 of the
   actuated set from MuJoCo's wrist sensors at that step (:func:`judge_force`).

Crossing an ASC is not an error for a user controller: the run reports its crossings and
fails only where the plant fails (NaN, warning, out of the workspace) or the controller does
(an exception, bad torques, no answer, a crash). Everything in the summary comes from
MuJoCo's state and sensors, never from what the controller says of itself.
"""

from __future__ import annotations

import math
import time

import mujoco
import numpy as np

from controller.actuation import ActuationSet
from controller.compiled.fast import AVAILABLE, CHECK_OK, _jit
from controller.compiled.monitor import CHECK_ASC, step_verdict
from controller.compiled.monitor import warm_up as monitor_warm_up
from controller.errors import ControllerError, TestbedError
from controller.internal_force import PAIR_ORDER
from controller.params import Scenario
from controller.realtime.clock import Clock, applied_tick, motor_limits
from controller.realtime.sensors import (
    S_SIZE,
    joint_noise_table,
    measure_joints,
    sensor_params,
    wrench_noise_table,
)
from controller.result import LAMBDA_NAMES, RunResult
from controller.verdict import CALL_SIZE, Monitor, call_peaks, clip_and_count
from experiments.plugins.base import Supplier, make_spec, open_controller
from experiments.sim.gripper import GraspMonitor, add_grasp
from experiments.sim.model import QPOS_NAMES, build_model, start_state
from experiments.sim.sampling import SampleBuffer
from experiments.sim.simulate import _RUN_LOCK, _health_error, _integrator
from experiments.sim.wrench import WRIST_SITES

__all__ = ["run_contract", "judge_pair", "judge_force"]

WORKSPACE_LIMIT_M = 2.0


def judge_pair(joints: tuple[str, ...]) -> tuple[str, str]:
    """(to, from): the two passive joints of the actuated set whose line carries its internal
    force (controller.internal_force.force_pair); for a redundant set the link 2R pair
    (R3, R2), the force along link 2R."""
    S = ActuationSet(tuple(joints))
    if S.redundant:
        return "R3", "R2"
    passive = [j for j in PAIR_ORDER if j in S.unactuated]
    return passive[0], passive[1]


def judge_force(sens, d_force, d_xaxis, p_to, p_from) -> float:
    """F0 of the actuated set from MuJoCo's sensors of one forward pass: the force λR that
    the object side exerts on arm R at D (minus the D force sensor's reading, turned to the
    world by the D frame's x axis) along the unit vector u from the position of joint
    p_from to that of p_to (framepos sensors), N. For L1-L2-R1 (passive R3, R2) u runs along
    link 2R and this is the paper's F0 of eqs. 47-48. Arguments: sensordata and the
    addresses of the D force, the D x axis and the two joint positions."""
    c, s_ = sens[d_xaxis], sens[d_xaxis + 1]
    f0, f1 = sens[d_force], sens[d_force + 1]
    fx = -(c * f0 - s_ * f1)
    fy = -(s_ * f0 + c * f1)
    dx = sens[p_to] - sens[p_from]
    dy = sens[p_to + 1] - sens[p_from + 1]
    n = math.sqrt(dx * dx + dy * dy)
    if n < 1e-12:
        return 0.0
    return (fx * dx + fy * dy) / n


def wrist_reading(sens, adr, noise_row, out) -> None:
    """The observation's wrench (fx, fy, mz at B, then at D; the paper's λ, world frame) from
    the force and torque sensors and the wrist frames' x axes of one forward pass, plus one
    row of noise. adr: the addresses of B force, B torque, D force, D torque, B x axis, D x
    axis in sensordata. The frames turn about z only (a planar chain)."""
    for j in range(2):
        f, t, x = adr[2 * j], adr[2 * j + 1], adr[4 + j]
        c, s_ = sens[x], sens[x + 1]
        out[3 * j] = -(c * sens[f] - s_ * sens[f + 1]) + noise_row[3 * j]
        out[3 * j + 1] = -(s_ * sens[f] + c * sens[f + 1]) + noise_row[3 * j + 1]
        out[3 * j + 2] = -sens[t + 2] + noise_row[3 * j + 2]


if AVAILABLE:
    judge_force = _jit(judge_force)
    wrist_reading = _jit(wrist_reading)


def run_contract(
    scenario: Scenario,
    controller=None,
    record_dt: float = 0.001,
    t_end: float | None = None,
    progress: bool = False,
    timing: dict[str, float] | None = None,
    supplier: Supplier | None = None,
) -> RunResult:
    """Simulate the scenario in MuJoCo with a controller of the contract in the loop.

    Args:
        scenario: the resolved scenario (control.controller names the controller unless
            controller or supplier is given).
        controller: a Python controller instance, or a class called with the spec.
        record_dt: sampling interval of the results, s (verdicts come from every step).
        t_end: stop time, s (default the motion's duration).
        progress: a progress line on stderr.
        timing: filled with wall_s, sample_s, result_s, steps.
        supplier: an opened supplier (tests; the run closes it).

    Returns:
        The RunResult judged from MuJoCo: tau the applied torques, lam MuJoCo's wrist forces,
        F0 the actuated set's internal force from them; extra columns tau_cmd_* (the
        commanded torques of each tick) and diag_* (the controller's diagnostics).

    Raises:
        ControllerLoadError: the controller cannot be loaded or created.
    """
    plant = MujocoPlant(scenario, record_dt=record_dt, t_end=t_end)
    sup = open_controller(scenario, plant.spec, controller) if supplier is None else supplier
    try:
        return drive(plant, sup, timing)
    finally:
        sup.close()


def drive(plant, sup: Supplier, timing: dict[str, float] | None = None) -> RunResult:
    """The lockstep of a plant (MuJoCo or the analytic model) and a supplier: observe at each
    tick, step the controller, advance the plant to the next tick; the result."""
    tau = np.zeros(plant.spec.n_actuated)
    diag = np.full(len(sup.diagnostics), np.nan)
    plant.reset(len(sup.diagnostics))
    if "active" in sup.diagnostics:  # the crossings' "covered": where it said it was active
        plant.active_index = sup.diagnostics.index("active")
    wall0 = time.perf_counter()
    try:
        sup.reset(plant.spec.seed)
    except ControllerError as exc:
        plant.fail(f"{exc} (before the run)")
    while not plant.done:
        obs = plant.observe()
        try:
            sup.step(obs, tau, diag)
        except ControllerError as exc:
            plant.fail(f"{exc} ({plant.simulator} run stopped at t = {plant.time:.4f} s)")
            break
        plant.advance(tau, diag)
    wall1 = time.perf_counter()
    result = plant.result(sup.name, sup.diagnostics)
    if sup.traceback:
        result.files["controller_traceback.txt"] = sup.traceback.encode()
    if timing is not None:
        timing.update(wall_s=wall1 - wall0, sample_s=plant.sample_s,
                      result_s=time.perf_counter() - wall1,
                      steps=float(plant.steps_done))  # fmt: skip
    return result


class TickedPlant:
    """The tick bookkeeping every plant of the contract shares (MujocoPlant, the analytic
    plant): k the next simulator step, D steps per tick, n_steps, error."""

    k: int
    D: int
    n_steps: int
    error: str | None

    @property
    def done(self) -> bool:
        """True once the motion's end is sampled or the run failed."""
        return self.error is not None or self.k > self.n_steps

    @property
    def steps_done(self) -> int:
        return min(self.k, self.n_steps)

    @property
    def tick(self) -> int:
        return self.k // self.D

    def fail(self, message: str) -> None:
        """End the run with an error (the controller's)."""
        self.error = message


class MujocoPlant(TickedPlant):
    """The MuJoCo plant of a scenario, advanced tick by tick (the module's steps 1-3).

    Usage: ``reset(n_diag)``, then while not ``done``: ``obs = observe()`` and
    ``advance(tau, diag)``; finally ``result(name, diagnostics)``. The run loop
    (:func:`drive`) and the Gymnasium environment (asc_testbed.gym) drive it alike.

    Args:
        scenario: the resolved scenario (the plant from [plant], the clock from [control],
            the sensors from [sensors]).
        record_dt: sampling interval of the result, s.
        t_end: stop time, s (default the motion's duration).
    """

    simulator = "MuJoCo"

    def __init__(self, scenario: Scenario, record_dt: float = 0.001, t_end: float | None = None):
        self.scenario = scenario
        self.model = model = build_model(scenario)
        self.data = mujoco.MjData(model)
        dt = model.opt.timestep
        T = scenario.trajectory.duration if t_end is None else t_end
        self.n_steps = int(round(T / dt))
        self.every = max(1, int(round(record_dt / dt)))
        clock = Clock.of(scenario, dt)
        self.D, self.L = clock.decimation, clock.delay_steps
        self.n_ticks = self.n_steps // self.D + 1
        self.spec = spec = make_spec(scenario, n_ticks=self.n_ticks, timestep=dt)
        joints = spec.actuated
        self.nj, self.na = spec.n_joints, spec.n_actuated
        self.qadr = [int(model.joint(n).qposadr[0]) for n in QPOS_NAMES]
        self.vadr = [int(model.joint(n).dofadr[0]) for n in QPOS_NAMES]
        self.qadr_arr = np.array(self.qadr, dtype=np.int64)
        self.jq = np.array([int(model.joint(n).qposadr[0]) for n in spec.joints], np.int64)
        self.jv = np.array([int(model.joint(n).dofadr[0]) for n in spec.joints], np.int64)
        self.act = np.array([model.actuator(j).id for j in joints], dtype=np.int64)
        self.lim = motor_limits(scenario, joints)
        names = [f"{s}_{k}" for s in WRIST_SITES for k in ("force", "torque")]
        names += [f"{s}_xaxis" for s in WRIST_SITES]
        self.sadr6 = np.array([int(model.sensor(n).adr[0]) for n in names], dtype=np.int64)
        to, frm = judge_pair(joints)
        self.p_to, self.p_from = (int(model.sensor(f"{j}_pos").adr[0]) for j in (to, frm))
        self.sp = sensor_params(scenario.sensors, 1.0 / spec.period_s)
        self.jnoise = joint_noise_table(scenario.sensors, self.n_ticks, self.nj)
        self.wnoise = wrench_noise_table(scenario.sensors, self.n_ticks)
        self.slc = spec.obs_slices
        self.integrate = _integrator(model)
        monitor_warm_up()

    # -- the loop ---------------------------------------------------------------------------
    def reset(self, n_diag: int = 0) -> None:
        """The start state (the plant's own consistent pose at the plan's start), empty
        buffers, the sensors' state."""
        model, data = self.model, self.data
        mujoco.mj_resetData(model, data)
        with _RUN_LOCK:  # no other thread's control callback in these forwards
            mujoco.set_mjcb_control(None)
            start_state(model, data, self.scenario)
            mujoco.mj_forward(model, data)  # the sensors of the start state (the first wrench)
        self.grasp = None  # the frictional grasp's judge (experiments/sim/gripper.py)
        if self.scenario.grasp.model == "friction":
            self.grasp = GraspMonitor(model, self.scenario, self.n_steps // self.every + 2)
            self.grasp.start(data)
        self.k = 0
        self.error: str | None = None
        self.sst = np.zeros(max(S_SIZE, 3 * self.nj + 1))
        self.obs = np.zeros(self.spec.n_obs)
        self.q_true, self.dq_true = np.zeros(self.nj), np.zeros(self.nj)
        self.q_meas, self.dq_meas = np.zeros(self.nj), np.zeros(self.nj)
        self.wrench = np.zeros(6)
        self.ring = np.zeros((clock_ring(self.D, self.L), self.na))
        self.tick_cmd = np.zeros((self.n_ticks, self.na))
        self.tick_diag = np.full((self.n_ticks, n_diag), np.nan)
        self.stats = np.zeros(CALL_SIZE)
        self.f_peak = 0.0
        self.sample_s = 0.0
        self.warnings: list[str] = []
        self.mon = Monitor(self.scenario.plant_system, self.scenario.trajectory,
                           ActuationSet(tuple(self.spec.actuated)), [], verdict=False)  # fmt: skip
        self.samples = SampleBuffer(model, data, self.n_steps // self.every + 2, self.qadr,
                                    self.vadr, 0, self.act)  # fmt: skip
        self.sample_f0 = np.zeros(self.n_steps // self.every + 2)
        self.mon.step(data.time, data.qpos, self.qadr_arr)
        self.active_index: int | None = None
        """The controller's "active" diagnostic (its index), which marks a crossing as
        covered (information, not a verdict: crossing an ASC never fails a user controller)."""

    @property
    def time(self) -> float:
        return float(self.data.time)

    def observe(self) -> np.ndarray:
        """The flat observation of the current tick (a view, valid until the next call)."""
        # after the motion's end (a Gymnasium env's last observation) the last tick's row
        d, slc, obs = self.data, self.slc, self.obs
        i = min(self.k // self.D, self.n_ticks - 1)
        np.take(d.qpos, self.jq, out=self.q_true)
        np.take(d.qvel, self.jv, out=self.dq_true)
        measure_joints(i, self.q_true, self.dq_true, self.sp, self.sst, self.jnoise,
                       self.q_meas, self.dq_meas)  # fmt: skip
        wrist_reading(d.sensordata, self.sadr6, self.wnoise[i], self.wrench)
        obs[0], obs[1] = float(i), i * self.spec.period_s
        obs[slc["q"]] = self.q_meas
        obs[slc["dq"]] = self.dq_meas
        obs[slc["wrench"]] = self.wrench
        obs[slc["tau_applied"]] = d.ctrl[self.act] if self.k else 0.0
        if self.spec.privileged:
            obs[slc["q_true"]] = self.q_true
            obs[slc["dq_true"]] = self.dq_true
        return obs

    def advance(self, tau_cmd: np.ndarray, diag: np.ndarray | None = None) -> None:
        """Queue the tick's command (clipped to the motors) and step MuJoCo to the next tick,
        judging every step; the last call also samples the final state."""
        i = self.k // self.D
        tau_app = clip_and_count(self.stats, tau_cmd, self.lim)
        st = self.stats
        for m in range(self.na):
            a = abs(tau_app[m])
            if a > st[m]:
                st[m] = a
        st[7] += 1.0
        R = self.ring.shape[0]
        self.ring[i % R] = tau_app
        self.tick_cmd[i] = tau_cmd
        if diag is not None and diag.size:
            self.tick_diag[i] = diag
        warn = self.data.warning.number
        jargs = (self.sadr6[2], self.sadr6[5], self.p_to, self.p_from)
        mp, mwin, mst = self.mon.params, self.mon.win, self.mon.state
        ai = self.active_index
        active = bool(ai is not None and diag is not None and diag[ai] == diag[ai]
                      and diag[ai] != 0.0)  # fmt: skip
        stop = min((i + 1) * self.D, self.n_steps + 1)
        # mjcb_control and MuJoCo's warning hook are process-global: a run of another thread
        # (simulate.run_mujoco holds the lock for its whole run) never steps during ours
        with _RUN_LOCK:
            previous = mujoco.get_mju_user_warning()
            mujoco.set_mju_user_warning(self.warnings.append)
            mujoco.set_mjcb_control(None)
            try:
                self._steps(stop, R, jargs, mp, mwin, mst, active, warn)
            finally:
                mujoco.set_mju_user_warning(previous)

    def _steps(self, stop, R, jargs, mp, mwin, mst, active, warn) -> None:
        model, data = self.model, self.data
        qpos, qvel, ctrl, sens = data.qpos, data.qvel, data.ctrl, data.sensordata
        k = self.k
        while k < stop:
            last = k == self.n_steps
            ctrl[self.act] = self.ring[applied_tick(k, self.L, self.D) % R]
            if k % self.every == 0 or last:
                split = self.integrate is not None and not last
                if split:
                    mujoco.mj_checkPos(model, data)
                    mujoco.mj_checkVel(model, data)
                mujoco.mj_forward(model, data)
                ts = time.perf_counter()
                j = self.samples.record()
                self.sample_f0[j] = judge_force(sens, *jargs)
                if self.grasp is not None:  # this state's grasp, judged and sampled
                    self.grasp.judge(data.time, data)
                    self.grasp.record()
                if last and abs(self.sample_f0[j]) > self.f_peak:  # the final state's too
                    self.f_peak = abs(self.sample_f0[j])
                self.sample_s += time.perf_counter() - ts
                if last:
                    k += 1
                    break
                if split:
                    mujoco.mj_checkAcc(model, data)
                    self.integrate(model, data)
                else:
                    mujoco.mj_step(model, data)
            else:
                mujoco.mj_step(model, data)
            k += 1
            # the step's own forward pass left the sensors of the state it started from
            f = abs(judge_force(sens, *jargs))
            if f > self.f_peak and math.isfinite(f):
                self.f_peak = f
            if self.grasp is not None and self.grasp.judge(data.time - model.opt.timestep,
                                                           data):  # fmt: skip
                self.error = self.grasp.error
                break
            code = step_verdict(data.time, qpos, qvel, warn, self.qadr_arr, WORKSPACE_LIMIT_M,
                                mp, mwin, mst, active)  # fmt: skip
            if code != CHECK_OK and code != CHECK_ASC:
                self.error = _health_error(code, data, self.warnings, warn)
                break
        self.k = k

    def result(self, name: str, diagnostics: tuple[str, ...]) -> RunResult:
        """The run's RunResult (see :func:`run_contract`)."""
        self.stats[6] = self.f_peak
        n = self.samples.n
        result = _result(self.scenario, self.spec, name, diagnostics, self.samples,
                         self.sample_f0[:n], self.tick_cmd, self.tick_diag, self.D,
                         self.error, self.stats, self.mon)  # fmt: skip
        if self.grasp is not None:
            add_grasp(result, self.grasp, n)
        return result


def clock_ring(D: int, L: int) -> int:
    """Slots of the command ring (controller/realtime/clock.py)."""
    return L // D + 2


def _result(scenario, spec, name, diagnostics, samples: SampleBuffer, f0, tick_cmd, tick_diag,
            D, error, stats, mon: Monitor) -> RunResult:  # fmt: skip
    n = samples.n
    t = samples.t[:n].copy()
    lam = samples.wrist_lambda()
    weld = samples.weld_violation()
    ticks = np.minimum((np.round(t / scenario.sim.timestep).astype(np.int64)) // D,
                       len(tick_cmd) - 1)  # fmt: skip
    joints = spec.actuated
    extra = {f"mj_{name}": lam[:, i] for i, name in enumerate(LAMBDA_NAMES)}
    extra["weld_pos_m"], extra["weld_rot_rad"] = weld[:, 0], weld[:, 1]
    for m, j in enumerate(joints):
        extra[f"tau_cmd_{j}"] = tick_cmd[ticks, m]
    for m, dn in enumerate(diagnostics):
        extra[f"diag_{dn}"] = tick_diag[ticks, m]
    active = np.zeros(n, dtype=bool)
    if "active" in diagnostics:
        col = extra["diag_active"]
        active = np.isfinite(col) & (col != 0.0)
    peaks = call_peaks(stats, joints)
    peaks["controller_ticks"] = peaks.pop("law_calls")
    peaks.update(mon.peaks())
    peaks.update(mon.summary())
    summary = {
        "controller": name,
        # the summary's "method": the baseline's name, else "controller" (not control.method)
        "method": scenario.control.method if scenario.control.controller is None
        else "controller",
        "controller_diagnostics": list(diagnostics),
        "simulator": f"mujoco {mujoco.__version__}",
        "timestep_s": float(scenario.sim.timestep),
        "integrator": scenario.sim.integrator,
        "control_period_s": spec.period_s,
        "wrist_force_max_rel_error": None,
    }
    return RunResult(
        scenario=scenario,
        t=t,
        q=samples.q[:n].copy(),
        dq=samples.dq[:n].copy(),
        tau=samples.ctrl[:n].copy(),
        lam=lam,
        F0_raw=f0.copy(),
        F0=f0.copy(),
        in_window=active,
        alpha_hat=np.zeros((n, 3)),
        windows=[],
        t_asc=_planned_asc(scenario, joints),
        completed=error is None,
        error=error,
        extra=extra,
        extra_summary=summary,
        joints=tuple(joints),
        peaks=peaks,
    )


def _planned_asc(scenario: Scenario, joints) -> list[float]:
    """The ASC crossings of the actuated set on the planned motion, s ([] for a redundant
    set)."""
    S = ActuationSet(tuple(joints))
    if S.redundant:
        return []
    from controller.planner import planned_asc_times

    try:
        return [float(x) for x in planned_asc_times(scenario, (S,))[S.name]]
    except TestbedError:
        return []

