"""The built-in methods' compiled run loop (experiments/sim/native_loop.py) against today's
driver, the Python loop around the native callback (run_mujoco(..., native_loop=False)),
which itself is checked against the Python law in tests/test_fast.py and
tests/test_compiled_methods.py.

The two loops make the same calls into MuJoCo and the kernel in the same order, so every
comparison here is exact (np.testing.assert_array_equal on every column, == on the summary
and the error text): scenarios beyond the paper's (every method with a kernel, another pose,
other masses, another actuation set, the controller clock with a delay and sensor noise,
Euler) and every way a run stops (a law error at a sample and after a step, an uncovered
crossing, a MuJoCo warning, leaving the workspace). Threads: runs on a thread pool give the
results of the same runs alone, bit for bit, also beside a Python-callback run that holds
the run lock's exclusive side.
"""

from __future__ import annotations

import json
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from conftest import from_time

from controller.scenario import load_scenario
from experiments.sim import native_loop
from experiments.sim.simulate import run_mujoco

pytestmark = pytest.mark.skipif(not native_loop.available(), reason="no numba or libmujoco")

MOTION = ("trajectory.start=[0.2622, 0.1018, 0.125]", "trajectory.duration=1.4")
"""The 1.4 s motion through the ASC of L1-L2-R1 at 0.538 s (experiments/commands/bench.py)."""


def _plain(x):
    """The summary with NaN made comparable (NaN != NaN under ==)."""
    return json.loads(json.dumps(x, default=str).replace("NaN", '"nan"'))


def assert_same(a, b) -> None:
    """Every column, the summary and the verdict of two RunResults, exactly."""
    ca, cb = a.columns(), b.columns()
    assert list(ca) == list(cb)
    for k in ca:
        np.testing.assert_array_equal(ca[k], cb[k], err_msg=k)
    assert (a.completed, a.error) == (b.completed, b.error)
    assert _plain(a.summary()) == _plain(b.summary())


def _both(overrides, **kw):
    sc = load_scenario(overrides=list(overrides))
    ta: dict[str, float] = {}
    a = run_mujoco(sc, timing=ta, **kw)
    assert ta["native_loop"] == 1.0  # the compiled loop drove it
    tb: dict[str, float] = {}
    b = run_mujoco(sc, native_loop=False, timing=tb, **kw)
    assert tb["native_loop"] == 0.0
    return a, b


METHODS = ["paper", "none", "consistent", "optimal", "lqr", "switch"]


@pytest.mark.parametrize("method", METHODS)
def test_every_method_through_the_asc_equals_the_python_loop(method):
    a, b = _both((*MOTION, f"control.method={method}"))
    if method == "none":  # no neighbourhood: stopped at the crossing (0.538 s)
        assert "crossed the ASC of L1-L2-R1 at t = 0.5380 s" in a.error, a.error
    else:
        assert a.completed, a.error
        assert len(a.t) == 1401
    assert_same(a, b)


def test_redundant_on_four_motors_equals_the_python_loop():
    a, b = _both((*MOTION, "control.method=redundant", 'control.actuated=["L1", "L2", "R1", "R2"]'))
    assert a.completed, a.error
    assert_same(a, b)


SCENARIOS = {
    "paper_whole_run": (),
    "masses": (*MOTION, "plant.m3=0.66", "plant.m1=0.45", "plant.m2=0.36"),
    # at this pose the set's crossing (0.29 s) falls outside its neighbourhood: stopped there
    "pose_set_L1_R1_R2": ("trajectory.start=[0.2, 0.15, 0.1]", "trajectory.duration=2.0",
                          'control.actuated=["L1", "R1", "R2"]'),
    "clock_1kHz": (*MOTION, "control.rate_hz=1000"),
    "clock_delay_noise": (*MOTION, "control.rate_hz=500", "control.delay_s=0.003",
                          "sensors.position_noise_rad=1e-4", "sensors.seed=3"),
    "euler_record_2ms": (*MOTION, "sim.integrator=Euler"),
}


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_scenarios_beyond_the_papers_equal_the_python_loop(name):
    kw = {"record_dt": 0.002} if name.startswith("euler") else {}
    a, b = _both(SCENARIOS[name], **kw)
    if "set" in name:
        assert "crossed the ASC of L1-R1-R2 at t = 0.29" in a.error, a.error
    else:
        assert a.completed, a.error
    assert_same(a, b)


STOPS = {  # (the coarse timesteps with the weld solref MuJoCo's refsafe gave them before it
    # became a rule of the scenario, 2 timesteps: the same runs)
    # the law fails at the sample forward of step 1 (no "stopped at" suffix) ...
    "law_error_at_a_sample": (("control.kp=1e9", "control.kd=1e6", "trajectory.duration=0.3"),
                              "arm L is out of reach at t = 0.0004 s"),
    # ... and between samples, with MuJoCo's warning named
    "law_error_after_a_warning": (("control.kp=1e11", "control.kd=0", "sim.timestep=0.004",
                                   "sim.solref=[0.008, 1.0]", "plant.torque_limit=1e20",
                                   "trajectory.duration=0.5"),
                                  "MuJoCo warned first: Nan, Inf or huge value in CTRL"),
    "uncovered_crossing": (("control.kp=1e8", "control.kd=0", "sim.integrator=Euler",
                            "sim.timestep=0.001", "sim.solref=[0.002, 1.0]",
                            "plant.torque_limit=1e4", "trajectory.duration=0.5"),
                           "the chain crossed the ASC of L1-L2-R1 at t = 0.0054 s"),
    "mujoco_warning": (("control.method=none", "control.kp=1e14", "control.kd=0",
                        "sim.timestep=0.001", "sim.solref=[0.002, 1.0]",
                        "plant.torque_limit=1e20", "trajectory.duration=0.5"),
                       "MuJoCo warning mjWARN_BADCTRL at t = 0.0010 s: Nan, Inf or huge value"),
    "workspace": (("control.kp=1e8", "control.kd=0", "sim.timestep=0.004",
                   "sim.solref=[0.008, 1.0]", "plant.torque_limit=1e12",
                   "trajectory.duration=0.5"),
                  "the object left the workspace (|P| > 2.0 m) at t = 0.0080 s"),
    "workspace_on_a_clock": (("control.kp=1e8", "control.kd=0", "sim.timestep=0.004",
                              "sim.solref=[0.008, 1.0]", "control.rate_hz=125",
                              "plant.torque_limit=1e12", "trajectory.duration=0.5"), None),
}


@pytest.mark.parametrize("name", list(STOPS))
def test_every_stop_gives_the_same_error_and_columns(name):
    overrides, text = STOPS[name]
    a, b = _both(overrides)
    assert not a.completed
    if text is not None:
        assert text in a.error, a.error
    assert_same(a, b)


def _run(overrides):
    return run_mujoco(load_scenario(overrides=list(overrides)))


def test_threads_give_the_results_of_the_runs_alone():
    jobs = [(*MOTION,), (*MOTION, "control.rate_hz=1000"), (*MOTION, "control.method=lqr"),
            (*MOTION, "plant.m3=0.54"), (*MOTION, "control.method=switch")]  # fmt: skip
    alone = [_run(j) for j in jobs]
    with ThreadPoolExecutor(max_workers=3) as pool:
        got = list(pool.map(_run, jobs))
    for a, b in zip(got, alone, strict=True):
        assert_same(a, b)


def test_a_python_callback_run_beside_compiled_loops():
    """fast=False holds the run lock's exclusive side (its Python callback is
    process-global): the compiled loops wait for it and it for them; nobody drives another
    run's arms."""
    sc = load_scenario(overrides=list(MOTION))
    short = load_scenario(overrides=[*MOTION[:1], "trajectory.duration=0.3"])
    alone = run_mujoco(sc), run_mujoco(short, fast=False)
    got: dict[str, object] = {}

    def go(name, fn):
        got[name] = fn()

    threads = [threading.Thread(target=go, args=("a", lambda: run_mujoco(sc))),
               threading.Thread(target=go, args=("p", lambda: run_mujoco(short, fast=False))),
               threading.Thread(target=go, args=("b", lambda: run_mujoco(sc)))]  # fmt: skip
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert_same(got["a"], alone[0])
    assert_same(got["b"], alone[0])
    assert_same(got["p"], alone[1])


def test_the_frictional_setup_forwards_under_the_run_lock(monkeypatch):
    """The frictional grasp's setup forwards MuJoCo (the fingers settled), which calls
    mjcb_control: it holds the run lock's shared side, so that no Python callback of another
    thread's run (the exclusive side) is installed meanwhile (a review drove one with the
    frictional run's mjData: its torques, peaks and law calls changed)."""
    from experiments.sim import gripper
    from experiments.sim.model import RUN_LOCK

    seen = []
    settle = gripper.settle_fingers

    def watched(model, data, *a, **kw):
        seen.append((RUN_LOCK._shared, RUN_LOCK._exclusive))
        return settle(model, data, *a, **kw)

    monkeypatch.setattr(gripper, "settle_fingers", watched)
    run_mujoco(load_scenario(overrides=['grasp.model="friction"', "trajectory.duration=0.01"]))
    assert seen and all(n >= 1 and not ex for n, ex in seen), seen


def test_the_callback_table_frees_its_slots():
    from controller.compiled import native

    _run((*MOTION[:1], "trajectory.duration=0.05"))
    used = [native._TABLE[1 + 2 * i] for i in range(native._TABLE[0])]
    assert all(u == 0 for u in used)
    import mujoco  # the last loop out leaves MuJoCo's process-global hooks empty

    assert mujoco.get_mjcb_control() is None and mujoco.get_mju_user_warning() is None


def test_the_study_engine_on_threads_writes_the_files_of_the_process_pool(tmp_path):
    """execute(executor="thread") against executor="process", 2 workers: every file of every
    run folder byte-identical (provenance.json records the process, and is left out)."""
    from experiments.commands.study import execute, threads_apply
    from experiments.commands.sweep_spec import RunSpec

    sets = [("control.rate_hz=1000",), ("control.method=lqr", "plant.m2=0.44"),
            ("control.method=none", "trajectory.duration=0.7"),
            ('grasp.model="friction"', "trajectory.duration=0.2")]  # fmt: skip
    specs = [RunSpec(f"r{i}", s, {}, load_scenario(overrides=[*MOTION[:1],
                     "trajectory.duration=0.3", *s])) for i, s in enumerate(sets)]  # fmt: skip
    assert all(threads_apply(s) for s in specs)
    out = {}
    for ex in ("thread", "process"):
        root = tmp_path / ex
        res = execute(specs, root, workers=2, executor=ex, record=False, progress=False)
        assert [r["name"] for r in res.results] == [s.name for s in specs]
        out[ex] = {p.relative_to(root): p.read_bytes() for p in sorted(root.rglob("*"))
                   if p.is_file() and p.name != "provenance.json"}  # fmt: skip
    assert out["thread"].keys() == out["process"].keys()
    assert len(out["thread"]) >= 3 * len(specs)
    for k in out["thread"]:
        assert out["thread"][k] == out["process"][k], k


FRICTION = {  # the frictional grasp (docs/grasp.md): its judge at every step in the loop
    "held": ('grasp.model="friction"', *MOTION[:1], "trajectory.duration=0.4"),
    "held_on_a_clock": ('grasp.model="friction"', *MOTION[:1], "trajectory.duration=0.4",
                        "control.rate_hz=1000", "control.delay_s=0.001",
                        "sensors.position_noise_rad=1e-4", "sensors.seed=2"),
    "slips": ('grasp.model="friction"', "grasp.grip_force_N=30", *from_time(2.6, 0.6)),
    # a drop stops the run at the step that judged it, with the monitor's message
    "drops": ('grasp.model="friction"', "grasp.grip_force_N=20", "grasp.drop_slip_m=0.003",
              *from_time(2.6, 0.4)),
}


@pytest.mark.parametrize("name", list(FRICTION))
def test_the_frictional_grasp_equals_the_python_loop(name):
    """The grasp's columns (slip, margin, forces per gripper), its summary (peaks, slip
    onset, drop) and the verdict, exactly as the Python loop judges them."""
    a, b = _both(FRICTION[name], record_dt=0.002)
    s = a.summary()
    assert "grasp_slip_L_m" in a.columns() and s["max_slip_m"] > 0.0
    if name == "drops":
        assert not a.completed and "the L gripper dropped the object at t = 0.21" in a.error
        assert s["dropped"] and s["max_slip_m"] >= 0.003
    elif name == "slips":
        assert a.completed and s["slipped"] and s["min_grasp_margin"] < 0.0
    else:
        assert a.completed and not s["slipped"], a.error
    assert_same(a, b)


def test_threads_do_not_apply_to_controllers_of_the_contract():
    from experiments.commands.study import threads_apply
    from experiments.commands.sweep_spec import RunSpec

    pd = load_scenario(overrides=["control.method=pd"])
    assert not threads_apply(RunSpec("pd", (), {}, pd))
    assert threads_apply(RunSpec("paper", (), {}, load_scenario()))
    fr = load_scenario(overrides=['grasp.model="friction"'])
    assert threads_apply(RunSpec("friction", (), {}, fr))  # the compiled loop judges the grasp
