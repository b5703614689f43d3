"""A C controller at MuJoCo's speed: the whole run loop compiled, no Python per step.

:func:`run_c_native` runs the same loop as :class:`experiments.sim.contract_run.MujocoPlant`
driven by :func:`experiments.sim.contract_run.drive`, but as one numba-compiled function
that calls C directly:

* MuJoCo's own C functions (``mj_step``; at a sample step ``mj_checkPos``, ``mj_checkVel``,
  ``mj_forward``, ``mj_checkAcc`` and the integrator, ``mj_RungeKutta(m, d, 4)`` for RK4),
  through their addresses in the libmujoco the Python bindings loaded, on the bindings'
  ``mjModel*`` / ``mjData*`` (``model._address``, ``data._address``);
* the controller's ``asc_step`` through its address (:attr:`CSupplier.step_address`);
* the testbed's compiled pieces, the same functions the Python loop calls:
  :func:`controller.realtime.sensors.measure_joints`,
  :func:`experiments.sim.contract_run.wrist_reading`, the clip and peaks of
  :func:`controller.verdict.clip_and_count`, :func:`experiments.sim.sampling.copy_sample`,
  :func:`experiments.sim.contract_run.judge_force`, the frictional grasp's
  :func:`experiments.sim.gripper.grasp_judge` and
  :func:`controller.compiled.monitor.step_verdict` at every step.

So the calls into MuJoCo and the controller are the same, in the same order, with the same
arguments as the Python loop's: the RunResult is equal bit for bit
(tests/test_c_controller.py compares every array of the two). The plant's setup, reset and
result are MujocoPlant's own; only ``drive`` + ``advance`` are replaced.

The loop returns to Python every :data:`CHUNK_TICKS` ticks (Ctrl-C is seen there) and on
any stop: a nonzero return code or a non-finite torque of the controller (the message is the
Python supplier's, :meth:`CSupplier.step_error` / ``check_torques``), or a failed health check
of the plant (MujocoPlant's message). Errors inside MuJoCo (``mju_error``, a broken model)
are not expected on the testbed's models; the bindings turn them into exceptions, here they
would abort the process.

As MujocoPlant.advance, each call of the loop holds simulate's ``_RUN_LOCK``, clears
``mjcb_control`` and routes MuJoCo's warnings into the plant's list (the hook is a Python
function; the compiled loop runs without the GIL and MuJoCo's trampoline takes it).

Coupling: the loop mirrors MujocoPlant.observe/advance and drive line by line; a change
there must be made here too (the bit-for-bit test fails until it is). Its numba cache is keyed
by the sources of the compiled functions it calls (:func:`_make_loop`).

Where the native path is unavailable (no numba, no libmujoco found, mjData.time's offset
not found) :func:`run_c_native` falls back to :func:`run_contract` (the Python loop).
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import time

import mujoco
import numpy as np

from controller.compiled.fast import AVAILABLE, CHECK_OK, _jit
from controller.compiled.monitor import CHECK_ASC, step_verdict
from controller.contract import check_torques
from controller.errors import ControllerError
from controller.params import Scenario
from controller.realtime.sensors import measure_joints
from controller.result import RunResult
from controller.verdict import CMD, SAT
from experiments.plugins.c_abi import CSupplier
from experiments.sim import contract_run as cr
from experiments.sim.mj_c import INTEG_MD, INTEG_NONE, INTEG_RK4  # noqa: F401
from experiments.sim.mj_c import integrator_kind as _integrator_kind
from experiments.sim.mj_c import mujoco_functions as _mujoco_functions
from experiments.sim.sampling import copy_sample

__all__ = ["run_c_native", "native_available", "CHUNK_TICKS"]

CHUNK_TICKS = 2000
"""Ticks per call of the compiled loop (between two returns to Python)."""

# integer state of the loop (int64 array ic)
IC_K, IC_NSTEPS, IC_D, IC_L, IC_EVERY, IC_PRIV, IC_INTEG, IC_NSAMP, IC_CODE, IC_TICK = range(10)
IC_ACTIVE = 10
"""The index of the controller's "active" diagnostic (-1: none)."""
IC_GRASP, IC_GN, IC_GDROP = 11, 12, 13
"""The frictional grasp: judged (1) or not (the weld); its samples recorded; the judge's last
return (1: a gripper has dropped the object)."""
IC_SIZE = 14
# addresses (int64 array fa)
FA_STEP, FA_INST, FA_M, FA_D, FA_CHECKPOS, FA_CHECKVEL, FA_FORWARD, FA_CHECKACC = range(8)
FA_MJSTEP, FA_INTEGRATE = 8, 9
FA_SIZE = 10
# integrators (ic[IC_INTEG]): experiments.sim.mj_c's INTEG_*
# what the loop returns
ST_CHUNK, ST_DONE, ST_CTRL_CODE, ST_CTRL_NONFINITE, ST_PLANT, ST_DROP = 0, 1, 2, 3, 4, 5

_loop = None


if AVAILABLE:
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic

    from experiments.sim.gripper import grasp_judge as _grasp_judge
    from experiments.sim.mj_c import call_md as _call_md
    from experiments.sim.mj_c import call_mdi as _call_mdi

    _I8P = ir.IntType(8).as_pointer()

    @intrinsic
    def _call_step(typingctx, fn, inst, obs, n_obs, tau, n_tau, diag, n_diag):
        """int asc_step(void*, const double*, int, double*, int, double*, int) at fn."""

        def codegen(context, builder, signature, args):
            i32 = ir.IntType(32)
            fnty = ir.FunctionType(i32, [_I8P, _I8P, i32, _I8P, i32, _I8P, i32])
            f = builder.inttoptr(args[0], fnty.as_pointer())
            ptr = [builder.inttoptr(args[i], _I8P) for i in (1, 2, 4, 6)]
            num = [builder.trunc(args[i], i32) for i in (3, 5, 7)]
            rc = builder.call(f, [ptr[0], ptr[1], num[0], ptr[2], num[1], ptr[3], num[2]])
            return builder.sext(rc, ir.IntType(64))

        sig = types.int64(types.int64, types.int64, types.int64, types.int64, types.int64,
                          types.int64, types.int64, types.int64)  # fmt: skip
        return sig, codegen

    _copy_sample = _jit(copy_sample)


def _make_loop(deps: int):
    """The compiled loop's Python function, with deps (a hash of the sources of the compiled
    functions it calls) in its closure: numba's cache key holds the closure's values but only
    the bytecode of the function itself, so without deps an edit of, say, judge_force in
    another file would leave a stale cached loop in place."""

    def _native_loop(ic, fa, tick_stop, now, period, qpos, qvel, ctrl, sens, site_xpos,
                     site_xmat, jargs, warn, jq, jv, act, sadr6, lim, sp, sst, jnoise, wnoise,
                     obs, q_true, dq_true, q_meas, dq_meas, wrench, tau, tau_app, diag, ring,
                     tick_cmd, tick_diag, stats, fpk, s_t, s_q, s_dq, s_sens, s_xpos, s_xmat,
                     s_ctrl, s_law, law_row, s_f0, qadr, vadr, sadr, sid, qadr_arr, limit,
                     gadr, gpar, gstart, gcur, gpeak, greason, grows, gdt, mp, mwin,
                     mst):  # fmt: skip
        """Ticks until tick_stop (exclusive), the run's end or a stop: MujocoPlant.observe, the
        controller's step, MujocoPlant.advance (the same calls in the same order). now: a view
        of mjData.time; jargs: judge_force's arguments after sensordata; gadr ... gdt: the
        frictional grasp's monitor arrays (experiments.sim.gripper.GraspMonitor, gdt the time
        step; unused on the weld). Returns ST_*; the state stays in ic (k, samples, code, tick,
        the grasp's) and fpk."""
        if deps == 0:  # never: deps only keys numba's cache (see _make_loop)
            return ST_DONE
        k = ic[IC_K]
        n_steps, D, L, every = ic[IC_NSTEPS], ic[IC_D], ic[IC_L], ic[IC_EVERY]
        integ, nsamp = ic[IC_INTEG], ic[IC_NSAMP]
        m_addr, d_addr = fa[FA_M], fa[FA_D]
        nj, na, nd, n_obs = jq.shape[0], act.shape[0], diag.shape[0], obs.shape[0]
        R = ring.shape[0]
        o_dq, o_w, o_tau = 2 + nj, 2 + 2 * nj, 8 + 2 * nj
        fpeak = fpk[0]
        grasp, gn, dt = ic[IC_GRASP] != 0, ic[IC_GN], gdt[0]
        status = ST_CHUNK
        while True:
            if k > n_steps:
                status = ST_DONE
                break
            i = k // D
            if i >= tick_stop:
                break
            # -- observe (MujocoPlant.observe) --
            for a in range(nj):
                q_true[a] = qpos[jq[a]]
                dq_true[a] = qvel[jv[a]]
            measure_joints(i, q_true, dq_true, sp, sst, jnoise, q_meas, dq_meas)
            wrist_reading(sens, sadr6, wnoise[i], wrench)
            obs[0] = float(i)
            obs[1] = i * period
            for a in range(nj):
                obs[2 + a] = q_meas[a]
                obs[o_dq + a] = dq_meas[a]
            for a in range(6):
                obs[o_w + a] = wrench[a]
            for m in range(na):
                obs[o_tau + m] = ctrl[act[m]] if k else 0.0
            if ic[IC_PRIV] != 0:
                for a in range(nj):
                    obs[o_tau + na + a] = q_true[a]
                    obs[o_tau + na + nj + a] = dq_true[a]
            # -- the controller (CSupplier.step) --
            for m in range(na):
                tau[m] = math.nan
            for e in range(nd):
                diag[e] = math.nan
            rc = _call_step(fa[FA_STEP], fa[FA_INST], obs.ctypes.data, n_obs, tau.ctypes.data, na,
                            diag.ctypes.data, nd)  # fmt: skip
            if rc != 0:
                ic[IC_CODE], ic[IC_TICK] = rc, i
                status = ST_CTRL_CODE
                break
            bad = False
            for m in range(na):
                if not math.isfinite(tau[m]):
                    bad = True
            if bad:
                ic[IC_TICK] = i
                status = ST_CTRL_NONFINITE
                break
            # -- advance (MujocoPlant.advance): clip_and_count, peaks, ring --
            for m in range(na):
                a = abs(tau[m])
                if a > stats[CMD + m]:
                    stats[CMD + m] = a
                v = tau[m]
                if a > lim[m]:
                    stats[SAT + m] += 1.0
                    v = lim[m] if v > lim[m] else -lim[m]
                tau_app[m] = v
            for m in range(na):
                a = abs(tau_app[m])
                if a > stats[m]:
                    stats[m] = a
            stats[7] += 1.0
            for m in range(na):
                ring[i % R, m] = tau_app[m]
                tick_cmd[i, m] = tau[m]
            for e in range(nd):
                tick_diag[i, e] = diag[e]
            ai = ic[IC_ACTIVE]
            active = ai >= 0 and diag[ai] == diag[ai] and diag[ai] != 0.0
            stop = min((i + 1) * D, n_steps + 1)
            failed = False
            while k < stop:
                last = k == n_steps
                j = max(0, (k - L) // D) % R
                for m in range(na):
                    ctrl[act[m]] = ring[j, m]
                if k % every == 0 or last:
                    split = integ != INTEG_NONE and not last
                    if split:
                        _call_md(fa[FA_CHECKPOS], m_addr, d_addr)
                        _call_md(fa[FA_CHECKVEL], m_addr, d_addr)
                    _call_md(fa[FA_FORWARD], m_addr, d_addr)
                    s_t[nsamp] = now[0]
                    _copy_sample(nsamp, qpos, qvel, sens, site_xpos, site_xmat, ctrl, qadr, vadr,
                                 sadr, sid, act, s_q, s_dq, s_sens, s_xpos, s_xmat, s_ctrl, law_row,
                                 s_law)  # fmt: skip
                    s_f0[nsamp] = judge_force(sens, *jargs)
                    if last and abs(s_f0[nsamp]) > fpeak:  # the final state's too
                        fpeak = abs(s_f0[nsamp])
                    if grasp:  # this state's grasp, judged and sampled (MujocoPlant._steps)
                        ic[IC_GDROP] = _grasp_judge(now[0], sens, gadr, gpar, gstart, gcur,
                                                    gpeak, greason)  # fmt: skip
                        if gn < grows.shape[0]:
                            grows[gn] = gcur
                            gn += 1
                    nsamp += 1
                    if last:
                        k += 1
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
                f = abs(judge_force(sens, *jargs))
                if f > fpeak and math.isfinite(f):
                    fpeak = f
                if grasp:  # the state the step started from
                    ic[IC_GDROP] = _grasp_judge(now[0] - dt, sens, gadr, gpar, gstart, gcur,
                                                gpeak, greason)  # fmt: skip
                    if ic[IC_GDROP] != 0:
                        status = ST_DROP
                        failed = True
                        break
                code = step_verdict(now[0], qpos, qvel, warn, qadr_arr, limit, mp, mwin, mst,
                                    active)  # fmt: skip
                if code != CHECK_OK and code != CHECK_ASC:
                    ic[IC_CODE] = code
                    failed = True
                    break
            if failed:
                if status != ST_DROP:
                    status = ST_PLANT
                break
        ic[IC_K], ic[IC_NSAMP], ic[IC_GN] = k, nsamp, gn
        fpk[0] = fpeak
        return status

    return _native_loop


judge_force = cr.judge_force
wrist_reading = cr.wrist_reading


def _judge_args(plant: cr.MujocoPlant) -> tuple[int, ...]:
    """judge_force's arguments after sensordata, as MujocoPlant.advance passes them."""
    return tuple(int(x) for x in (plant.sadr6[2], plant.sadr6[5], plant.p_to, plant.p_from))


def _run_lock():
    """The lock simulate.run_mujoco and MujocoPlant hold while they step (none where it does
    not exist)."""
    from experiments.sim import simulate

    lock = getattr(simulate, "_RUN_LOCK", None)
    return lock if lock is not None else contextlib.nullcontext()


def _dependency_hash() -> int:
    """A nonzero int from the sources of the compiled functions the loop calls."""
    from controller.compiled import fast, monitor
    from controller.compiled.cache import functions_hash
    from controller.realtime import sensors
    from experiments.sim import gripper

    funcs = (sensors.measure_joints, cr.wrist_reading, cr.judge_force, monitor.step_verdict,
             monitor.monitor_step, monitor.passive_sine, monitor._point, monitor.covered,
             monitor._wrap, fast.state_check, _copy_sample, gripper.grasp_judge,
             gripper.used_fraction, gripper._frame, gripper._in_object)  # fmt: skip
    # and the whole source of the modules of experiments/ it calls into (their constants are
    # frozen into the loop; KERNEL_HASH covers only controller/)
    from experiments.sim import mj_c, sampling

    return functions_hash((*funcs, gripper, sampling, mj_c, cr))


def _build():
    global _loop
    if _loop is None and AVAILABLE:
        _loop = _jit(_make_loop(_dependency_hash()))
    return _loop


def native_available() -> bool:
    """True if the compiled loop can run here (numba, MuJoCo's C functions found)."""
    return AVAILABLE and _mujoco_functions() is not None


def run_c_native(
    scenario: Scenario,
    record_dt: float = 0.001,
    t_end: float | None = None,
    progress: bool = False,
    timing: dict[str, float] | None = None,
    supplier: CSupplier | None = None,
) -> RunResult:
    """The MuJoCo run of the scenario's C controller (control.controller = a library) with
    the compiled loop; the same arguments and RunResult as
    :func:`experiments.sim.contract_run.run_contract` (progress is not shown: a run takes
    about as long as MuJoCo alone). timing also gets native = 1.0 (0.0 after a fallback to
    the Python loop) and cpu_s (the loop's process CPU time, s).

    Raises:
        ControllerLoadError: the library cannot be loaded or created.
    """
    from experiments.sim.native_control import mjdata_time_offset

    plant = cr.MujocoPlant(scenario, record_dt=record_dt, t_end=t_end)
    mj = _mujoco_functions() if AVAILABLE else None
    off = mjdata_time_offset(plant.data) if mj is not None else None
    if mj is None or off is None or _build() is None:
        if timing is not None:
            timing["native"] = 0.0
        return cr.run_contract(scenario, record_dt=record_dt, t_end=t_end, progress=progress,
                               timing=timing, supplier=supplier)  # fmt: skip
    sup = CSupplier(scenario.control.controller, plant.spec, scenario) if supplier is None \
        else supplier  # fmt: skip
    try:
        return _drive_native(plant, sup, mj, off, timing)
    finally:
        sup.close()


def _drive_native(plant: cr.MujocoPlant, sup: CSupplier, mj: dict[str, int], off: int,
                  timing: dict[str, float] | None) -> RunResult:  # fmt: skip
    """drive(plant, sup) with the compiled loop."""
    loop = _build()
    nd = len(sup.diagnostics)
    plant.reset(nd)
    if "active" in sup.diagnostics:  # as drive: the crossings' "covered"
        plant.active_index = sup.diagnostics.index("active")
    model, data = plant.model, plant.data
    kind, integ_addr = _integrator_kind(model, mj)
    if (kind == INTEG_NONE) != (plant.integrate is None):  # pragma: no cover - a new integrator
        raise RuntimeError("c_native: the integrator split differs from MujocoPlant's")
    wall0, cpu0 = time.perf_counter(), time.process_time()
    try:
        sup.reset(plant.spec.seed)
    except ControllerError as exc:
        plant.fail(f"{exc} (before the run)")
    ic = np.zeros(IC_SIZE, dtype=np.int64)
    ic[IC_K], ic[IC_NSTEPS], ic[IC_D], ic[IC_L] = plant.k, plant.n_steps, plant.D, plant.L
    ic[IC_EVERY], ic[IC_PRIV] = plant.every, 1 if plant.spec.privileged else 0
    ic[IC_INTEG] = kind
    ai = getattr(plant, "active_index", None)
    ic[IC_ACTIVE] = -1 if ai is None else int(ai)
    g = plant.grasp
    if g is not None:
        ic[IC_GRASP], ic[IC_GN], ic[IC_GDROP] = 1, g.n, g.dropped
    from experiments.sim.gripper import loop_arrays

    gargs = loop_arrays(g, model.opt.timestep)
    jargs = _judge_args(plant)
    fa = np.zeros(FA_SIZE, dtype=np.int64)
    fa[FA_STEP], fa[FA_INST] = sup.step_address, sup.instance
    fa[FA_M], fa[FA_D] = int(model._address), int(data._address)
    fa[FA_CHECKPOS], fa[FA_CHECKVEL] = mj["mj_checkPos"], mj["mj_checkVel"]
    fa[FA_FORWARD], fa[FA_CHECKACC] = mj["mj_forward"], mj["mj_checkAcc"]
    fa[FA_MJSTEP], fa[FA_INTEGRATE] = mj["mj_step"], integ_addr
    now = np.ctypeslib.as_array((ctypes.c_double * 1).from_address(int(data._address) + off))
    smp = plant.samples
    na = plant.na
    tau = np.zeros(na)
    tau_app = np.zeros(na)
    diag = np.full(nd, np.nan)
    fpk = np.array([plant.f_peak])
    period = float(plant.spec.period_s)
    status = ST_DONE if plant.error is not None else ST_CHUNK
    seen = getattr(plant, "warnings", None)  # MujocoPlant's list of MuJoCo's warnings
    args = (data.qpos, data.qvel, data.ctrl, data.sensordata, data.site_xpos, data.site_xmat,
            jargs, data.warning.number, plant.jq, plant.jv, plant.act, plant.sadr6, plant.lim,
            plant.sp, plant.sst, plant.jnoise, plant.wnoise, plant.obs, plant.q_true,
            plant.dq_true, plant.q_meas, plant.dq_meas, plant.wrench, tau, tau_app, diag,
            plant.ring, plant.tick_cmd, plant.tick_diag, plant.stats, fpk, smp.t, smp.q, smp.dq,
            smp.sens, smp.xpos, smp.xmat, smp.ctrl, smp.law, smp._none, plant.sample_f0,
            smp.qadr, smp.vadr, smp.sadr, smp.site_ids, plant.qadr_arr, cr.WORKSPACE_LIMIT_M,
            *gargs, plant.mon.params, plant.mon.win, plant.mon.state)  # fmt: skip
    while status == ST_CHUNK:
        stop = int(ic[IC_K]) // plant.D + CHUNK_TICKS
        # as MujocoPlant.advance: mjcb_control and the warning hook are process-global; the
        # lock keeps the runs of other threads out while this one steps
        with _run_lock():
            previous = mujoco.get_mju_user_warning()
            if seen is not None:
                mujoco.set_mju_user_warning(seen.append)
            mujoco.set_mjcb_control(None)
            try:
                status = loop(ic, fa, stop, now, period, *args)
            finally:
                mujoco.set_mju_user_warning(previous)
    plant.k = int(ic[IC_K])
    smp.n = int(ic[IC_NSAMP])
    plant.f_peak = float(fpk[0])
    if g is not None:
        g.n, g.dropped = int(ic[IC_GN]), int(ic[IC_GDROP])
    if status == ST_CTRL_CODE or status == ST_CTRL_NONFINITE:
        tick = int(ic[IC_TICK])
        t = tick * period
        if status == ST_CTRL_CODE:
            msg = sup.step_error(int(ic[IC_CODE]), tick, t)
        else:
            try:
                check_torques(tau, na, sup.label, tick, t)
                msg = f"{sup.label}: step returned a non-finite torque at tick {tick}"
            except ControllerError as exc:
                msg = str(exc)
        plant.fail(f"{msg} ({plant.simulator} run stopped at t = {plant.time:.4f} s)")
    elif status == ST_DROP:
        plant.error = g.error
    elif status == ST_PLANT:
        plant.error = cr._health_error(int(ic[IC_CODE]), data, seen or [], data.warning.number)
    wall1, cpu1 = time.perf_counter(), time.process_time()
    result = plant.result(sup.name, sup.diagnostics)
    if timing is not None:
        timing.update(wall_s=wall1 - wall0, sample_s=0.0, result_s=time.perf_counter() - wall1,
                      steps=float(plant.steps_done), native=1.0, cpu_s=cpu1 - cpu0)  # fmt: skip
    return result


def bench(library: str, repeat: int = 5) -> dict[str, float]:
    """Steps per second of bare ``mujoco.mj_step`` in a Python loop on the paper scenario's
    model (RK4, 0.25 ms) against :func:`run_c_native` of library at 1 kHz on the same
    scenario, interleaved, each repeat times (wall clock and process CPU time; the median
    of each). Returns bare_steps_s, native_steps_s, ratio (native / bare, wall) and
    cpu_ratio."""
    from controller.scenario import load_scenario
    from experiments.sim.model import build_model, home_state, set_state

    sc = load_scenario(overrides=[f"control.controller={library}", "control.rate_hz=1000"])
    model = build_model(sc)
    data = mujoco.MjData(model)
    q0, dq0 = home_state(sc)
    n = int(round(sc.trajectory.duration / model.opt.timestep))
    run_c_native(sc, t_end=0.01)  # compile or load the loop outside the timings
    bare, native, bare_cpu, native_cpu = [], [], [], []
    for _ in range(repeat):
        mujoco.mj_resetData(model, data)
        set_state(model, data, q0, dq0)
        mujoco.mj_forward(model, data)
        w, c = time.perf_counter(), time.process_time()
        for _ in range(n):
            mujoco.mj_step(model, data)
        bare.append(n / (time.perf_counter() - w))
        bare_cpu.append(n / (time.process_time() - c))
        timing: dict[str, float] = {}
        run_c_native(sc, timing=timing)
        native.append(timing["steps"] / timing["wall_s"])
        native_cpu.append(timing["steps"] / timing["cpu_s"])
        if timing.get("native") != 1.0:
            raise RuntimeError("the native path is not available here")
    med = float(np.median(bare)), float(np.median(native))
    cpu = float(np.median(bare_cpu)), float(np.median(native_cpu))
    return {"bare_steps_s": med[0], "native_steps_s": med[1], "ratio": med[1] / med[0],
            "cpu_ratio": cpu[1] / cpu[0]}  # fmt: skip


if __name__ == "__main__":  # python -m experiments.plugins.c_native path/to/libx.so [repeat]
    import sys

    out = bench(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 5)
    print(f"bare mj_step (Python loop): {out['bare_steps_s']:.0f} steps/s; native C at 1 kHz: "
          f"{out['native_steps_s']:.0f} steps/s; ratio {out['ratio']:.3f} (wall), "
          f"{out['cpu_ratio']:.3f} (CPU time)")  # fmt: skip
