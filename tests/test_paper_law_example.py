"""examples/paper-law-python: the paper's law written from the equations as a controller of the
contract is judged exactly like the built-in method "paper".

References: the built-in law (controller.law.ASCLaw.evaluate, an implementation written
separately, with the K coefficients of eq. 49 in closed form where the example builds them
from eq. 46) replayed on the states of a built-in MuJoCo run; the built-in run's own applied
torques; and a closed-loop MuJoCo run of each.
"""

from __future__ import annotations

import ast
import importlib.util
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from controller.contract import Observation
from controller.errors import ControllerLoadError
from controller.law import ASCLaw, threshold_windows
from controller.scenario import load_scenario
from experiments.plugins.base import make_spec, open_controller
from experiments.sim.contract_run import run_contract
from experiments.sim.simulate import run_mujoco

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "paper-law-python"
LAW_FILE = EXAMPLE / "paper_law.py"
SCENARIO = EXAMPLE / "scenario.toml"

REPLAY_RTOL = 1e-9
"""Torques of the example vs the built-in at one tick, relative to the run's largest torque
(measured: 1.1e-15 on the paper case, 8e-16 on the heavier object)."""
SUMMARY_RTOL = 1e-6
"""energy_J, max_abs_torque_Nm, max_path_deviation_m of the two closed loops (measured 4e-13)."""

HEAVY = ["system.m3=0.9", "system.I3=0.015", "control.F0_max=70", "control.params.F0_max=70"]
"""Case (c): a heavier object with its inertia given (m3 a3²/12 would be 0.012 kg m²) and a
larger F0*, for the built-in (control.F0_max) and the example (control.params.F0_max)."""


def _law_class():
    spec = importlib.util.spec_from_file_location("paper_law_example", LAW_FILE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.PaperLaw


PaperLaw = _law_class()


def _scenario(extra=()):
    return load_scenario(overrides=["control.rate_hz=1000", *extra])


def _replay(scenario, run):
    """(example's torques, built-in's torques, example's active flags, built-in's in_window,
    example's F0, built-in's F0, |sin θ3R|) at every tick of a built-in run at 1 kHz: the
    samples are taken at k = 4 i, the state each tick reads."""
    spec = make_spec(scenario)
    ctrl = PaperLaw(spec)
    ctrl.reset(spec.seed)
    law = ASCLaw(scenario)
    n = len(run.t)
    assert n <= spec.plan_table.shape[0]
    assert np.allclose(run.t, np.arange(n) * spec.period_s, rtol=0, atol=1e-11)
    mine, ref = np.zeros((n, 3)), np.zeros((n, 3))
    act, win = np.zeros(n, bool), np.zeros(n, bool)
    f_mine, f_ref = np.zeros(n), np.zeros(n)
    for i in range(n):
        t = i * spec.period_s
        obs = Observation(tick=i, t=t, q=run.q[i, :6].copy(), dq=run.dq[i, :6].copy(),
                          wrench=np.zeros(6), tau_applied=np.zeros(3))  # fmt: skip
        tau, diag = ctrl.step(obs)
        out = law.evaluate(t, run.q[i, 3:6], run.dq[i, 3:6])
        mine[i], ref[i] = tau, out.tau
        act[i], win[i] = diag["active"] == 1.0, out.in_window
        f_mine[i], f_ref[i] = diag["F0"], out.F0
    return mine, ref, act, win, f_mine, f_ref, np.abs(np.sin(run.q[:, 5]))


@pytest.fixture(scope="module")
def paper_run():
    s = _scenario()
    r = run_mujoco(s)
    assert r.completed, r.error
    return s, r


def _check_replay(scenario, run, n_window_min: int):
    mine, ref, act, win, f_mine, f_ref, z = _replay(scenario, run)
    scale = float(np.max(np.abs(ref)))
    assert scale > 1.0
    np.testing.assert_allclose(mine, ref, rtol=0, atol=REPLAY_RTOL * scale)
    # the replayed states are those of the run: its applied torques are the tick's command
    np.testing.assert_allclose(mine, run.tau, rtol=0, atol=REPLAY_RTOL * scale)
    np.testing.assert_array_equal(act, win)
    assert act.sum() >= n_window_min  # ticks inside the neighbourhood
    F0_max = scenario.control.F0_max
    np.testing.assert_allclose(f_mine, f_ref, rtol=0, atol=REPLAY_RTOL * F0_max)
    assert np.max(np.abs(f_mine[act])) <= F0_max * (1 + 1e-12)  # eq. 58
    # near the ASC: ticks with |sin θ3R| well below its value at the window's edges
    assert z[act].min() < 2e-3
    t_near = run.t[act][np.argmin(z[act])]
    assert abs(t_near - 3.0) < 0.1


def test_replay_equals_builtin_law_tick_by_tick(paper_run):
    """(a) The example's torques and F0 at every tick of a built-in paper run equal the built-in
    law's (and the run's applied torques) to 1e-9 of the largest torque, in and out of the
    neighbourhood and through the ASC (min |sin θ3R| 1e-3 near t = 3.0 s)."""
    s, r = paper_run
    _check_replay(s, r, n_window_min=390)  # 2.84-3.24 s: 400 ticks


def test_neighbourhood_equals_builtin_threshold_windows(paper_run):
    """The example's neighbourhood (its own eq. 57 on the spec's plan, bisected) is the built-in's
    threshold window to 2e-9 s, and the paper's 2.84-3.24 s to 5 ms."""
    s, _ = paper_run
    mine = PaperLaw(make_spec(s)).windows
    ref = threshold_windows(s)
    assert len(mine) == len(ref) == 1
    np.testing.assert_allclose(mine, ref, rtol=0, atol=2e-9)
    np.testing.assert_allclose(mine[0], (2.84, 3.24), rtol=0, atol=5e-3)


def test_closed_loop_equals_builtin_run(paper_run):
    """(b) The scenario file's run (the example through the contract's loop) and the built-in
    method at 1 kHz: same energy, peak torques and path deviation to 1e-6, same motion."""
    _, rb = paper_run
    sc = load_scenario(SCENARIO.read_text(), source=str(SCENARIO))
    assert sc.control.controller is not None and sc.control.rate_hz == 1000.0
    rc = run_contract(sc)
    assert rc.completed, rc.error
    a, b = rc.summary(), rb.summary()
    assert a["checks_passed"], a["checks"]
    assert a["energy_J"] == pytest.approx(b["energy_J"], rel=SUMMARY_RTOL)
    assert a["max_path_deviation_m"] == pytest.approx(b["max_path_deviation_m"], rel=SUMMARY_RTOL)
    for j in ("L1", "L2", "R1"):
        assert a["max_abs_torque_Nm"][j] == pytest.approx(b["max_abs_torque_Nm"][j],
                                                          rel=SUMMARY_RTOL)  # fmt: skip
    np.testing.assert_allclose(rc.tau, rb.tau, rtol=0, atol=1e-8 * np.max(np.abs(rb.tau)))
    np.testing.assert_allclose(rc.q, rb.q, rtol=0, atol=1e-9)
    # the example's "active" diagnostic marks the built-in's neighbourhood in the recording
    np.testing.assert_array_equal(rc.in_window, rb.in_window)


def test_replay_heavier_object_and_larger_bound():
    """(c) Beyond the paper's numbers: m3 = 0.9 kg, I3 = 0.015 kg m², F0* = 70 N; the replay
    (0-4 s: the neighbourhood 2.86-3.23 s and the ASC) again equals the built-in to 1e-9."""
    s = _scenario(HEAVY)
    assert s.system.inertia3 == 0.015 and s.control.F0_max == 70.0
    r = run_mujoco(s, t_end=4.0)  # past the neighbourhood and the ASC
    assert r.completed, r.error
    w = PaperLaw(make_spec(s)).windows
    np.testing.assert_allclose(w, threshold_windows(s), rtol=0, atol=2e-9)
    assert w[0][1] - w[0][0] < 0.39  # narrower than the paper's: F0* is larger
    _check_replay(s, r, n_window_min=360)


def test_torques_finite_exactly_at_the_asc():
    """At sin θ3R = 0 inside the neighbourhood the example's torques are finite and equal the
    built-in's (F0 = 0 by eq. 58); outside it the example refuses with a message naming the
    ASC."""
    s = _scenario()
    spec = make_spec(s)
    ctrl, law = PaperLaw(spec), ASCLaw(s)
    t = 3.04
    p = spec.plan(t)
    q, dq = p["q"].copy(), p["dq"].copy()
    q[5] = 0.0  # θ3R: the ASC of L1-L2-R1
    obs = Observation(tick=3040, t=t, q=q, dq=dq, wrench=np.zeros(6), tau_applied=np.zeros(3))
    tau, diag = ctrl.step(obs)
    ref = law.evaluate(t, q[3:6], dq[3:6])
    assert diag["active"] == 1.0 and diag["F0"] == 0.0 and ref.F0 == 0.0
    assert all(math.isfinite(x) for x in tau)
    np.testing.assert_allclose(tau, ref.tau, rtol=0, atol=1e-9 * np.max(np.abs(ref.tau)))
    out = replace(obs, t=1.0, tick=1000)
    with pytest.raises(ValueError, match="ASC at t = 1.0000 s"):
        ctrl.step(out)


def test_wrong_set_is_refused_in_one_line():
    """The example is the law of L1-L2-R1: another set fails to load, naming the set."""
    s = load_scenario(overrides=["control.rate_hz=1000", "control.actuated=['L1','L2','R3']",
                                 f"control.controller={LAW_FILE}:PaperLaw"])  # fmt: skip
    with pytest.raises(ControllerLoadError, match="L1-L2-R1, not of L1-L2-R3") as exc:
        open_controller(s, make_spec(s))
    assert "\n" not in str(exc.value)


def test_example_imports_only_numpy():
    """The example may use only the spec and the observation: no testbed package imported."""
    tree = ast.parse(LAW_FILE.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            names.add((node.module or "").split(".")[0])
    assert names <= {"__future__", "math", "numpy"}, names
