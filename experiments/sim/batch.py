"""Runs of one model as a :class:`mujoco.batch.Batch`, the law compiled as a C callback.

The batch steps many simulations of one model on a thread pool; Python ``mjcb_*`` callbacks are
not allowed there. So the law's kernel (:func:`controller.compiled.fast._law`, the same compiled
code as the callback of :func:`experiments.sim.simulate.run_mujoco`) is wrapped in a numba ``cfunc``
installed as ``mjcb_control``: it runs at every RK4 stage, as in ``run_mujoco``, so a batch run
is the same discretisation of the closed loop (the sweep's runs come out bit for bit equal,
tests/test_batch.py).

The cfunc reads ``d->time``, ``d->qpos``, ``d->qvel`` and writes ``d->ctrl`` of the mjData it
is given, at the byte offsets of MuJoCo's ``mjData`` (``_LAYOUT``, checked against a live
MjData before use). Everything per simulation lives in ``d->userdata`` (part of the state the
batch keeps per simulation): law parameters, index map, neighbourhoods, the 45-float kernel
buffer and the first non-OK status. A simulation whose kernel reports a status (the Python
law would take over, or raise), or whose state fails the health check, is run again with
``run_mujoco``, so results never depend on the executor.

Few, long batch calls (the batch's threads meet at every call): the runs advance in rollouts
of ``SAMPLES_PER_CALL`` record intervals that record the full integration state after every
step (the health check of every step is done on those records); the sampled states then go
through one ``forward`` in a second batch of (runs x samples) simulations, the extra
mj_forward per sample of ``run_mujoco``. Stepping with a ``step`` + ``forward`` call per
sample (10,000 pairs for a 10 s run) was slower than the process pool.

``python -m experiments.studies.batch_vs_pool [--repeats N]`` measures it against a 2-process
pool of run_mujoco on the default sweep. Decision (measured, docs/performance.md "Batch
option"): not the sweep default.
"""

from __future__ import annotations

import ctypes
import time
from dataclasses import replace

import mujoco
import mujoco.batch
import numpy as np

from controller.compiled import monitor as cm
from controller.compiled.fast import (
    AVAILABLE,
    BUF_OUT,
    BUF_SIZE,
    BUF_TAU,
    N_PARAMS,
    STATUS_OK,
    FastLaw,
    compile_seconds,
    output_from_row,
)
from controller.errors import TestbedError
from controller.law import ASCLaw
from controller.methods import make_law
from controller.params import Scenario
from controller.result import RunResult
from controller.verdict import CALL_SIZE, Monitor
from experiments.sim.model import QPOS_NAMES, build_spec, set_state, to_xml
from experiments.sim.sampling import SampleBuffer
from experiments.sim.simulate import _RUN_LOCK, WORKSPACE_LIMIT_M, _peaks, _result, run_mujoco

__all__ = ["run_batch", "BatchUnavailable"]

_LAYOUT = {"time": 160648, "qpos": 160688, "qvel": 160696, "ctrl": 160744, "userdata": 160808}
"""Byte offsets in mjData (MuJoCo 4.0.1, from include/mujoco/mjdata.h via offsetof)."""

U_IDX = N_PARAMS  # 9 indices: θR qpos adr (3), θ̇R qvel adr (3), ctrl of T1L T2L T1R (3)
U_STATUS = U_IDX + 9  # first non-OK kernel status, 0 while all OK
U_STATUS_T = U_STATUS + 1  # its time, s
U_NWIN = U_STATUS + 2  # number of neighbourhoods
U_BUF = U_NWIN + 1  # kernel buffer (BUF_SIZE)
U_STATS = U_BUF + BUF_SIZE  # per-call peaks (controller.verdict.CALL_SIZE)
U_WIN = U_STATS + CALL_SIZE  # neighbourhoods (nwin x 2), s
SAMPLES_PER_CALL = 250
"""Samples per rollout call (1000 steps of the default sampling; 9 runs: about 14 MB)."""
_BIG = 1 << 16
"""Nominal length of the raw arrays in the cfunc (numba does no bounds check; only the
indices in userdata, checked against nq/nu in Python, are read)."""


class BatchUnavailable(TestbedError):
    """The batch option cannot run here (no numba, or an unexpected mjData layout)."""


def _check_layout(data: mujoco.MjData) -> None:
    """Raise BatchUnavailable unless _LAYOUT matches this MuJoCo build's mjData."""
    t0 = data.time
    data.time = 1234.5678125
    try:
        addr = data._address
        for name in ("qpos", "qvel", "ctrl", "userdata"):
            got = ctypes.c_uint64.from_address(addr + _LAYOUT[name]).value
            if got != getattr(data, name).ctypes.data:
                raise BatchUnavailable(
                    f"mjData layout of mujoco {mujoco.__version__} differs at {name}"
                )
        if ctypes.c_double.from_address(addr + _LAYOUT["time"]).value != data.time:
            raise BatchUnavailable(f"mjData layout of mujoco {mujoco.__version__} differs at time")
    finally:
        data.time = t0


_CFUNC = None


def _cfunc():
    """The compiled control callback (numba cfunc), built once per process."""
    global _CFUNC
    if _CFUNC is not None:
        return _CFUNC
    if not AVAILABLE:
        raise BatchUnavailable("the batch option needs numba")
    import numba
    from numba import types
    from numba.core import cgutils
    from numba.extending import intrinsic

    from controller.compiled import fast

    law = fast._law
    peaks = fast.call_peaks
    clip = fast.clip_motors
    no_limit = np.full(3, np.inf)  # the batch runs ideal motors (run_batch)
    w_time, w_qpos, w_qvel = (_LAYOUT[k] // 8 for k in ("time", "qpos", "qvel"))
    w_ctrl, w_ud = _LAYOUT["ctrl"] // 8, _LAYOUT["userdata"] // 8
    nwords = w_ud + 1

    @intrinsic
    def _ptr(typingctx, addr):
        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], cgutils.voidptr_t)

        return types.voidptr(addr), codegen

    @numba.cfunc(types.void(types.voidptr, types.voidptr), nopython=True, cache=True)
    def control(m, d):
        w = numba.carray(d, (nwords,), np.int64)
        f = numba.carray(d, (nwords,), np.float64)
        qpos = numba.carray(_ptr(w[w_qpos]), (_BIG,), np.float64)
        qvel = numba.carray(_ptr(w[w_qvel]), (_BIG,), np.float64)
        ctrl = numba.carray(_ptr(w[w_ctrl]), (_BIG,), np.float64)
        ud_addr = w[w_ud]
        ud = numba.carray(_ptr(ud_addr), (U_WIN,), np.float64)
        nwin = int(ud[U_NWIN])
        win = numba.carray(_ptr(ud_addr + 8 * U_WIN), (nwin, 2), np.float64)
        t = f[w_time]
        st = law(
            t, qpos[int(ud[U_IDX])], qpos[int(ud[U_IDX + 1])], qpos[int(ud[U_IDX + 2])],
            qvel[int(ud[U_IDX + 3])], qvel[int(ud[U_IDX + 4])], qvel[int(ud[U_IDX + 5])],
            ud[0:N_PARAMS], win, ud[U_BUF:U_BUF + BUF_SIZE],
        )
        if st == STATUS_OK:  # run_mujoco's order: clip (no limit here), write, count
            clip(ud[U_BUF:U_BUF + BUF_SIZE], no_limit, ud[U_STATS:U_STATS + CALL_SIZE], 3)
        for i in range(3):
            a = int(ud[U_IDX + 6 + i])
            ctrl[a] = ud[U_BUF + BUF_TAU + i] if st == STATUS_OK else 0.0
        if st == STATUS_OK:
            peaks(ud[U_BUF:U_BUF + BUF_SIZE], ud[U_STATS:U_STATS + CALL_SIZE], 3)
        if st != STATUS_OK and ud[U_STATUS] == 0.0:
            ud[U_STATUS] = st
            ud[U_STATUS_T] = t

    _CFUNC = control
    return control


def run_batch(
    scenarios: list[Scenario],
    nthread: int = 2,
    record_dt: float = 0.001,
    timing: dict[str, float] | None = None,
) -> list[RunResult]:
    """Run scenarios that share one MuJoCo model as one batch; the same RunResults as
    :func:`experiments.sim.simulate.run_mujoco` for each (same discretisation, law at every RK4
    stage).

    Args:
        scenarios: resolved scenarios; their models (MJCF of the scenario with the law's
            actuated joints) must be identical; they may differ in the control settings
            (gains, F0_max, neighbourhoods) and the trajectory.
        nthread: threads of the batch (the process's own included).
        record_dt: sampling interval, s (a multiple of the timestep).
        timing: if given, filled with step_s (the rollouts), sample_s (the forward pass at
            the samples), result_s (building the RunResults), rerun_s (run_mujoco runs) and
            n_rerun.

    Returns:
        One RunResult per scenario, in order. Scenarios the kernel does not cover (method
        other than "none"/"paper", a redundant actuation set, a plant, controller
        clock or sensors other than the ideal, the frictional grasp), and runs whose kernel
        reported a status or whose state failed the health check, come from run_mujoco.

    Raises:
        BatchUnavailable: no numba, or this MuJoCo's mjData layout is not the expected one.
        TestbedError: the scenarios do not share one model.
    """
    if not scenarios:
        return []
    laws = [make_law(s) for s in scenarios]
    fls = [FastLaw(w) if type(w) is ASCLaw and not w.S.redundant else None for w in laws]
    batched = [
        i for i, fl in enumerate(fls)
        if fl is not None and fl.supported and scenarios[i].ideal  # no plant, clock, sensors
        and scenarios[i].grasp.model == "weld"  # the frictional grasp's judge: run_mujoco
    ]  # fmt: skip
    results: list[RunResult | None] = [None] * len(scenarios)
    tm: dict[str, float] = {"step_s": 0.0, "sample_s": 0.0, "result_s": 0.0}
    if batched:
        for i, res in zip(batched, _run_batched(
            [scenarios[i] for i in batched], [laws[i] for i in batched],
            [fls[i] for i in batched], nthread, record_dt, tm,
        ), strict=True):
            results[i] = res
    t0 = time.perf_counter()
    redo = [i for i in range(len(scenarios)) if results[i] is None]
    for i in redo:
        results[i] = run_mujoco(scenarios[i], record_dt=record_dt)
    if timing is not None:
        timing.update(tm, rerun_s=time.perf_counter() - t0, n_rerun=float(len(redo)))
    return results  # type: ignore[return-value]


def _run_batched(scenarios, laws, fls, nthread, record_dt, tm) -> list[RunResult | None]:
    """The batch proper; None for a run that has to be redone with run_mujoco."""
    model_scn = [
        replace(s, control=replace(s.control, actuated=w.S.joints))
        for s, w in zip(scenarios, laws, strict=True)
    ]
    xml = to_xml(model_scn[0])
    if any(to_xml(s) != xml for s in model_scn[1:]):
        raise TestbedError("run_batch: the scenarios do not share one MuJoCo model")
    nwin = max(fl.windows.shape[0] for fl in fls)
    spec = build_spec(model_scn[0])
    spec.nuserdata = U_WIN + 2 * max(nwin, 1)
    model = spec.compile()
    data = mujoco.MjData(model)
    _check_layout(data)
    compile_seconds()
    cf = _cfunc()
    n = len(scenarios)
    dt = model.opt.timestep
    T = [s.trajectory.duration for s in scenarios]
    n_steps = int(round(T[0] / dt))
    if any(int(round(t / dt)) != n_steps for t in T):
        raise TestbedError("run_batch: the scenarios differ in duration")
    every = max(1, int(round(record_dt / dt)))
    qadr = [int(model.joint(nm).qposadr[0]) for nm in QPOS_NAMES]
    vadr = [int(model.joint(nm).dofadr[0]) for nm in QPOS_NAMES]
    act = [model.actuator(j).id for j in laws[0].S.joints]

    b = mujoco.batch.Batch(model, n, nthread)
    ud, qpos, qvel = b.bind("userdata"), b.bind("qpos"), b.bind("qvel")
    time_ = b.bind("time")
    for i, (w, fl) in enumerate(zip(laws, fls, strict=True)):
        q0, dq0, _ = w.plan.joints(np.asarray(0.0))
        set_state(model, data, q0, dq0)
        qpos[i], qvel[i] = data.qpos, data.qvel
        ud[i] = 0.0
        ud[i, :N_PARAMS] = fl.params
        ud[i, U_IDX:U_IDX + 9] = [*qadr[3:6], *vadr[3:6], *act]
        ud[i, U_NWIN] = fl.windows.shape[0]
        ud[i, U_WIN:U_WIN + fl.windows.size] = fl.windows.ravel()
    time_[...] = 0.0
    mons = [Monitor(s.system, s.trajectory, w.monitored, w.windows) for s, w in
            zip(scenarios, laws, strict=True)]  # fmt: skip
    # sample k is the state after step ks[k] (run_mujoco: every `every` steps and the last)
    ks = np.unique(np.r_[np.arange(0, n_steps + 1, every), n_steps])
    spec_i = int(mujoco.mjtState.mjSTATE_INTEGRATION)

    def comp(bit: mujoco.mjtState) -> slice:  # a component's columns in the state vector
        o = mujoco.mj_stateSize(model, spec_i & (int(bit) - 1))
        return slice(o, o + mujoco.mj_stateSize(model, int(bit)))

    c_q, c_v = comp(mujoco.mjtState.mjSTATE_QPOS), comp(mujoco.mjtState.mjSTATE_QVEL)
    c_u = comp(mujoco.mjtState.mjSTATE_USERDATA)
    c_t = comp(mujoco.mjtState.mjSTATE_TIME).start
    q_state = np.array([c_q.start + a for a in qadr], dtype=np.int64)
    ix, iy = c_q.start + qadr[6], c_q.start + qadr[7]
    nst = b.nstate
    states = np.empty((n, ks.size, nst))
    states[:, 0] = b.state
    for i, mon in enumerate(mons):  # the initial state, as run_mujoco
        cm.monitor_rows(states[i, :1, c_t], states[i, :1], q_state, mon.params, mon.win,
                        mon.state)  # fmt: skip
    alive = np.ones(n, dtype=bool)
    chunk = every * SAMPLES_PER_CALL
    t0 = time.perf_counter()
    _RUN_LOCK.acquire()  # mjcb_control is process-global: runs in other threads wait
    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(cf.ctypes)
    try:
        k = 0
        while k < n_steps and alive.any():
            ids = np.flatnonzero(alive)
            nstep = min(chunk, n_steps - k)
            rec = b.rollout(nstep, record=(spec_i,), ids=ids.astype(np.int32))[spec_i]
            # run_mujoco's per-step check (controller.compiled.fast.state_check) and the kernel
            # status, at every step of the chunk; a run that fails is redone by run_mujoco
            bad = (
                ~np.isfinite(rec[:, :, c_q]).all(axis=(1, 2))
                | ~np.isfinite(rec[:, :, c_v]).all(axis=(1, 2))
                | (b.warning[ids, :, 1] > 0).any(axis=1)
                | (np.hypot(rec[:, :, ix], rec[:, :, iy]) > WORKSPACE_LIMIT_M).any(axis=1)
                | (rec[:, -1, c_u.start + U_STATUS] != 0.0)
            )
            # the per-step monitor of run_mujoco on every recorded state: a run crossing an
            # ASC outside its neighbourhoods is redone by run_mujoco (which reports it)
            for r, i in enumerate(ids):
                mon = mons[i]
                hit = cm.monitor_rows(rec[r, :, c_t], rec[r], q_state, mon.params, mon.win,
                                      mon.state)  # fmt: skip
                bad[r] |= hit >= 0 and laws[i].asc_verdict
            alive[ids[bad]] = False
            sel = (ks > k) & (ks <= k + nstep)
            states[ids, np.flatnonzero(sel)[0]:np.flatnonzero(sel)[-1] + 1] = (
                rec[:, ks[sel] - k - 1]
            )
            k += nstep
        # the samples: mj_forward at each sampled state (as run_mujoco), in one batch
        t1 = time.perf_counter()
        tm["step_s"] = t1 - t0
        live = np.flatnonzero(alive)
        out: list[RunResult | None] = [None] * n
        if not live.size:
            return out
        cols = SampleBuffer(model, data, 0, qadr, vadr, BUF_OUT)  # column addresses
        bs = mujoco.batch.Batch(model, live.size * ks.size, nthread)
        bs.state[:] = states[live].reshape(-1, nst)
        names = ("time", "qpos", "qvel", "sensordata", "site_xpos", "site_xmat", "userdata")
        f = {nm: bs.bind(nm) for nm in names}
        bs.forward()
    finally:
        mujoco.set_mjcb_control(previous)
        _RUN_LOCK.release()
    t2 = time.perf_counter()
    tm["sample_s"] = t2 - t1
    m = ks.size
    for r, i in enumerate(live):
        rows = slice(r * m, (r + 1) * m)
        if (f["userdata"][rows, U_STATUS] != 0.0).any():
            continue  # the kernel did not answer at a sample: run_mujoco
        sb = SampleBuffer(model, data, 0, qadr, vadr, BUF_OUT)
        sb.t = f["time"][rows].copy()
        sb.q, sb.dq = f["qpos"][rows][:, qadr], f["qvel"][rows][:, vadr]
        sb.sens = f["sensordata"][rows][:, cols.sadr]
        sb.xpos = f["site_xpos"][rows][:, cols.site_ids]
        sb.xmat = f["site_xmat"][rows][:, cols.site_ids]
        sb.n = m
        law_rows = f["userdata"][rows, U_BUF:U_BUF + BUF_OUT].copy()
        rec_out = [output_from_row(law_rows[j]) for j in range(m)]
        stats = f["userdata"][rows, U_STATS:U_STATS + CALL_SIZE][-1].copy()
        out[i] = _result(
            scenarios[i], laws[i], sb.t, sb.q, sb.dq, rec_out,
            sb.wrist_lambda(), sb.weld_violation(), None, _peaks(stats, laws[i], mons[i]),
        )
    tm["result_s"] = time.perf_counter() - t2
    return out
