"""A built-in method's whole MuJoCo run in one compiled loop: no Python per step.

:func:`drive_loop` is run_mujoco's driver for the compiled law of every built-in method
(controller/compiled/fast.py), on the weld grasp and on the frictional one, both for the law at
every integrator stage
(control.rate_hz = 0) and for the law on a controller clock (zero-order hold, delay,
sensors: controller/realtime/discrete.py). It runs the same calls, in the same order, as
:func:`experiments.sim.simulate._drive_native` (the Python loop around MuJoCo with the native
control callback), but as one numba function (nogil) that calls MuJoCo's C functions by
address, as experiments/plugins/c_native.py does for C controllers:

* per step ``mj_step``; at a sample step ``mj_checkPos``, ``mj_checkVel``, ``mj_forward``,
  the copy of the recorded columns (experiments.sim.sampling.copy_sample, with the kernel's
  output row), ``mj_checkAcc`` and the integrator (``mj_RungeKutta(m, d, 4)`` for RK4);
* the law through MuJoCo's own ``mjcb_control``: the native callback of
  controller/compiled/native.py, which finds this run's context by its mjData;
* after each step the kernel's status, the frictional grasp's judge of the state the step
  started from (experiments.sim.gripper.grasp_judge: slip, margin, a drop stops the run) and
  the per-step verdict (controller.compiled.monitor.step_verdict: the health check, then the
  ASC monitor); at a sample the grasp judged and recorded after the sample's forward.

So the RunResult equals _drive_native's bit for bit (tests/test_native_loop.py compares
every column and the summary). The loop returns to Python every :data:`CHUNK_STEPS` steps
(the progress line, Ctrl-C) and on any stop; the messages of a stop (the Python law's
exception for a failed kernel call, MuJoCo's warning, leaving the workspace, an uncovered
crossing) are written in Python by the same functions as the Python drivers'.

Threads: the loop holds the GIL only between chunks, and MuJoCo's process-global hooks are
shared rather than owned: the run lock (experiments.sim.model.RUN_LOCK) is held on its
shared side, the control callback is the one native callback for every run, and the warning
hook files each warning under the thread that raised it (MuJoCo calls it in that thread).
Several runs so step at once in one process; the Python drivers (a Python law, a Python
callback, C controllers) hold the lock's exclusive side and wait.
"""

from __future__ import annotations

import ctypes
import threading
import time

import mujoco
import numpy as np

from controller.compiled.fast import AVAILABLE, BUF_ACTIVE, BUF_OUT, CHECK_OK, _jit
from controller.compiled.monitor import CHECK_ASC, step_verdict
from controller.compiled.native import CTX_STATUS, callback_pointer
from controller.verdict import uncovered_error
from experiments.sim.mj_c import INTEG_NONE, INTEG_RK4
from experiments.sim.model import RUN_LOCK
from experiments.sim.sampling import copy_sample

__all__ = ["available", "drive_loop", "CHUNK_STEPS", "RunInterrupted", "interrupt_runs"]

CHUNK_STEPS = 8000
"""Steps per call of the compiled loop (2 s of simulated time at 0.25 ms)."""

# integer state of the loop (int64 array ic)
IC_K, IC_NSTEPS, IC_EVERY, IC_INTEG, IC_NSAMP, IC_CODE, IC_SW, IC_ASCV = range(8)
IC_GRASP, IC_GN, IC_GDROP = range(8, 11)
"""The frictional grasp: judged (1) or not (0, the weld); the judge's samples recorded; the
judge's last return (1: a gripper has dropped the object)."""
IC_SIZE = 11
# addresses (int64 array fa), as experiments/plugins/c_native.py's
FA_M, FA_D, FA_CHECKPOS, FA_CHECKVEL, FA_FORWARD, FA_CHECKACC, FA_MJSTEP, FA_INTEGRATE = range(8)
FA_SIZE = 8
# integrators (ic[IC_INTEG]): experiments.sim.mj_c's INTEG_*

# what the loop returns
ST_CHUNK, ST_DONE, ST_LAW_SAMPLE, ST_LAW_STEP, ST_PLANT, ST_ASC, ST_DROP = range(7)

if AVAILABLE:
    from experiments.sim.mj_c import call_md as _call_md
    from experiments.sim.mj_c import call_mdi as _call_mdi

    _copy_sample = _jit(copy_sample)
    from experiments.sim.gripper import grasp_judge as _grasp_judge

_stop = threading.Event()


class RunInterrupted(BaseException):  # noqa: N818 - like KeyboardInterrupt, not an error
    """Raised in a run's thread between two chunks after :func:`interrupt_runs` (a study on
    threads that was interrupted stops its runs in flight without waiting for their end)."""


def interrupt_runs(on: bool = True) -> None:
    """Stop (on) the compiled loops of this process at their next chunk, or allow them again."""
    if on:
        _stop.set()
    else:
        _stop.clear()


_running = 0
"""Compiled loops running in this process (the last one out clears MuJoCo's hooks)."""
_count_lock = threading.Lock()
_loop = None
_warnings: dict[int, list[str]] = {}
"""MuJoCo's warnings of the running loops, by thread id."""


def _warning_hook(msg: str) -> None:
    """MuJoCo's warning hook while compiled loops run: the warning goes to the list of the
    thread that raised it (MuJoCo calls the hook in that thread); elsewhere printed, as
    MuJoCo's default."""
    seen = _warnings.get(threading.get_ident())
    if seen is not None:
        seen.append(msg)
    else:  # pragma: no cover - a warning of a thread outside every loop
        print(f"WARNING: {msg}")


def _make_loop(deps: int):
    """The compiled loop's Python function, deps (a hash of the sources of the compiled
    functions it calls) in its closure so that numba's cache is keyed by them
    (experiments/plugins/c_native.py _make_loop)."""

    def _run_loop(ic, fa, k_stop, now, qpos, qvel, ctrl, sens, xpos, xmat, warn, ctx, buf, row,
                  s_t, s_q, s_dq, s_sens, s_xpos, s_xmat, s_ctrl, s_law, qadr, vadr, sadr, sid,
                  act, qadr_arr, limit, gadr, gpar, gstart, gcur, gpeak, greason, grows, gdt,
                  mp, mwin, mst):  # fmt: skip
        """Steps k (ic[IC_K]) until k_stop (exclusive), the run's end or a stop: the steps,
        samples and verdicts of simulate._drive_native. now: a view of mjData.time; ctx:
        the native callback's context (its status slot); buf, row: the kernel's buffer and
        its output floats; gadr ... grows: the frictional grasp's monitor arrays
        (experiments.sim.gripper.GraspMonitor; gdt: the time step), unused on the weld grasp.
        Returns ST_*; the state stays in ic."""
        if deps == 0:  # never: deps only keys numba's cache
            return ST_DONE
        k, n, every = ic[IC_K], ic[IC_NSTEPS], ic[IC_EVERY]
        integ, nsamp = ic[IC_INTEG], ic[IC_NSAMP]
        state_window, asc_verdict = ic[IC_SW] != 0, ic[IC_ASCV] != 0
        grasp, gn, dt = ic[IC_GRASP] != 0, ic[IC_GN], gdt[0]
        m_addr, d_addr = fa[FA_M], fa[FA_D]
        status = ST_CHUNK
        while k < k_stop:
            if k % every == 0 or k == n:  # a sample, right after the step's own forward
                last = k == n
                split = integ != INTEG_NONE and not last
                if split:
                    _call_md(fa[FA_CHECKPOS], m_addr, d_addr)
                    _call_md(fa[FA_CHECKVEL], m_addr, d_addr)
                _call_md(fa[FA_FORWARD], m_addr, d_addr)
                if grasp:  # this state's grasp, judged and sampled (as _Run.sample)
                    ic[IC_GDROP] = _grasp_judge(now[0], sens, gadr, gpar, gstart, gcur, gpeak,
                                                greason)  # fmt: skip
                    if gn < grows.shape[0]:
                        grows[gn] = gcur
                        gn += 1
                if ctx[CTX_STATUS] != 0:
                    status = ST_LAW_SAMPLE
                    break
                s_t[nsamp] = now[0]
                _copy_sample(nsamp, qpos, qvel, sens, xpos, xmat, ctrl, qadr, vadr, sadr, sid,
                            act, s_q, s_dq, s_sens, s_xpos, s_xmat, s_ctrl, row, s_law)  # fmt: skip
                nsamp += 1
                if last:
                    k += 1
                    status = ST_DONE
                    break
                if split:
                    _call_md(fa[FA_CHECKACC], m_addr, d_addr)
                    if integ == INTEG_RK4:
                        _call_mdi(fa[FA_INTEGRATE], m_addr, d_addr, 4)
                    else:
                        _call_md(fa[FA_INTEGRATE], m_addr, d_addr)
                else:
                    _call_md(fa[FA_MJSTEP], m_addr, d_addr)
            else:
                _call_md(fa[FA_MJSTEP], m_addr, d_addr)
            k += 1
            if ctx[CTX_STATUS] != 0:
                status = ST_LAW_STEP
                break
            if grasp:  # the state the step started from (the sensors of the step's forward)
                ic[IC_GDROP] = _grasp_judge(now[0] - dt, sens, gadr, gpar, gstart, gcur, gpeak,
                                            greason)  # fmt: skip
                if ic[IC_GDROP] != 0:
                    status = ST_DROP
                    break
            active = state_window and buf[BUF_ACTIVE] != 0.0
            code = step_verdict(now[0], qpos, qvel, warn, qadr_arr, limit, mp, mwin, mst, active)
            if code == CHECK_OK:
                continue
            ic[IC_CODE] = code
            if code != CHECK_ASC:
                status = ST_PLANT
                break
            if asc_verdict:
                status = ST_ASC
                break
        ic[IC_K], ic[IC_NSAMP], ic[IC_GN] = k, nsamp, gn
        return status

    return _run_loop


def _dependency_hash() -> int:
    """A nonzero int from the sources of the compiled functions the loop calls."""
    from controller.compiled import fast, monitor
    from controller.compiled.cache import functions_hash
    from experiments.sim import gripper, mj_c, sampling

    funcs = (monitor.step_verdict, monitor.monitor_step, monitor.passive_sine, monitor._point,
             monitor.covered, monitor._wrap, fast.state_check, copy_sample,
             mj_c.call_md, mj_c.call_mdi, gripper.grasp_judge, gripper.used_fraction,
             gripper._frame, gripper._in_object)  # fmt: skip
    # and the whole source of the modules of experiments/ it calls into: numba freezes their
    # module constants (gripper's column indices) into the loop, and KERNEL_HASH covers only
    # controller/ (a review found an edit of a constant there would leave a stale loop)
    return functions_hash((*funcs, gripper, sampling, mj_c))


def _build():
    global _loop
    if _loop is None and AVAILABLE:
        _loop = _jit(_make_loop(_dependency_hash()))
    return _loop


def available() -> bool:
    """True if the compiled loop can run here (numba, MuJoCo's C functions found)."""
    if not AVAILABLE:
        return False
    from experiments.sim.mj_c import mujoco_functions as _mujoco_functions

    return _mujoco_functions() is not None and _build() is not None


def applies(run) -> bool:
    """True if the loop can drive this run (experiments.sim.simulate._Run): the compiled
    law as the native callback (run.nctx), on either grasp, and the loop available."""
    return run.nctx is not None and available()


def drive_loop(run) -> None:
    """Drive the run (experiments.sim.simulate._Run, :func:`applies`) with the compiled loop;
    sets run.error as simulate._drive_native does."""
    from experiments.sim import stops
    from experiments.sim.mj_c import integrator_kind as _integrator_kind
    from experiments.sim.mj_c import mujoco_functions as _mujoco_functions

    mj = _mujoco_functions()
    loop = _build()
    model, data, nctx, state = run.model, run.data, run.nctx, run.state
    kind, integ_addr = _integrator_kind(model, mj)
    if (kind == INTEG_NONE) != (run.integrate is None):  # pragma: no cover - a new integrator
        raise RuntimeError("native_loop: the integrator split differs from run_mujoco's")
    fa = np.zeros(FA_SIZE, dtype=np.int64)
    fa[FA_M], fa[FA_D] = int(model._address), int(data._address)
    fa[FA_CHECKPOS], fa[FA_CHECKVEL] = mj["mj_checkPos"], mj["mj_checkVel"]
    fa[FA_FORWARD], fa[FA_CHECKACC] = mj["mj_forward"], mj["mj_checkAcc"]
    fa[FA_MJSTEP], fa[FA_INTEGRATE] = mj["mj_step"], integ_addr
    ic = np.zeros(IC_SIZE, dtype=np.int64)
    ic[IC_NSTEPS], ic[IC_EVERY], ic[IC_INTEG] = run.n_steps, run.every, kind
    ic[IC_SW], ic[IC_ASCV] = int(run.state_window), int(bool(run.law.asc_verdict))
    g = run.grasp
    if g is not None:
        ic[IC_GRASP], ic[IC_GN], ic[IC_GDROP] = 1, g.n, g.dropped
    from experiments.sim.gripper import loop_arrays

    gargs = loop_arrays(g, run.dt)
    from experiments.sim.native_control import mjdata_time_offset

    off = mjdata_time_offset(data)
    now = np.ctypeslib.as_array((ctypes.c_double * 1).from_address(int(data._address) + off))
    smp = run.samples
    buf = run.buf
    args = (now, data.qpos, data.qvel, data.ctrl, data.sensordata, data.site_xpos,
            data.site_xmat, data.warning.number, nctx.ctx, buf, buf[:BUF_OUT], smp.t, smp.q,
            smp.dq, smp.sens, smp.xpos, smp.xmat, smp.ctrl, smp.law, smp.qadr, smp.vadr,
            smp.sadr, smp.site_ids, smp.act, run.qadr_arr, stops.WORKSPACE_LIMIT_M, *gargs,
            None, None, None)  # fmt: skip
    seen: list[str] = []
    state["warnings"] = seen
    me = threading.get_ident()
    pointer = callback_pointer()
    run.wall0 = time.perf_counter()
    nctx.activate(int(data._address))
    _warnings[me] = seen
    global _running
    with _count_lock:
        _running += 1
    status = ST_CHUNK
    try:
        mon = run.mon
        mon.step(data.time, run.qpos, run.qadr_arr)  # the initial state, as _Run.installed
        run.mp, run.mwin, run.mst = mon.params, mon.win, mon.state
        args = args[:-3] + (mon.params, mon.win, mon.state)
        while status == ST_CHUNK:
            if _stop.is_set():
                raise RunInterrupted(f"run interrupted at t = {data.time:.4f} s")
            stop = min(int(ic[IC_K]) + CHUNK_STEPS, run.n_steps + 1)
            with RUN_LOCK.shared():  # the hooks are shared by every compiled loop
                mujoco.set_mjcb_control(pointer)
                mujoco.set_mju_user_warning(_warning_hook)
                status = loop(ic, fa, stop, *args)
            if run.progress and status == ST_CHUNK:
                stops._progress(data.time, run.T, run.wall0)
    finally:
        _warnings.pop(me, None)
        nctx.deactivate()
        with _count_lock:
            _running -= 1
            last = _running == 0
        if last:  # the last loop out: MuJoCo's hooks as they were before the loops
            with RUN_LOCK.shared(), _count_lock:
                if _running == 0:
                    mujoco.set_mjcb_control(None)
                    mujoco.set_mju_user_warning(None)
    run.wall1 = time.perf_counter()
    run.loop_used = True
    smp.n = int(ic[IC_NSAMP])
    if g is not None:
        g.n, g.dropped = int(ic[IC_GN]), int(ic[IC_GDROP])
    n = smp.n
    run.rec_out = [None] * n
    if status in (ST_LAW_SAMPLE, ST_LAW_STEP):
        stops._native_outcome(nctx, run.fl, state)  # the Python law's exception
        if status == ST_LAW_SAMPLE:
            run.error = str(state["error"])
        else:
            clocked = run.discrete is not None
            t_stop = nctx.failure()[1] if clocked and nctx.status else data.time
            run.error = stops._stopped(data, state, t_stop)
    elif status == ST_DROP:
        run.error = g.error
    elif status == ST_PLANT:
        run.error = stops._health_error(int(ic[IC_CODE]), data, seen, run.warn)
    elif status == ST_ASC:
        stats = run.stats
        peak = float(np.max(stats[: len(run.act)])) if stats[7] else None
        run.error = (f"{uncovered_error(run.law, run.mon.uncovered_t, peak)} (MuJoCo run "
                     f"stopped at t = {data.time:.4f} s)")  # fmt: skip
