"""One closed-loop MuJoCo run: the analytic law injects torques through a control callback.

The callback (``mujoco.set_mjcb_control``, installed after the model is compiled and removed
afterwards; process-global, so one run at a time per process) reads only MuJoCo's joint state
θR, θ̇R and the time, evaluates the law (PD on the planned motion, the paper's method in the
neighbourhood) and writes data.ctrl. With RK4 it runs four times per step, at each stage's
state. Nothing of the analytic planner's integration enters the run: the law knows only the
planned motion. The law of every method is the compiled kernel of controller/compiled/fast.py,
installed as a native C callback (controller/compiled/native.py, experiments/sim/
native_control.py) or called from a Python callback; with fast=False, with ``source``, for a
subclass of a law, or without numba, the Python law.

One setup (:class:`_Run`: the model, the law and its kernel, the motors, the monitor, the
samples, and the parts of a step every mode takes) and one short driver per mode: the
compiled loop of experiments/sim/native_loop.py (the default wherever the native callback
runs, on either grasp: the whole run in one numba function calling MuJoCo's C functions, the
GIL released, equal bit for bit to :func:`_drive_native`; ``native_loop=False`` for the
latter), :func:`_drive_native` (the kernel, or the kernel on its clock, as the native C
callback, in a Python loop),
:func:`_drive_callback` (a Python callback calling the kernel or the Python law) and
:func:`_drive_clock` (a controller on a clock in Python, ctrl set before each step; no
callback). Each holds ``_RUN_LOCK`` (experiments.sim.model.RUN_LOCK) while its callback is
installed (:meth:`_Run.installed`).

A step is mj_step split into its parts (mj_checkPos, mj_checkVel, mj_forward, mj_checkAcc and
the integrator: bit for bit mj_step, tests/test_mujoco_runs.py), so that a sample is taken
right after the step's own mj_forward, with no extra forward: the law's output, MuJoCo's wrist
forces (force/torque sensors at B and D) and the weld violation belong to the same state, the
one the step starts from. (Integrators without a split, e.g. "discrete", take mj_step and an
extra mj_forward per sample.)

The verdict is decided at every step (controller.verdict): after each step the state goes
through the compiled per-step monitor (ASC crossings of the law's set, the peaks of the path
deviation and of the weld violation) and the health check; every law call adds its torques
and F0 to the per-call peaks. A crossing outside every neighbourhood ends the run there.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import replace

import mujoco
import numpy as np

from controller.compiled.fast import (
    BUF_ACTIVE,
    BUF_AHAT,
    BUF_F0,
    BUF_F0R,
    BUF_IN,
    BUF_LAM,
    BUF_OUT,
    BUF_TAU,
    CHECK_OK,
    N_TAU_MAX,
    STATUS_OK,
    FastLaw,
    compile_seconds,
    control_kernel,
)
from controller.compiled.monitor import CHECK_ASC, step_verdict
from controller.compiled.monitor import warm_up as monitor_warm_up
from controller.compiled.native import CTX_STATUS, callback_pointer
from controller.errors import TestbedError
from controller.law import ASCLaw, LawOutput
from controller.methods import make_law
from controller.params import Scenario
from controller.planner import active_asc_times
from controller.realtime.clock import Clock, motor_limits
from controller.realtime.discrete import DiscreteController
from controller.result import LAMBDA_NAMES, RunResult
from controller.verdict import (
    CALL_SIZE,
    Monitor,
    call_peaks,
    clip_and_count,
    uncovered_error,
    update_call_peaks,
)
from experiments.sim.gripper import GraspMonitor, add_grasp
from experiments.sim.model import QPOS_NAMES, RUN_LOCK, build_model, start_state
from experiments.sim.native_control import native_context
from experiments.sim.sampling import SampleBuffer
from experiments.sim.stops import IN_KERNEL_BUFFER as _IN_KERNEL_BUFFER
from experiments.sim.stops import (
    WORKSPACE_LIMIT_M,  # noqa: F401  (re-exported)
    _health_error,
    _native_outcome,
    _progress,
    _stopped,
)

__all__ = ["run_mujoco", "TorqueSource"]

TorqueSource = Callable[[float, np.ndarray, np.ndarray], LawOutput]
"""(t, θR, θ̇R) → LawOutput; the law's evaluate, or an open-loop replacement in tests."""

STARTUP_S = 0.01
"""Samples before this time are left out of wrist_force_max_rel_error (soft-weld start-up)."""

_RUN_LOCK = RUN_LOCK
"""Held while a run's control callback is installed: runs in threads of one process (e.g. a
Dask worker with several threads) take turns instead of sharing the global callback
(experiments.sim.model.RUN_LOCK)."""




def _integrator(model: mujoco.MjModel):
    """The integrator step that follows mj_forward inside mj_step, or None (no split); for
    every MuJoCo runner (experiments.sim.contract_run)."""
    kind = mujoco.mjtIntegrator(model.opt.integrator)
    if kind == mujoco.mjtIntegrator.mjINT_RK4:
        return lambda m, d: mujoco.mj_RungeKutta(m, d, 4)
    if kind == mujoco.mjtIntegrator.mjINT_EULER:
        return mujoco.mj_Euler
    if kind in (mujoco.mjtIntegrator.mjINT_IMPLICIT, mujoco.mjtIntegrator.mjINT_IMPLICITFAST):
        return mujoco.mj_implicit
    return None


def run_mujoco(
    scenario: Scenario,
    law: ASCLaw | None = None,
    record_dt: float = 0.001,
    t_end: float | None = None,
    source: TorqueSource | None = None,
    progress: bool = False,
    fast: bool = True,
    timing: dict[str, float] | None = None,
    native: bool = True,
    native_loop: bool = True,
) -> RunResult:
    """Simulate the scenario in MuJoCo with the law in the loop.

    Args:
        scenario: resolved scenario (model, timestep, integrator and weld settings from it).
        law: the law (default make_law(scenario), the scenario's control.method); MuJoCo
            gets motors on law.S (for method "switch" the union of its candidate sets).
        record_dt: sampling interval of the results, s (a multiple of the timestep). The
            verdict and the peaks do not depend on it (every step is monitored).
        t_end: stop time, s (default the trajectory's duration).
        source: replaces law.evaluate as the torque source (e.g. open-loop torques).
        progress: print a progress line on stderr.
        fast: evaluate the law in the callback through the compiled kernel of
            :mod:`controller.compiled.fast` (every method and set; ``source``, a subclass of a
            law and a missing numba use the Python ``law.evaluate``). False: always the
            Python law.
        native: with the kernel, install it as a native C callback (controller/compiled/native.py,
            no Python per RK4 stage) where available; False: a Python callback that calls
            the kernel (same results).
        native_loop: with the native callback, drive the whole run in one compiled loop
            (experiments/sim/native_loop.py: no Python per step, the GIL released, runs on
            threads at once) where it applies (the native callback, either grasp); False:
            the Python loop around the native callback (same results, bit for bit).
        timing: if given, filled with wall_s (the stepping loop), sample_s (recording samples:
            copies of the state, sensors, law output), result_s (building the RunResult) and
            steps, and native_loop (1.0: the compiled loop drove the run).

    Returns:
        RunResult from MuJoCo's state, with extra columns mj_lam_*, weld_pos_m, weld_rot_rad
        and summary keys max_weld_violation_m/_rad, wrist_force_max_rel_error; its peaks
        and crossings from every step.
    """
    run = _Run(scenario, law, record_dt, t_end, source, progress, fast, native)
    if run.nctx is not None and native_loop and _loop_module().applies(run):
        _loop_module().drive_loop(run)
    elif run.nctx is not None:
        _drive_native(run)
    elif run.discrete is not None:
        _drive_clock(run)
    else:
        _drive_callback(run)
    return run.finish(timing)


def _loop_module():
    """experiments.sim.native_loop (imported late: it imports the C controllers' loop, which
    imports this module)."""
    from experiments.sim import native_loop

    return native_loop


class _Run:
    """The setup shared by the three drivers (run_mujoco's arguments, module text): the model
    and its state, the law and its kernel, the motors, the monitor, the samples; and the
    parts of a step every driver takes (:meth:`sample`, :meth:`verdict`)."""

    def __init__(self, scenario: Scenario, law: ASCLaw | None, record_dt: float,
                 t_end: float | None, source: TorqueSource | None, progress: bool, fast: bool,
                 native: bool):  # fmt: skip
        self.scenario = scenario
        self.law = law = make_law(scenario) if law is None else law
        law.reset()
        self.evaluate = law.evaluate if source is None else source
        self.model = model = build_model(
            replace(scenario, control=replace(scenario.control, actuated=law.S.joints)))
        self.data = data = mujoco.MjData(model)
        self.dt = dt = model.opt.timestep
        self.T = scenario.trajectory.duration if t_end is None else t_end
        self.n_steps = n_steps = int(round(self.T / dt))
        self.every = every = max(1, int(round(record_dt / dt)))
        self.progress = progress
        self.qadr = qadr = [int(model.joint(n).qposadr[0]) for n in QPOS_NAMES]
        self.vadr = vadr = [int(model.joint(n).dofadr[0]) for n in QPOS_NAMES]
        self.qadr_arr = np.array(qadr, dtype=np.int64)
        self.act = act = [model.actuator(j).id for j in law.S.joints]
        self.lim = lim = motor_limits(scenario, law.S.joints)  # the motors' |τ| limits, inf: none
        # the methods of controller/methods (subclasses) change the plan or the set: Python path
        self.fl = fl = FastLaw(law) if fast and source is None else None
        compile_seconds()  # compile or load the kernels once per process, outside the timing
        monitor_warm_up()
        self.use_fast = use_fast = fl is not None and fl.supported
        # fast path: views into MjData (stable for its lifetime), no allocation per call
        self.qpos, self.qvel, self.ctrl = data.qpos, data.qvel, data.ctrl
        self.idx = idx = np.array([*qadr[3:6], *vadr[3:6], *act], dtype=np.int64)
        self.buf = fl.buf if use_fast else None
        self.stats = stats = np.zeros(CALL_SIZE)  # peaks of |tau|, |F0| over every law call
        self.warn = data.warning.number
        self.discrete = discrete = None
        if not Clock.of(scenario, dt).continuous:  # a controller on a clock: a zero-order hold
            if source is not None:
                raise ValueError("run_mujoco: source= needs a continuous controller (rate_hz = 0)")
            self.discrete = discrete = DiscreteController(law, scenario, law.S.joints, n_steps,
                                                          dt, stats, fl if use_fast else None)
        self.lim3 = lim3 = np.full(N_TAU_MAX, np.inf)  # the kernel's torque slots
        lim3[: min(len(lim), N_TAU_MAX)] = lim[:N_TAU_MAX]
        self.nctx = None
        if use_fast and native:  # the law, or the law on its clock, as a native C callback
            self.nctx = native_context(fl, data, idx, stats, lim3, discrete, model)
        self.mon = Monitor(scenario.plant_system, scenario.trajectory, law.monitored, law.windows)
        self.state_window = bool(getattr(law, "state_window", False))
        self.integrate = _integrator(model)

        self.grasp = None  # the frictional grasp's judge (experiments/sim/gripper.py)
        # the shared side of the run lock: the frictional grasp's setup forwards MuJoCo (the
        # fingers settled, 61 passes), which calls mjcb_control: no other thread's Python
        # callback (it holds the exclusive side) may be installed meanwhile (a review found
        # one driven with this run's mjData); the native callback ignores an unknown mjData
        with _RUN_LOCK.shared():
            start_state(model, data, scenario)  # the plant's own configuration at the plan
            if scenario.grasp.model == "friction":
                mujoco.mj_forward(model, data)
                self.grasp = GraspMonitor(model, scenario, n_steps // every + 2)
                self.grasp.start(data)

        self.state: dict[str, object] = {"out": None, "error": None}
        self.sampling = False  # a sample's forward (the Python callback keeps its output)
        self.samples = SampleBuffer(model, data, n_steps // every + 2, qadr, vadr, BUF_OUT, act)
        self.rec_out: list[LawOutput | None] = []  # None: the sample's row of samples.law
        self.error: str | None = None
        self.sample_s = 0.0

    @contextmanager
    def installed(self, callback):
        """The run's control callback (a Python function, the native pointer or None: the
        clock in Python sets ctrl before each step) installed, and MuJoCo's warnings
        collected into the run's error message instead of stdout, while holding _RUN_LOCK
        (both are process-global); the initial state monitored. Times the stepping loop."""
        self.wall0 = time.perf_counter()
        _RUN_LOCK.acquire()  # mjcb_control (and the native slot) are process-global
        warnings_seen: list[str] = []
        previous_warning = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(warnings_seen.append)
        self.state["warnings"] = warnings_seen
        try:
            if self.nctx is not None:
                self.nctx.activate(int(self.data._address))
            mujoco.set_mjcb_control(callback)
            mon = self.mon
            mon.step(self.data.time, self.qpos, self.qadr_arr)  # the initial state
            self.mp, self.mwin, self.mst = mon.params, mon.win, mon.state
            yield
        finally:
            mujoco.set_mjcb_control(None)
            mujoco.set_mju_user_warning(previous_warning)
            if self.nctx is not None:
                self.nctx.deactivate()
            _RUN_LOCK.release()
        self.wall1 = time.perf_counter()

    def active(self) -> bool:
        """The state window's flag now (time windows are the monitor's own)."""
        if not self.state_window:
            return False
        if self.discrete is not None:
            return self.discrete.active
        return bool(self.buf[BUF_ACTIVE] != 0.0) if self.use_fast else bool(self.law._active)

    def sample(self, k: int) -> bool:
        """Step k as a sample, taken right after the step's own forward (then the rest of the
        step, unless k is the last); True: the run ends here (the last sample, or a law
        error, in self.error)."""
        model, data = self.model, self.data
        last = k == self.n_steps
        split = self.integrate is not None and not last
        if split:
            mujoco.mj_checkPos(model, data)
            mujoco.mj_checkVel(model, data)
        self.sampling = True
        mujoco.mj_forward(model, data)
        self.sampling = False
        ts = time.perf_counter()
        if self.grasp is not None:  # this state's grasp, judged and sampled
            self.grasp.judge(data.time, data)
            self.grasp.record()
        if self.nctx is not None:
            _native_outcome(self.nctx, self.fl, self.state)
        if self.state["error"] is not None:
            self.error = str(self.state["error"])
            return True
        samples, out = self.samples, self.state["out"]
        if self.discrete is not None:
            if self.discrete.fl is not None:
                samples.record(self.buf[:BUF_OUT])
                self.rec_out.append(None)
            else:
                samples.record()
                self.rec_out.append(self.discrete.out)
        elif out is _IN_KERNEL_BUFFER:
            samples.record(self.buf[:BUF_OUT])
            self.rec_out.append(None)
        else:
            samples.record()
            self.rec_out.append(out)
        if self.progress and (k // self.every) % 500 == 0:
            _progress(data.time, self.T, self.wall0)
        self.sample_s += time.perf_counter() - ts
        if last:
            return True
        if split:
            mujoco.mj_checkAcc(model, data)
            self.integrate(model, data)
        else:
            mujoco.mj_step(model, data)
        return False

    def verdict(self) -> bool:
        """The step's health check and ASC verdict (controller.verdict); True: the run ends
        here (self.error)."""
        data = self.data
        # the grasp of the state the step started from (the sensors of the step's forward)
        if self.grasp is not None and self.grasp.judge(data.time - self.dt, data):
            self.error = self.grasp.error
            return True
        code = step_verdict(data.time, self.qpos, self.qvel, self.warn, self.qadr_arr,
                            WORKSPACE_LIMIT_M, self.mp, self.mwin, self.mst, self.active())
        if code == CHECK_OK:
            return False
        if code != CHECK_ASC:
            self.error = _health_error(code, data, self.state.get("warnings"), self.warn)
            return True
        if self.law.asc_verdict:
            stats = self.stats
            peak = float(np.max(stats[: len(self.act)])) if stats[7] else None
            self.error = (f"{uncovered_error(self.law, self.mon.uncovered_t, peak)} (MuJoCo run "
                          f"stopped at t = {data.time:.4f} s)")  # fmt: skip
            return True
        return False

    def finish(self, timing: dict[str, float] | None) -> RunResult:
        """The RunResult of the samples (and the timing)."""
        data, fl, discrete, samples = self.data, self.fl, self.discrete, self.samples
        if self.progress:
            _progress(data.time, self.T, self.wall0, end=True)
        if self.use_fast and (discrete is None or discrete.fl is not None):
            fl.sync()  # the kernel's state (a switching law's events) into the Python law
        n = samples.n
        rec_out = self.rec_out
        law_rows = None
        if self.use_fast and all(o is None for o in rec_out):  # every sample a kernel row
            law_rows = samples.law[:n]
            rec_out = _LazyOutputs(fl, law_rows)
        else:
            rec_out = [
                fl.row_output(samples.law[k]) if o is None else o for k, o in enumerate(rec_out)
            ]
        result = _result(
            self.scenario, self.law, samples.t[:n], samples.q[:n], samples.dq[:n], rec_out,
            samples.wrist_lambda(), samples.weld_violation(), self.error,
            _peaks(self.stats, self.law, self.mon), samples.ctrl[:n], law_rows,
        )
        if self.grasp is not None:
            add_grasp(result, self.grasp, n)
        if timing is not None:
            timing.update(
                wall_s=self.wall1 - self.wall0,
                sample_s=self.sample_s,
                result_s=time.perf_counter() - self.wall1,
                steps=float(round(data.time / self.dt)),
                native_loop=1.0 if getattr(self, "loop_used", False) else 0.0,
            )
        return result


def _drive_callback(run: _Run) -> None:
    """Mode "Python callback": the continuous law (its compiled kernel, else the Python law
    or ``source``) in a Python control callback, at every integrator stage."""
    state, stats, lim, act = run.state, run.stats, run.lim, run.act
    qadr3, vadr3 = run.qadr[3:6], run.vadr[3:6]
    fl, evaluate, use_fast = run.fl, run.evaluate, run.use_fast
    qpos, qvel, ctrl, idx, lim3 = run.qpos, run.qvel, run.ctrl, run.idx, run.lim3
    kernel = control_kernel
    params, wins, buf = (fl.params, fl.windows, fl.buf) if use_fast else (None, None, None)

    def callback(m: mujoco.MjModel, d: mujoco.MjData) -> None:
        if state["error"] is not None:
            d.ctrl[:] = 0.0
            return
        if use_fast:
            status = kernel(d.time, qpos, qvel, params, wins, idx, ctrl, buf, stats, lim3)
            if status == STATUS_OK:
                if run.sampling:  # the kernel's buffer holds the complete LawOutput
                    state["out"] = _IN_KERNEL_BUFFER
                return
        try:
            thR, dthR = d.qpos[qadr3], d.qvel[vadr3]
            if use_fast:  # raises evaluate's KinematicsError, or the general solve
                out = fl.fallback(status, d.time, thR, dthR)
            else:
                out = evaluate(d.time, thR, dthR)
        except TestbedError as exc:
            state["error"] = f"{exc}"
            d.ctrl[:] = 0.0
            return
        tau = clip_and_count(stats, out.tau, lim)
        d.ctrl[act] = tau
        update_call_peaks(stats, tau, out.F0)
        state["out"] = out if np.array_equal(tau, out.tau) else replace(out, tau=tau)

    model, data, n, every = run.model, run.data, run.n_steps, run.every
    step = mujoco.mj_step
    with run.installed(callback):
        for k in range(n + 1):
            if k % every == 0 or k == n:
                if run.sample(k):
                    break
            else:
                step(model, data)
            if state["error"] is not None:
                run.error = _stopped(data, state)
                break
            if run.verdict():
                break


def _drive_native(run: _Run) -> None:
    """Mode "native": the compiled law, or the law on its clock, as MuJoCo's native C control
    callback (controller/compiled/native.py); Python only between steps, to take the samples,
    the verdict and the Python law's error for a failed kernel call."""
    nctx, state, fl = run.nctx, run.state, run.fl
    nstatus = nctx.ctx[CTX_STATUS:CTX_STATUS + 1]
    clocked = run.discrete is not None
    model, data, n, every = run.model, run.data, run.n_steps, run.every
    step = mujoco.mj_step
    with run.installed(callback_pointer()):
        for k in range(n + 1):
            if k % every == 0 or k == n:
                if run.sample(k):
                    break
            else:
                step(model, data)
            if nstatus[0]:
                _native_outcome(nctx, fl, state)
            if state["error"] is not None:
                # a controller on a clock stops at its tick (reported after the step)
                t_stop = nctx.failure()[1] if clocked and nctx.status else data.time
                run.error = _stopped(data, state, t_stop)
                break
            if run.verdict():
                break


def _drive_clock(run: _Run) -> None:
    """Mode "clock in Python": no control callback; before each step the controller on its
    clock (controller/realtime/discrete.py) sets ctrl, held over the step's stages."""
    discrete, state = run.discrete, run.state
    qpos, qvel, ctrl, idx = run.qpos, run.qvel, run.ctrl, run.idx
    model, data, n, every = run.model, run.data, run.n_steps, run.every
    step = mujoco.mj_step
    with run.installed(None):
        for k in range(n + 1):
            try:
                discrete.step(k, data.time, qpos, qvel, idx, ctrl)
            except TestbedError as exc:  # stops at its tick (the time before the step)
                state["error"] = f"{exc}"
                run.error = _stopped(data, state)
                break
            if k % every == 0 or k == n:
                if run.sample(k):
                    break
            else:
                step(model, data)
            if run.verdict():
                break


def _peaks(stats: np.ndarray, law: ASCLaw, mon: Monitor) -> dict[str, object]:
    """The summary's peaks and crossings from every law call and every step."""
    out = call_peaks(stats, law.S.joints)
    out.update(mon.peaks())
    out.update(mon.summary())
    return out


class _LazyOutputs:
    """The LawOutputs of kernel rows, built only if a law's extra_columns asks for them."""

    def __init__(self, fl: FastLaw, rows: np.ndarray):
        self.fl, self.rows = fl, rows

    def __len__(self) -> int:
        return len(self.rows)

    def __iter__(self):
        return (self.fl.row_output(r) for r in self.rows)


def _law_columns(rec_out, law_rows, n: int, nS: int) -> dict[str, np.ndarray]:
    """lam, F0_raw, F0, in_window, alpha_hat and the law's τ of the samples: slices of the
    kernel rows (one copy each), else gathered from the LawOutputs."""
    if law_rows is not None:
        r = law_rows
        return {"lam": r[:, BUF_LAM:BUF_LAM + 6].copy(), "F0_raw": r[:, BUF_F0R].copy(),
                "F0": r[:, BUF_F0].copy(), "in_window": r[:, BUF_IN] != 0.0,
                "alpha_hat": r[:, BUF_AHAT:BUF_AHAT + 3].copy(),
                "tau": r[:, BUF_TAU:BUF_TAU + nS].copy()}  # fmt: skip
    return {"lam": np.array([o.lam for o in rec_out]).reshape(n, 6),
            "F0_raw": np.array([o.F0_raw for o in rec_out]),
            "F0": np.array([o.F0 for o in rec_out]),
            "in_window": np.array([o.in_window for o in rec_out], dtype=bool),
            "alpha_hat": np.array([o.alpha_hat for o in rec_out]).reshape(n, 3),
            "tau": np.array([o.tau for o in rec_out]).reshape(n, nS)}  # fmt: skip


def _defined_by(cls: type, name: str) -> type:
    return next(c for c in cls.__mro__ if name in vars(c))


def _extra_columns(law, rec_out, law_rows) -> dict[str, np.ndarray]:
    """The law's extra columns of the samples: off the kernel rows at once where every
    sample is one and the class that defines kernel_columns also defines extra_columns and
    kernel_output (what the columns are made of), else from the LawOutputs (for a switch run
    of 1,400 samples 0.2 ms against 15 ms)."""
    cls = type(law)
    if cls.extra_columns is ASCLaw.extra_columns:
        return {}
    owner = _defined_by(cls, "kernel_columns")
    if law_rows is not None and all(_defined_by(cls, m) is owner
                                    for m in ("extra_columns", "kernel_output")):  # fmt: skip
        cols = law.kernel_columns(law_rows)
        if cols is not None:
            return cols
    return law.extra_columns(list(rec_out))


def _result(
    scenario, law, rec_t, rec_q, rec_dq, rec_out, rec_mj, rec_weld, error, peaks,
    rec_ctrl=None, law_rows=None,
) -> RunResult:
    n = len(rec_t)
    nS = len(law.S.joints)
    t = np.array(rec_t)
    cols = _law_columns(rec_out, law_rows, n, nS)
    lam = cols["lam"]
    mj = np.array(rec_mj).reshape(n, 6)
    weld = np.array(rec_weld).reshape(n, 2)
    in_win = cols["in_window"]
    # the applied torques: MuJoCo's controls at the sample (the law's clipped command, or the
    # held and delayed command of a controller on a clock)
    tau = (cols["tau"] if rec_ctrl is None
           else np.array(rec_ctrl, dtype=float).reshape(n, nS))  # fmt: skip
    t_asc = active_asc_times(scenario, law)
    extra = {f"mj_{name}": mj[:, i] for i, name in enumerate(LAMBDA_NAMES)}
    extra["weld_pos_m"] = weld[:, 0]
    extra["weld_rot_rad"] = weld[:, 1]
    # outside the neighbourhood, after the start-up transient of the soft welds (the first
    # forward pass at t = 0 differs by ~1e-3 relative; from 10 ms on by ~1e-6)
    win = np.asarray(law.windows, dtype=float).reshape(-1, 2)
    in_any = ((t[:, None] >= win[:, 0]) & (t[:, None] <= win[:, 1])).any(axis=1)
    away = ~in_win & (t >= STARTUP_S) & ~in_any
    # relative to the sample's largest component, floored at 1 % of the run's peak wrist
    # force: where the forces pass near zero (e.g. g = 0) a pure per-sample ratio would
    # divide MuJoCo's ~1e-6 N soft-weld noise by ~1e-7 N and report 15
    mag = np.abs(lam).max(axis=1)
    floor = 0.01 * float(mag[away].max()) if away.any() else 0.0
    rel = np.abs(mj - lam).max(axis=1) / np.maximum(mag, max(floor, 1e-12))
    extra_summary = {
        "wrist_force_max_rel_error": float(rel[away].max()) if away.any() else None,
        "wrist_force_max_abs_error_N": float(np.abs(mj - lam)[away].max()) if away.any() else None,
        "wrist_force_rel_error_t0": float(rel[0]) if n else None,
        "simulator": f"mujoco {mujoco.__version__}",
        "timestep_s": float(scenario.sim.timestep),
        "integrator": scenario.sim.integrator,
    }
    return RunResult(
        scenario=scenario,
        t=t,
        q=np.array(rec_q).reshape(n, 9),
        dq=np.array(rec_dq).reshape(n, 9),
        tau=tau,
        lam=lam,
        F0_raw=cols["F0_raw"],
        F0=cols["F0"],
        in_window=in_win,
        alpha_hat=cols["alpha_hat"],
        windows=law.windows,
        t_asc=t_asc,
        completed=error is None,
        error=error,
        extra={**extra, **_extra_columns(law, rec_out, law_rows)},
        extra_summary={**extra_summary, **law.extra_summary()},
        joints=law.S.joints,
        peaks=peaks,
    )
