"""``asc-testbed bench``: how fast the testbed runs, measured in one process.

On the paper scenario (RK4, 0.25 ms; the same MuJoCo model in every measurement):

(a) ``bare_steps_per_s``: mj_step in a Python loop with no control callback, ctrl held at
    the law's torques at t = 0 (the physics cost alone);
(b) ``testbed_steps_per_s``: the closed-loop run (run_mujoco with the paper's law in the
    callback; at the default 10 s the neighbourhood 2.84-3.24 s included, a ``--duration``
    under 2.84 s has none: ``windows_s``) over the whole duration, recording only
    the first and last sample, so that (b) is the cost of physics + callback + law (the
    default: the compiled law as a native callback; also timed from a Python callback, and
    with ``--python-law`` the Python law);
(c) ``logging_overhead_fraction``: the rerun logging of a run with the default sampling
    (every 1 ms): the time of experiments.output.record.write_recording (buffered columns, one
    send_columns per entity, saved to the .rrd; rerun already imported in the process, as
    in every sweep worker after its first run) as a fraction of that run's wall time.
    ``output_overhead_fraction`` counts more and divides by more: sampling where the Python
    loop times it (the compiled loop samples inside its own loop, in the run's wall:
    ``sample_s`` 0 there), building the result and the outputs as ``asc-testbed run`` writes
    them (write_outputs: the run folder, its timeseries.csv formatted beside the recording),
    as a fraction of the run's total wall time including them; so it can come out below
    ``logging_overhead_fraction``, whose denominator is the stepping alone
    (``logging_breakdown_s`` also times write_run and the recording each alone);
``realtime_1khz_steps_per_s`` (and ``realtime_1khz_ratio``): the same run with the law at
    1 kHz (control.rate_hz = 1000: one law call per 4 steps, held), the compiled path;
(e) ``verdict_us_per_step``: the per-step verdict (the health check, then the ASC monitor:
    controller.compiled.monitor.step_verdict) as the compiled loops pay it after every step
    (the built-ins' and the C controllers'), µs per step from a compiled loop, and
    ``verdict_fraction_of_step``, that cost over a bare step; ``monitor_us_per_step`` and
    ``monitor_fraction_of_step`` the same for the monitor alone called from Python
    (controller.verdict.Monitor.step, a Python call per step as the Python drivers make
    theirs: a Python law, a Python controller, the frictional grasp); with ``--video``,
    ``video_s_per_simulated_s``, the video writer's wall time per simulated second;
(d) ``sweep_wall_s``: wall time of the default sweep (experiments.commands.sweep.run_sweep,
    its default workers, recordings and figures) in a temporary folder;
``method_ratios``: for each method of ``compare`` but "none", steps/s of the closed loop with
    that method's law (compiled where the kernel covers it, else the Python law per RK4
    stage) over bare steps/s of the same model, both measured in this process, on a 1.4 s
    motion through the ASC (:data:`METHOD_MOTION`, its ASC at 0.538 s; cut to ``--duration``
    where that is shorter, so a ``--duration`` under 0.538 s does not reach it;
    ``--method-duration`` up to 7.5 s, the rest of the paper motion: ``method_motion_s``);
    ``method_end_to_end_ratios`` the same for
    the whole run of each method (as end_to_end_ratio);
``end_to_end_ratio``: the steps per second of the whole run as ``asc-testbed run`` makes it
    (samples every 1 ms, the result, the run folder and the recording) over bare steps/s
    (the paper scenario, 10 s); ``end_to_end_1khz_ratio`` the same with the law on a 1 kHz
    clock;
``rollout_steps_per_s``: the second baseline, MuJoCo's own C loop (``mujoco.rollout``, no
    Python per step); every ``*_rollout`` ratio is over it instead of bare (a);
    ``method_end_to_end_over_method`` the whole run's steps/s over the closed loop's of
    the same method (what the loop, the verdicts and the outputs cost beyond the law);
    ``method_law_us_per_call`` each kernel's µs per call from a compiled loop and
    ``method_limits`` the ratio a law of that cost allows at 4 calls per RK4 step,
    t_step / (t_step + 4 t_law);
``controllers``, ``grasp``, ``mechanism``: the controllers of the contract at 1 kHz, the
    frictional grasp beside the welds (the paper motion's first 3 s, cut to ``--duration``:
    ``grasp["seconds"]``), the numerical route of a mechanism from MJCF (see each function).

(a), (b), (c), (e), the 1 kHz runs and the methods are repeated ``--repeat`` times (a and b
interleaved); the controllers and the grasp 2 times at ``--repeat`` 3 or more, else once; the
mechanism once; the sweep ``--repeat`` times. The report gives the median and min/max.
Every ratio of two speeds is **paired** (:func:`paired`): the median over the repeats of the
quotient of two measurements taken back to back in the same repeat (the baseline first, then
what is compared with it), never a median of one phase of the bench over a median of
another: this VM's speed moves by a third within minutes (docs/performance.md), and a
quotient of medians taken a minute apart measures that drift. ``ratio`` = median over the
repeats of (b)/(a); the target is ≥ 0.5, i.e. the callback and the law together cost no more
than one physics step. The 1 kHz runs take a bare (a) of their own beside them
(``bare_1khz_steps_per_s``), and ``method_limits``, ``monitor_fraction_of_step`` and
``verdict_fraction_of_step`` are the medians of each repeat's own (its bare step with the
kernel's, the monitor's or the verdict's timing right after it). Timings taken while other
jobs run are noisy: ``load_average`` records the machine's load at the start and at the end.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from controller.errors import TestbedError
from controller.law import ASCLaw
from controller.params import Scenario
from controller.scenario import scenario_to_toml

__all__ = ["run_bench", "add_bench_parser", "cmd_bench"]


def _paper_scenario(duration: float | None) -> Scenario:

    scn = Scenario()
    if duration is not None:
        if not duration > 0:
            raise TestbedError(f"--duration must be > 0 s, got {duration:g}")
        scn = replace(scn, trajectory=replace(scn.trajectory, duration=float(duration)))
    return scn


def bare_steps_per_s(scenario: Scenario, law: ASCLaw) -> float:
    """(a): mj_step steps/s with no callback, ctrl held at the law's torques at t = 0."""
    import mujoco

    from experiments.sim.model import build_model, set_state

    model = build_model(replace(scenario, control=replace(scenario.control, actuated=law.S.joints)))
    data = mujoco.MjData(model)  # motors on the law's joints, as run_mujoco builds it
    q0, dq0, _ = law.plan.joints(np.asarray(0.0))
    set_state(model, data, q0, dq0)
    out = law.evaluate(0.0, q0[3:6], dq0[3:6])
    data.ctrl[[model.actuator(j).id for j in law.S.joints]] = out.tau
    n = int(round(scenario.trajectory.duration / model.opt.timestep))
    mujoco.set_mjcb_control(None)
    step = mujoco.mj_step
    t0 = time.perf_counter()
    for _ in range(n):
        step(model, data)
    return n / (time.perf_counter() - t0)


def rollout_steps_per_s(scenario: Scenario, law: ASCLaw) -> float:
    """(a'): steps/s of MuJoCo's own C loop (``mujoco.rollout``: no Python per step) on the
    same model and start as :func:`bare_steps_per_s`, ctrl held at the law's torques at
    t = 0, no control callback; one rollout of the whole duration."""
    import mujoco
    from mujoco import rollout

    from experiments.sim.model import build_model, set_state

    model = build_model(replace(scenario, control=replace(scenario.control, actuated=law.S.joints)))
    data = mujoco.MjData(model)
    q0, dq0, _ = law.plan.joints(np.asarray(0.0))
    set_state(model, data, q0, dq0)
    out = law.evaluate(0.0, q0[3:6], dq0[3:6])
    data.ctrl[[model.actuator(j).id for j in law.S.joints]] = out.tau
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    n = int(round(scenario.trajectory.duration / model.opt.timestep))
    control = np.tile(data.ctrl, (n, 1))
    mujoco.set_mjcb_control(None)
    t0 = time.perf_counter()
    rollout.rollout(model, data, state, control, nstep=n)
    return n / (time.perf_counter() - t0)


def law_us_per_call(scenario: Scenario, law: ASCLaw, n: int = 20001,
                    clock=time.perf_counter) -> float | None:  # fmt: skip
    """µs per call of the method's compiled kernel (controller.compiled.fast.control_kernel)
    on the planned states of the run, from a compiled loop (no Python per call; best of 5;
    clock: wall by default, time.process_time for CPU time); None where the kernel does not
    cover the law."""
    from controller.compiled import fast

    fl = fast.FastLaw(law)
    if not fl.supported:
        return None
    calls = fast.control_calls
    ts = np.linspace(0.0, scenario.trajectory.duration, n)
    q, dq, _ = law.plan.joints(ts)
    m = fast.N_TAU_MAX
    args = (ts, np.ascontiguousarray(q), np.ascontiguousarray(dq), fl.params, fl.windows,
            np.array([3, 4, 5, 3, 4, 5, *range(m)], np.int64), np.zeros(m), fl.buf,
            np.zeros(20), np.full(m, np.inf))  # fmt: skip
    calls(*args)
    best = math.inf
    for _ in range(5):
        t0 = clock()
        calls(*args)
        best = min(best, (clock() - t0) / n)
    law.reset()
    return 1e6 * best


def paired(numerators: list[float], denominators: list[float]) -> float:
    """The median over the repeats of numerator_i / denominator_i: each quotient from two
    measurements taken back to back in repeat i (the VM's speed moves between repeats,
    docs/performance.md; a quotient of two medians would mix the speeds of two moments)."""
    if len(numerators) != len(denominators) or not numerators:
        raise ValueError(f"paired: {len(numerators)} numerators against "
                         f"{len(denominators)} denominators")  # fmt: skip
    return statistics.median(n / d for n, d in zip(numerators, denominators, strict=True))


def _paired_limit(steps_s: list[float], law_us: list[float]) -> float | None:
    """The median over the repeats of law_limit(steps_s_i, law_us_i); None without timings."""
    if not law_us:
        return None
    return statistics.median(law_limit(a, u) for a, u in zip(steps_s, law_us, strict=True))


def law_limit(bare_steps_s: float, law_us: float | None, calls_per_step: float = 4.0):
    """The highest closed-loop/bare ratio a law of law_us µs per call allows at
    calls_per_step calls per step (4: every RK4 stage; 1/4: a 1 kHz clock at 0.25 ms):
    t_step / (t_step + calls_per_step t_law), with t_step = 1 / bare_steps_s."""
    if law_us is None:
        return None
    step = 1.0 / bare_steps_s
    return step / (step + calls_per_step * 1e-6 * law_us)


def testbed_steps_per_s(
    scenario: Scenario, law: ASCLaw, fast: bool = True, native: bool = True
) -> float:
    """(b): closed-loop steps/s of run_mujoco over the whole duration, 2 samples recorded."""
    from experiments.sim.simulate import run_mujoco

    timing: dict[str, float] = {}
    T = scenario.trajectory.duration
    r = run_mujoco(scenario, law, record_dt=T, fast=fast, timing=timing, native=native)
    if not r.completed:
        raise TestbedError(f"bench: the closed-loop run did not complete: {r.error}")
    return timing["steps"] / timing["wall_s"]


def logging_overhead(scenario: Scenario, law: ASCLaw, folder: Path) -> dict[str, float]:
    """(c): a run with the default recording, then its outputs written into folder: the run
    folder (write_run) and the recording each alone (the breakdown), then everything as
    ``asc-testbed run`` writes it (write_outputs: the CSV beside the recording) into
    folder/run, whose time is the outputs' in run_wall_s."""
    from experiments.output.folders import write_outputs, write_run
    from experiments.sim.simulate import run_mujoco

    timing: dict[str, float] = {}
    r = run_mujoco(scenario, law, timing=timing)
    t0 = time.perf_counter()
    write_run(r, folder)
    write_s = time.perf_counter() - t0
    rec_s = None
    try:
        from experiments.output.record import write_recording
    except ImportError:  # hook: the rerun writer is optional in this measurement
        write_recording = None
    if write_recording is not None:
        t0 = time.perf_counter()
        write_recording(r, folder / "recording.rrd", {"run": "bench"})
        rec_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    write_outputs(r, folder / "run", record=write_recording is not None,
                  properties={"run": "bench"})  # fmt: skip
    outputs_s = time.perf_counter() - t0
    logging = timing["sample_s"] + timing["result_s"] + outputs_s
    total = timing["wall_s"] + timing["result_s"] + outputs_s
    return {
        "steps": timing["steps"],
        "fraction": (rec_s / timing["wall_s"]) if rec_s is not None else float("nan"),
        "output_fraction": logging / total,
        "run_wall_s": total,
        "sample_s": timing["sample_s"],
        "result_s": timing["result_s"],
        "write_run_s": write_s,
        "write_recording_s": rec_s,
        "write_outputs_s": outputs_s,
    }


METHOD_MOTION = ("trajectory.start=[0.2622, 0.1018, 0.125]", "trajectory.duration=1.4")
"""The motion of method_ratios: the paper motion 2.5 s on (start + 2.5 v), whose ASC of
L1-L2-R1 comes at 0.538 s (as in tests/test_methods.py), so that each method passes it."""
METHOD_MOTION_ASC_S = 0.538
"""The planned ASC of METHOD_MOTION, s from its start (a shorter method motion misses it)."""
METHOD_MOTION_MAX_S = 7.5
"""The longest method motion (``--method-duration``): the rest of the paper motion, 2.5-10 s."""


def method_motion_seconds(duration: float | None = None,
                          method_duration: float | None = None) -> float:  # fmt: skip
    """Seconds of METHOD_MOTION that method_ratios runs: method_duration if given (in
    (0, METHOD_MOTION_MAX_S]), else 1.4 s cut to duration if that is shorter."""
    if method_duration is not None:
        if not 0.0 < method_duration <= METHOD_MOTION_MAX_S:
            raise TestbedError(f"--method-duration must be in (0, {METHOD_MOTION_MAX_S:g}] s "
                               f"(the paper motion from 2.5 s to its end), got "
                               f"{method_duration:g}")  # fmt: skip
        return float(method_duration)
    return 1.4 if duration is None or duration >= 1.4 else float(duration)


def method_ratios(repeat: int = 1, motion_s: float = 1.4) -> dict[str, dict[str, float]]:
    """Per method of compare: closed-loop steps/s (each method's own law in the callback: the
    compiled kernel where it covers the law, else the Python law) over bare steps/s of the
    same model, in this process, on motion_s seconds of METHOD_MOTION (run_bench passes
    method_motion_seconds of its options); each ratio paired within a repeat (:func:`paired`),
    the steps/s and the law's µs medians over repeat, each limit the median of the repeats'
    own (that repeat's bare step and law timing). ``steps``: the steps of each run (motion_s
    over the time step)."""
    from controller.compiled import fast
    from controller.methods import make_law
    from controller.scenario import load_scenario
    from experiments.commands.compare import METHODS, method_scenarios

    sets = [*METHOD_MOTION, f"trajectory.duration={float(motion_s)!r}"]
    base = load_scenario(None, "bench", sets)
    # "pd" is a controller of the contract, not a law of the callback: see controller_speeds
    scns, _ = method_scenarios(base, tuple(m for m in METHODS if m not in ("none", "pd")))
    out = {}
    with tempfile.TemporaryDirectory(prefix="asc-bench-methods-") as tmp:
        for m, scn in scns.items():
            law = make_law(scn)
            compiled = fast.FastLaw(law).supported
            testbed_steps_per_s(scn, law)  # warm-up (the compiled kernels, the law's caches)
            a, b, e, c, us = [], [], [], [], []
            for i in range(repeat):
                a.append(bare_steps_per_s(scn, law))
                if compiled:
                    us.append(law_us_per_call(scn, law))
                c.append(rollout_steps_per_s(scn, law))
                b.append(testbed_steps_per_s(scn, law))
                whole = logging_overhead(scn, make_law(scn), Path(tmp) / f"{m}{i}")
                e.append(whole["steps"] / whole["run_wall_s"])
            bare, roll = statistics.median(a), statistics.median(c)
            bed, e2e = statistics.median(b), statistics.median(e)
            law_us = statistics.median(us) if compiled else None
            out[m] = {"bare_steps_per_s": bare, "compiled": compiled, "steps": whole["steps"],
                      "rollout_steps_per_s": roll,
                      "testbed_steps_per_s": bed, "ratio": paired(b, a),
                      "ratio_rollout": paired(b, c),
                      "end_to_end_steps_per_s": e2e, "end_to_end_ratio": paired(e, a),
                      "end_to_end_ratio_rollout": paired(e, c),
                      "end_to_end_over_method": paired(e, b),
                      "law_us_per_call": law_us,
                      "limit": _paired_limit(a, us),
                      "limit_rollout": _paired_limit(c, us)}  # fmt: skip
    return out


def monitor_cost(scenario: Scenario, law: ASCLaw, n: int = 40000) -> float:
    """µs per call of the per-step monitor (controller/verdict.py) from Python, as
    run_mujoco calls it after every step, on the planned states of the run."""
    from controller.verdict import Monitor

    mon = Monitor(scenario.system, scenario.trajectory, law.monitored, law.windows)
    t = np.linspace(0.0, scenario.trajectory.duration, n)
    q = np.ascontiguousarray(law.plan.joints(t)[0])
    qadr = np.arange(9, dtype=np.int64)
    mon.step(0.0, q[0], qadr)  # compiled once
    t0 = time.perf_counter()
    for i in range(n):
        mon.step(float(t[i]), q[i], qadr)
    return 1e6 * (time.perf_counter() - t0) / n


def verdict_cost(scenario: Scenario, law: ASCLaw, n: int = 100000) -> float:
    """µs per step of the per-step verdict as the compiled loops pay it (the built-ins' and
    the C controllers' loops: controller.compiled.monitor.step_verdict, the health check and
    then the ASC monitor), from a compiled loop over the planned states of the run
    (monitor.verdict_calls, no Python per call), the thread's CPU time."""
    from controller.compiled import monitor as cm
    from controller.verdict import Monitor
    from experiments.sim.stops import WORKSPACE_LIMIT_M

    mon = Monitor(scenario.system, scenario.trajectory, law.monitored, law.windows)
    t = np.linspace(0.0, scenario.trajectory.duration, n)
    q, dq, _ = law.plan.joints(t)
    Q, V = np.ascontiguousarray(q), np.ascontiguousarray(dq)
    warn = np.zeros(16, np.int32)[1::2]  # MuJoCo's warning counters: a strided int32 view
    qadr = np.arange(9, dtype=np.int64)
    args = (warn, qadr, WORKSPACE_LIMIT_M, mon.params, mon.win)
    cm.verdict_calls(t[:2], Q[:2], V[:2], *args, mon.state.copy())  # compiled once
    t0 = time.thread_time()
    bad = cm.verdict_calls(t, Q, V, *args, mon.state)
    dt = time.thread_time() - t0
    if bad:
        raise TestbedError(f"bench: the verdict failed {bad} planned states of the run")
    return 1e6 * dt / n


def set_speeds(repeat: int = 3, duration: float | None = None) -> dict[str, object]:
    """Every 3-joint set with method "paper" on the paper motion: the compiled kernel's ns per
    call on the plan's states (20,001 calls, best of 7 rounds interleaved over the sets) and
    the closed-loop MuJoCo steps/s (native callback; median of ``repeat`` rounds, the sets
    interleaved so that a slow stretch of the machine hits all alike). A run that stops early
    (the set's ASC outside its window, an arm out of reach) counts the steps it made."""
    from controller.actuation import NONREDUNDANT_SETS
    from controller.compiled import fast
    from controller.scenario import load_scenario

    calls = fast.control_calls
    base = _paper_scenario(duration)
    text = scenario_to_toml(base)
    cases = {}
    for S in NONREDUNDANT_SETS:
        act = "[" + ",".join(f'"{j}"' for j in S.joints) + "]"
        scn = load_scenario(text, f"bench {S.name}", [f"control.actuated={act}"])
        law = ASCLaw(scn)
        fl = fast.FastLaw(law)
        ts = np.linspace(0.0, scn.trajectory.duration, 20001)
        q, dq, _ = law.plan.joints(ts)
        args = (ts, np.ascontiguousarray(q), np.ascontiguousarray(dq), fl.params, fl.windows,
                np.array([3, 4, 5, 3, 4, 5, 0, 1, 2], np.int64), np.zeros(3), fl.buf,
                np.zeros(20), np.full(3, np.inf))  # fmt: skip
        calls(*args)
        cases[S.name] = (scn, law, args)
    ns = {k: math.inf for k in cases}
    for _ in range(7):
        for k, (_, _, args) in cases.items():
            t0 = time.perf_counter()
            calls(*args)
            ns[k] = min(ns[k], 1e9 * (time.perf_counter() - t0) / len(args[0]))
    from experiments.sim.simulate import run_mujoco

    rates: dict[str, list[float]] = {k: [] for k in cases}
    done: dict[str, bool] = {}
    for _ in range(repeat):
        for k, (scn, law, _) in cases.items():
            timing: dict[str, float] = {}
            r = run_mujoco(scn, law, record_dt=scn.trajectory.duration, timing=timing)
            rates[k].append(timing["steps"] / timing["wall_s"])
            done[k] = r.completed
    med = {k: statistics.median(v) for k, v in rates.items()}
    return {"kernel_ns_per_call": ns, "steps_per_s": med, "completed": done,
            "ratio_to_L1-L2-R1": {k: paired(v, rates["L1-L2-R1"]) for k, v in rates.items()},
            "spread": {k: _stats(v) for k, v in rates.items()}}  # fmt: skip


def video_cost(duration: float = 2.0) -> float | None:
    """Wall seconds of experiments.output.video.write_video per simulated second (a MuJoCo
    run of the paper scenario over its first `duration` s), or None without an offscreen
    OpenGL backend."""
    from controller.errors import TestbedError as _E
    from experiments.output import video
    from experiments.sim.simulate import run_mujoco

    video.prepare()
    try:
        video.check_video_backend()
    except _E:
        return None
    r = run_mujoco(_paper_scenario(duration))
    with tempfile.TemporaryDirectory(prefix="asc-bench-video-") as tmp:
        t0 = time.perf_counter()
        video.write_video(r, Path(tmp) / "video.mp4")
        return (time.perf_counter() - t0) / duration


def sweep_wall(folder: Path) -> tuple[float | None, int | None, str]:
    """(d): wall time of the default sweep, s, its number of runs, and a note."""
    try:
        from experiments.commands.sweep import run_sweep
        from experiments.commands.sweep_spec import default_sweep
    except ImportError as exc:
        return None, None, f"sweep not measured: {exc}"
    sweep = default_sweep()
    t0 = time.perf_counter()
    outcome = run_sweep(sweep, folder, progress=False)
    wall = time.perf_counter() - t0
    note = "default sweep, default workers"
    if not outcome.all_completed:
        note += "; some runs did not complete"
    return wall, len(sweep.runs), note


def sweep_scaling(
    sizes: tuple[int, ...] = (4, 8, 16), workers: tuple[int, ...] = (1, 2)
) -> list[dict[str, float]]:
    """Wall time of sweeps of n runs (F0* evenly from 50 N to 200 N on the paper scenario,
    all of which complete; recordings on, figures off) for each number of workers, s."""
    from experiments.commands.sweep import run_sweep
    from experiments.commands.sweep_spec import build_sweep

    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            F0s = [float(x) for x in np.round(np.linspace(50.0, 200.0, n), 6)]
            spec = build_sweep(None, "<paper scenario>", [], F0s, [], {}, f"<scaling {n}>")
            for w in workers:
                t0 = time.perf_counter()
                res = run_sweep(spec, Path(tmp) / f"n{n}_w{w}", workers=w, figures=False,
                                progress=False)
                wall = time.perf_counter() - t0
                out.append({"n_runs": n, "workers": w, "wall_s": wall,
                            "per_run_s": wall / n, "all_completed": res.all_completed})
    return out


EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def controller_speeds(repeat: int = 1, duration: float | None = None) -> dict[str, object]:
    """Controllers of the contract at 1 kHz on the paper scenario (RK4, 0.25 ms), each the
    paper's law of examples/ with 2 samples recorded, over bare mj_step steps/s measured
    beside it: the C library on the native path (built with cc into a temporary folder; None
    without a compiler), the Python controller in the Python loop, and the ZeroMQ lockstep's
    round trips per second (an echo client on ipc://)."""
    from experiments.sim.contract_run import run_contract

    scn = _paper_scenario(duration)
    T = scn.trajectory.duration
    k1 = replace(scn, control=replace(scn.control, rate_hz=1000.0))
    law = ASCLaw(scn)
    out: dict[str, object] = {}
    with tempfile.TemporaryDirectory(prefix="asc-bench-c-") as tmp:
        lib = None
        try:
            from experiments.commands.build_controller import build_controller

            lib = build_controller(EXAMPLES / "paper-law-c" / "paper_law.c",
                                   Path(tmp) / "libpaper_law.so", quiet=True)  # fmt: skip
        except TestbedError as exc:
            out["c_note"] = f"not measured: {exc}"
        py = replace(k1, control=replace(k1.control, controller=str(
            EXAMPLES / "paper-law-python" / "paper_law.py") + ":PaperLaw"))  # fmt: skip
        c_rates, py_rates, bare = [], [], []
        for _ in range(repeat):
            bare.append(bare_steps_per_s(scn, law))
            if lib is not None:
                from experiments.plugins.c_native import run_c_native

                cs = replace(k1, control=replace(k1.control, controller=str(lib)))
                timing: dict[str, float] = {}
                run_c_native(cs, record_dt=T, timing=timing)
                c_rates.append(timing["steps"] / timing["wall_s"])
                out["c_native"] = bool(timing.get("native", 0.0))
            timing = {}
            run_contract(py, record_dt=T, timing=timing)
            py_rates.append(timing["steps"] / timing["wall_s"])
    out["bare_steps_per_s"] = statistics.median(bare)
    out["c_1khz_steps_per_s"] = statistics.median(c_rates) if c_rates else None
    out["c_1khz_ratio"] = paired(c_rates, bare) if c_rates else None
    out["python_1khz_steps_per_s"] = statistics.median(py_rates)
    out["python_1khz_ratio"] = paired(py_rates, bare)
    try:
        from experiments.plugins.zmq_link import zmq_ticks_per_second

        out["zmq_ticks_per_s"] = zmq_ticks_per_second()
    except ImportError as exc:
        out["zmq_ticks_per_s"] = None
        out["zmq_note"] = f"not measured: {exc}"
    return out


GRASP_SECONDS = 3.0
"""Simulated seconds of the paper motion the grasp's speed is measured on (its first 3 s, up
to the ASC; 30,000 steps of the friction model's 0.1 ms)."""


def grasp_speeds(repeat: int = 1, duration: float | None = None) -> dict[str, float]:
    """The frictional grasp ([grasp] model = "friction", its own 0.1 ms step) beside the
    weld model (0.25 ms): bare mj_step and closed-loop steps/s of each, and what a user pays,
    simulated seconds per wall second of the closed loop; ``seconds`` the simulated seconds.
    The friction model's "bare" step (the torques of t = 0 held) lets the object slide, which
    costs MuJoCo's solver more than the held grasp of the closed loop: its ratio is above 1
    (docs/grasp.md), not a measure of the loop's overhead."""
    from controller.scenario import load_scenario

    T = min(GRASP_SECONDS, duration) if duration else GRASP_SECONDS
    out: dict[str, float] = {"seconds": T}
    for name, ov in (("weld", []), ("friction", ['grasp.model="friction"'])):
        scn = load_scenario(overrides=[*ov, f"trajectory.duration={T!r}"])
        law = ASCLaw(scn)
        a, b = [], []
        for _ in range(repeat):  # back to back, for the paired ratio
            a.append(bare_steps_per_s(scn, law))
            b.append(testbed_steps_per_s(scn, law))
        out[f"{name}_bare_steps_per_s"] = statistics.median(a)
        out[f"{name}_steps_per_s"] = statistics.median(b)
        out[f"{name}_ratio"] = paired(b, a)
        out[f"{name}_sim_s_per_wall_s"] = statistics.median(b) * scn.sim.timestep
        out[f"{name}_timestep_s"] = scn.sim.timestep
    return out


MECHANISM_SECONDS = 0.5
"""Simulated seconds of the paper motion (from t = 2.5 s, through the ASC's approach) the
numerical route's speed is measured on."""


def mechanism_speeds(repeat: int = 1) -> dict[str, float]:
    """The numerical route (experiments/mechanism: the law from MuJoCo's own functions in a
    Python loop, docs/mechanisms.md) on the paper pair's MJCF against the analytic route's
    compiled law (run_mujoco) on the same 0.5 s of the paper motion: closed-loop steps/s."""
    import numpy as np

    from controller.scenario import load_scenario
    from experiments.mechanism.model import load_mechanism
    from experiments.mechanism.route import Plan
    from experiments.mechanism.run import run_mechanism
    from experiments.sim.model import PAPER_MODEL_PATH

    sc = load_scenario()
    tr = sc.trajectory
    start = tuple(np.asarray(tr.start) + 2.5 * np.asarray(tr.velocity))
    mech = load_mechanism(PAPER_MODEL_PATH, task_site="P")
    plan = Plan(start, tr.velocity, MECHANISM_SECONDS)
    n = int(round(MECHANISM_SECONDS / mech.model.opt.timestep))
    ana_sc = load_scenario(overrides=[f"trajectory.duration={2.5 + MECHANISM_SECONDS!r}"])
    num, ana = [], []
    for _ in range(repeat):  # back to back, for the paired ratio
        ana.append(testbed_steps_per_s(ana_sc, ASCLaw(ana_sc)))
        t0 = time.perf_counter()
        run_mechanism(mech, plan, "paper", 50.0)
        num.append(n / (time.perf_counter() - t0))
    return {"numerical_steps_per_s": statistics.median(num),
            "analytic_steps_per_s": statistics.median(ana), "ratio": paired(num, ana)}


def _stats(xs: list[float]) -> dict[str, float | None]:
    if not xs:
        return {"median": None, "min": None, "max": None}
    return {"median": statistics.median(xs), "min": min(xs), "max": max(xs)}


def machine() -> dict[str, object]:
    """Where the numbers were taken."""
    import mujoco

    from controller.compiled import fast

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    info: dict[str, object] = {
        "cpu": cpu,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "numba": fast.numba.__version__ if fast.AVAILABLE else None,
    }
    return info


def run_bench(
    repeat: int = 3,
    sweep: bool = True,
    duration: float | None = None,
    python_law: bool = False,
    video: bool = False,
    method_duration: float | None = None,
) -> dict[str, object]:
    """All measurements; returns the JSON-ready report (see the module docstring)."""
    from controller.compiled import fast

    if repeat < 1:
        raise TestbedError(f"--repeat must be ≥ 1, got {repeat}")
    method_s = method_motion_seconds(duration, method_duration)  # bad input before any run
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    first_call_s = fast.compile_seconds()
    scn = _paper_scenario(duration)
    law = ASCLaw(scn)
    bare, bed, slow, logs, pycb = [], [], [], [], []
    walls: list[float] = []
    n_runs, sweep_note = None, "not measured (--no-sweep)"
    with tempfile.TemporaryDirectory(prefix="asc-bench-") as tmp:
        # warm-up: rerun's import and first stream are paid once per process
        logging_overhead(_paper_scenario(0.05), ASCLaw(_paper_scenario(0.05)),
                         Path(tmp) / "warmup")  # fmt: skip
        for i in range(repeat):  # (b) and the whole run right after their bare (a)
            a = bare_steps_per_s(scn, law)
            b = testbed_steps_per_s(scn, law)
            bare.append(a)
            bed.append(b)
            logs.append(logging_overhead(scn, law, Path(tmp) / f"log{i}"))
            pycb.append(testbed_steps_per_s(scn, law, native=False))
            if python_law:
                slow.append(testbed_steps_per_s(scn, law, fast=False))
        if sweep:
            for i in range(repeat):
                w, n_runs, sweep_note = sweep_wall(Path(tmp) / f"sweep{i}")
                if w is None:
                    break
                walls.append(w)
    a_med, b_med = statistics.median(bare), statistics.median(bed)
    scn_1k = replace(scn, control=replace(scn.control, rate_hz=1000.0))
    warm = _paper_scenario(0.05)
    testbed_steps_per_s(replace(warm, control=replace(warm.control, rate_hz=1000.0)),
                        ASCLaw(replace(warm, control=replace(warm.control, rate_hz=1000.0))))
    khz_bare, khz, khz_e2e, khz_roll, mons, verd = [], [], [], [], [], []
    with tempfile.TemporaryDirectory(prefix="asc-bench-1khz-") as tmp:
        for i in range(repeat):  # both baselines beside the 1 kHz runs, for paired ratios
            khz_bare.append(bare_steps_per_s(scn, law))
            mons.append(monitor_cost(scn, law))  # over this bare step
            verd.append(verdict_cost(scn, law))  # likewise
            khz_roll.append(rollout_steps_per_s(scn, law))
            khz.append(testbed_steps_per_s(scn_1k, ASCLaw(scn_1k)))
            # the whole run as `asc-testbed run` makes it, at 1 kHz
            whole = logging_overhead(scn_1k, ASCLaw(scn_1k), Path(tmp) / f"k{i}")
            khz_e2e.append(whole["steps"] / whole["run_wall_s"])
    roll_med = statistics.median(khz_roll)
    video_s = video_cost() if video else None
    methods = method_ratios(repeat, method_s)  # 3 at the default: a median of 2 is their mean
    controllers = controller_speeds(1 if repeat < 3 else 2, duration)
    grasp = grasp_speeds(1 if repeat < 3 else 2, duration)
    mechanism = mechanism_speeds(1)
    lf = [x["fraction"] for x in logs]
    e2e = [x["steps"] / x["run_wall_s"] for x in logs]
    report: dict[str, object] = {
        "bare_steps_per_s": a_med,
        "testbed_steps_per_s": b_med,
        "ratio": paired(bed, bare),
        "logging_overhead_fraction": statistics.median(lf),
        "output_overhead_fraction": statistics.median([x["output_fraction"] for x in logs]),
        "sweep_wall_s": statistics.median(walls) if walls else None,
        "n_runs": n_runs if walls else None,
        "cores": os.cpu_count(),
        "repeat": repeat,
        "steps_per_run": int(round(scn.trajectory.duration / scn.sim.timestep)),
        "duration_s": scn.trajectory.duration,
        "spread": {
            "bare_steps_per_s": _stats(bare),
            "testbed_steps_per_s": _stats(bed),
            "ratio": _stats([b / a for b, a in zip(bed, bare, strict=True)]),
            "logging_overhead_fraction": _stats(lf),
            "sweep_wall_s": _stats(walls),
            "bare_1khz_steps_per_s": _stats(khz_bare),
            "rollout_steps_per_s": _stats(khz_roll),
            "end_to_end_1khz_ratio": _stats([e / a for e, a in zip(khz_e2e, khz_bare,
                                                                   strict=True)]),
        },
        "method_ratios": {m: v["ratio"] for m, v in methods.items()},
        "method_end_to_end_ratios": {m: v["end_to_end_ratio"] for m, v in methods.items()},
        "method_steps_per_s": methods,
        "method_motion_s": method_s,
        "controllers": controllers,
        "grasp": grasp,
        "mechanism": mechanism,
        "end_to_end_ratio": paired(e2e, bare),
        "bare_1khz_steps_per_s": statistics.median(khz_bare),
        "realtime_1khz_steps_per_s": statistics.median(khz),
        "realtime_1khz_ratio": paired(khz, khz_bare),
        "rollout_steps_per_s": roll_med,
        "end_to_end_1khz_steps_per_s": statistics.median(khz_e2e),
        "end_to_end_1khz_ratio": paired(khz_e2e, khz_bare),
        "end_to_end_1khz_ratio_rollout": paired(khz_e2e, khz_roll),
        "method_ratios_rollout": {m: v["ratio_rollout"] for m, v in methods.items()},
        "method_end_to_end_ratios_rollout": {m: v["end_to_end_ratio_rollout"]
                                             for m, v in methods.items()},
        "method_end_to_end_over_method": {m: v["end_to_end_over_method"]
                                          for m, v in methods.items()},
        "method_law_us_per_call": {m: v["law_us_per_call"] for m, v in methods.items()},
        "method_limits": {m: v["limit"] for m, v in methods.items()},
        "method_limits_rollout": {m: v["limit_rollout"] for m, v in methods.items()},
        "kernel_python_callback_steps_per_s": statistics.median(pycb),
        "kernel_python_callback_ratio": paired(pycb, bare),
        "python_law_steps_per_s": statistics.median(slow) if slow else None,
        "python_law_ratio": paired(slow, bare) if slow else None,
        "logging_breakdown_s": {
            k: statistics.median([x[k] for x in logs]) if logs[0][k] is not None else None
            for k in ("run_wall_s", "sample_s", "result_s", "write_run_s", "write_recording_s",
                      "write_outputs_s")
        },
        "sweep_note": sweep_note,
        "kernel_first_call_s": first_call_s,
        "monitor_us_per_step": statistics.median(mons),
        "monitor_fraction_of_step": statistics.median(
            m * 1e-6 * a for m, a in zip(mons, khz_bare, strict=True)),
        "verdict_us_per_step": statistics.median(verd),
        "verdict_fraction_of_step": statistics.median(
            v * 1e-6 * a for v, a in zip(verd, khz_bare, strict=True)),
        "video_s_per_simulated_s": video_s,
        "windows_s": law.windows,
        "machine": machine(),
        "load_average": {"start": list(load0), "end": list(os.getloadavg())},
        "bench_wall_s": time.perf_counter() - t0,
    }
    return report


def format_report(r: dict) -> str:
    """The human-readable table."""
    sp = r["spread"]

    def row(label: str, key: str, fmt: str) -> str:
        s = sp[key]
        if s["median"] is None:
            return f"{label:34s} {'-':>12s}"
        return (
            f"{label:34s} {format(s['median'], fmt):>12s} "
            f"{format(s['min'], fmt):>12s} {format(s['max'], fmt):>12s}"
        )

    m = r["machine"]
    lines = [
        f"asc-testbed bench: paper scenario, {r['duration_s']:g} s = {r['steps_per_run']} steps "
        f"(RK4), {r['repeat']} repeat(s), {r['cores']} cores, {m['cpu']}",
        f"{'':34s} {'median':>12s} {'min':>12s} {'max':>12s}",
        row("(a) bare mj_step steps/s", "bare_steps_per_s", ",.0f"),
        row("(b) closed-loop testbed steps/s", "testbed_steps_per_s", ",.0f"),
        row("ratio (b)/(a) (target >= 0.5)", "ratio", ".3f"),
        row("(c) rerun logging (fraction)", "logging_overhead_fraction", ".3f"),
        row("(d) default sweep wall, s", "sweep_wall_s", ".2f"),
    ]
    lines.append(
        f"controller at 1 kHz (zero-order hold, one law call per 4 steps): "
        f"{r['realtime_1khz_steps_per_s']:,.0f} steps/s, ratio {r['realtime_1khz_ratio']:.3f}"
    )
    lines.append(
        f"kernel from a Python callback (native=False): "
        f"{r['kernel_python_callback_steps_per_s']:,.0f} steps/s, ratio "
        f"{r['kernel_python_callback_ratio']:.3f}"
    )
    if r["python_law_steps_per_s"] is not None:
        lines.append(
            f"python law in the callback (fast=False): {r['python_law_steps_per_s']:,.0f} "
            f"steps/s, ratio {r['python_law_ratio']:.3f}"
        )
    lines.append(
        f"methods (each its own law in the callback, {r['method_motion_s']:g} s motion "
        + ("through the ASC" if r["method_motion_s"] > METHOD_MOTION_ASC_S else
           f"short of its ASC at {METHOD_MOTION_ASC_S:g} s") + "), steps/s "
        "over bare: " + ", ".join(f"{m} {v:.3f}" for m, v in r["method_ratios"].items())
    )
    lines.append(
        "methods, the whole run over bare: "
        + ", ".join(f"{m} {v:.3f}" for m, v in r["method_end_to_end_ratios"].items())
    )
    fmt3 = (lambda v: "-" if v is None else f"{v:.3f}")  # noqa: E731
    lines.append(f"{'method':12s} {'law µs':>7s} {'method':>7s} {'e2e':>7s} {'e2e/meth':>8s} "
                 f"{'limit':>7s} | rollout: {'method':>7s} {'e2e':>7s} {'limit':>7s}")  # fmt: skip
    for m, v in r["method_steps_per_s"].items():
        us = v["law_us_per_call"]
        lines.append(
            f"{m:12s} {'-' if us is None else format(us, '.2f'):>7s} {fmt3(v['ratio']):>7s} "
            f"{fmt3(v['end_to_end_ratio']):>7s} {fmt3(v['end_to_end_over_method']):>8s} "
            f"{fmt3(v['limit']):>7s} |          {fmt3(v['ratio_rollout']):>7s} "
            f"{fmt3(v['end_to_end_ratio_rollout']):>7s} {fmt3(v['limit_rollout']):>7s}"
        )
    lines.append(
        f"paper at 1 kHz, the whole run over bare ({r['bare_1khz_steps_per_s']:,.0f} steps/s "
        f"beside it): {r['end_to_end_1khz_ratio']:.3f} (over "
        f"mujoco.rollout, {r['rollout_steps_per_s']:,.0f} steps/s: "
        f"{r['end_to_end_1khz_ratio_rollout']:.3f})"
    )
    c = r["controllers"]
    fmt = (lambda v, f: "-" if v is None else format(v, f))  # noqa: E731
    lines.append(
        f"controllers of the contract at 1 kHz, steps/s over bare: C (native) "
        f"{fmt(c['c_1khz_ratio'], '.3f')}, Python {c['python_1khz_ratio']:.3f}; ZeroMQ "
        f"lockstep {fmt(c['zmq_ticks_per_s'], ',.0f')} ticks/s"
    )
    g = r["grasp"]
    lines.append(
        f"grasp (paper motion's first {g['seconds']:g} s): weld {g['weld_steps_per_s']:,.0f} "
        f"steps/s at {1e3 * g['weld_timestep_s']:g} ms ({g['weld_ratio']:.3f} of its bare "
        f"step, {g['weld_sim_s_per_wall_s']:.2f} simulated s per s); friction "
        f"{g['friction_steps_per_s']:,.0f} steps/s at {1e3 * g['friction_timestep_s']:g} ms "
        f"({g['friction_ratio']:.3f}: its bare step slides, slower; "
        f"{g['friction_sim_s_per_wall_s']:.2f} simulated s per s)"
    )
    mc = r["mechanism"]
    lines.append(
        f"numerical route (a mechanism from MJCF, the paper pair's file, Python loop): "
        f"{mc['numerical_steps_per_s']:,.0f} steps/s against the analytic route's "
        f"{mc['analytic_steps_per_s']:,.0f} ({mc['ratio']:.3f})"
    )
    lines.append(
        f"end to end (run with samples every 1 ms, result, run folder, recording) over bare: "
        f"{r['end_to_end_ratio']:.3f}"
    )
    lb = r["logging_breakdown_s"]
    rec = lb["write_recording_s"]
    lines.append(
        f"logging (median, s): samples {lb['sample_s']:.3f}, result {lb['result_s']:.3f}, "
        f"write_run {lb['write_run_s']:.3f}, recording "
        f"{'-' if rec is None else format(rec, '.3f')}, both as run writes them (the CSV "
        f"beside the recording) {lb['write_outputs_s']:.3f} of a {lb['run_wall_s']:.3f} s "
        f"run; all outputs together {r['output_overhead_fraction']:.3f} of it"
    )
    sweep_runs = "" if r["n_runs"] is None else f", {r['n_runs']} runs"
    lines.append(f"sweep: {r['sweep_note']}{sweep_runs}")
    lines.append(
        f"per-step verdict (health check and ASC monitor): {r['verdict_us_per_step']:.2f} µs "
        f"per step in the compiled loops, {100 * r['verdict_fraction_of_step']:.1f} % of a "
        f"bare step; the monitor called from Python (the Python drivers' way) "
        f"{r['monitor_us_per_step']:.2f} µs, {100 * r['monitor_fraction_of_step']:.1f} %"
    )
    v = r["video_s_per_simulated_s"]
    if v is not None:
        lines.append(f"video (640 x 360, 30 fps): {v:.2f} s of wall per simulated second")
    la = r["load_average"]
    lines.append(
        f"kernel first call {r['kernel_first_call_s']:.2f} s; load average "
        f"{la['start'][0]:.2f} -> {la['end'][0]:.2f}; bench wall {r['bench_wall_s']:.1f} s"
    )
    return "\n".join(lines)


def _profile(duration: float | None, fast: bool) -> int:
    try:
        from pyinstrument import Profiler
    except ImportError:
        raise TestbedError(
            "--profile needs pyinstrument: pip install -c constraints.txt -e '.[bench]'"
        ) from None
    from experiments.sim.simulate import run_mujoco

    scn = _paper_scenario(duration)
    law = ASCLaw(scn)
    from controller.compiled import fast as fastmod

    fastmod.compile_seconds()
    prof = Profiler(interval=0.0005)
    prof.start()
    run_mujoco(scn, law, fast=fast)
    prof.stop()
    print(prof.output_text(unicode=True, color=False, show_all=False))
    return 0


def add_bench_parser(sub) -> argparse.ArgumentParser:
    """Add the ``bench`` subcommand to the CLI's subparsers."""
    p = sub.add_parser("bench", help="measure steps/s, callback cost, logging and sweep time")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--repeat", type=int, default=3,
                   help="repeats of the measurements (3; the controllers and the grasp run "
                        "2 times at 3 or more, else once)")  # fmt: skip
    p.add_argument(
        "--sweep",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="time the default sweep (default: yes)",
    )
    p.add_argument(
        "--duration", type=float, default=None,
        help="simulated seconds per run (default 10; also cuts the method motion and the "
             "grasp's 3 s where shorter)"
    )
    p.add_argument(
        "--method-duration", type=float, default=None,
        help="simulated seconds of each method's motion (method_ratios; default 1.4, at most "
             f"{METHOD_MOTION_MAX_S:g}: the paper motion from 2.5 s on)",
    )
    p.add_argument(
        "--python-law",
        action="store_true",
        help="also time the closed loop with the Python law in the callback (fast=False)",
    )
    p.add_argument(
        "--video",
        action="store_true",
        help="also time the video writer (s of wall per simulated second; needs offscreen GL)",
    )
    p.add_argument(
        "--sets",
        action="store_true",
        help="instead: every 3-joint set's kernel ns/call and closed-loop steps/s",
    )
    p.add_argument(
        "--scaling",
        action="store_true",
        help="instead: sweep wall time for 4, 8, 16 runs with 1 and 2 workers",
    )
    p.add_argument(
        "--profile",
        choices=["fast", "python"],
        default=None,
        help="instead: profile one default-recording run with pyinstrument ([bench] extra)",
    )
    p.set_defaults(func=cmd_bench)
    return p


def cmd_bench(args: argparse.Namespace) -> int:
    """Run the benchmark and print the table (or JSON)."""
    if args.video:  # before mujoco is imported: it picks its OpenGL backend then
        from experiments.output.video import prepare

        prepare()
    if args.profile is not None:
        return _profile(args.duration, args.profile == "fast")
    if args.sets:
        r = set_speeds(args.repeat, args.duration)
        if args.json:
            print(json.dumps(r, indent=2))
            return 0
        print(f"{'set':9s} {'kernel ns/call':>15s} {'steps/s':>9s} {'min-max':>15s} "
              f"{'vs L1-L2-R1':>12s}")  # fmt: skip
        for k, v in r["steps_per_s"].items():
            sp = r["spread"][k]
            print(f"{k:9s} {r['kernel_ns_per_call'][k]:15.0f} {v:9,.0f} "
                  f"{sp['min']:7,.0f}-{sp['max']:<7,.0f} {r['ratio_to_L1-L2-R1'][k]:12.3f}")
        return 0
    if args.scaling:
        rows = sweep_scaling()
        if args.json:
            print(json.dumps({"sweep_scaling": rows, "cores": os.cpu_count(),
                              "load_average_end": list(os.getloadavg())}, indent=2))
        else:
            print(f"{'runs':>5s} {'workers':>8s} {'wall s':>8s} {'s/run':>7s}")
            for r in rows:
                print(f"{r['n_runs']:5d} {r['workers']:8d} {r['wall_s']:8.1f} "
                      f"{r['per_run_s']:7.2f}")
        return 0
    r = run_bench(args.repeat, args.sweep, args.duration, args.python_law, args.video,
                  args.method_duration)
    if args.json:
        print(json.dumps(r, indent=2))
    else:
        print(format_report(r))
    sys.stdout.flush()
    return 0
