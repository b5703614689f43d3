"""The controller contract in MuJoCo: what a controller sees, what the plant applies, how the
judge measures, and what bad controllers get (controller/contract.py,
experiments/sim/contract_run.py, experiments/plugins/base.py).

References are independent of the loop: the clock's closed form (command of tick
max(0, (k − L) // D) at step k), MuJoCo's own state and sensors sampled at every step, the
internal force of controller.internal_force.force_direction on the sampled q, numpy clips.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from controller.actuation import ActuationSet
from controller.contract import (
    ControllerSpec,
    Observation,
    controller_kind,
    obs_size,
    obs_slices,
    with_base_dir,
)
from controller.errors import ControllerLoadError, ScenarioError
from controller.internal_force import force_direction
from controller.scenario import load_scenario
from experiments.sim.contract_run import run_contract

H = 0.00025  # the default timestep, s


def scn(*sets, duration=0.3):
    return load_scenario(overrides=[f"trajectory.duration={duration}", *sets])


class Recorder:
    """Returns tick-numbered torques and keeps every observation."""

    diagnostics = ("tick_echo",)

    def __init__(self, spec):
        self.spec = spec
        self.obs = []

    def reset(self, seed):
        self.seed = seed
        self.obs.clear()

    def step(self, obs):
        self.obs.append(obs)
        n = self.spec.n_actuated
        return 0.001 * (obs.tick + 1) * np.arange(1, n + 1), {"tick_echo": obs.tick}


# -- the flat layout and the names -----------------------------------------------------------
def test_observation_layout_round_trip():
    s = obs_slices(6, 3, True)
    assert [s[k].start for k in ("tick", "t", "q", "dq", "wrench", "tau_applied", "q_true",
                                 "dq_true")] == [0, 1, 2, 8, 14, 20, 23, 29]  # fmt: skip
    assert obs_size(6, 3, True) == 35 and obs_size(6, 4, False) == 24
    spec = ControllerSpec(joints=tuple("abcdef"), actuated=("a", "b", "c"), period_s=1e-3,
                          delay_s=0.0, timestep_s=H, system={}, trajectory={}, params={},
                          privileged=True)  # fmt: skip
    a = np.arange(35, dtype=float)
    o = Observation.from_array(a, spec)
    assert o.tick == 0 and o.t == 1.0
    np.testing.assert_array_equal(o.wrench_D, [17.0, 18.0, 19.0])
    np.testing.assert_array_equal(o.to_array(), a)
    a[2] = -1.0  # the observation is a copy
    assert o.q[0] == 2.0


@pytest.mark.parametrize("ref,kind", [
    ("pkg.mod:Cls", "python-module"), ("x/y.py:Law", "python-file"), ("lib/x.so", "c"),
    ("tcp://127.0.0.1:5555", "zmq"), ("ipc:///tmp/a", "zmq"),
])  # fmt: skip
def test_controller_kinds(ref, kind):
    assert controller_kind(ref) == kind


@pytest.mark.parametrize("ref,msg", [
    ("mymodule", "names no controller"), ("x.py:1bad", "is not a Python name"),
    ("tcp://127.0.0.1", "needs a port"),
])  # fmt: skip
def test_controller_kind_errors(ref, msg):
    with pytest.raises(ValueError, match=msg):
        controller_kind(ref)


def test_scenario_keys_and_relative_paths(tmp_path):
    (tmp_path / "sub").mkdir()
    f = tmp_path / "sub" / "s.toml"
    f.write_text('[control]\ncontroller = "law.py:Law"\nrate_hz = 1000.0\n'
                 '[control.params]\ngain = 2.5\nname = "x"\n')  # fmt: skip
    s = load_scenario(f.read_text(), str(f), ["control.params.extra=[1, 2]"])
    assert s.control.controller == f"{tmp_path / 'sub' / 'law.py'}:Law"
    assert dict(s.control.params) == {"extra": (1, 2), "gain": 2.5, "name": "x"}
    s2 = load_scenario(overrides=["control.controller=rel/law.py:Law"])
    assert s2.control.controller == "rel/law.py:Law"  # --set: from the working directory
    assert with_base_dir("a.so", Path("/b")) == "/b/a.so"
    with pytest.raises(ScenarioError, match="must be a number, string, boolean"):
        load_scenario(overrides=["control.params.x={a = 1}"])


# -- the clock, the motors and the observation -----------------------------------------------
@pytest.mark.parametrize("rate,delay", [(1000.0, 0.0), (500.0, 0.0015), (0.0, 0.0)])
def test_zero_order_hold_and_delay_closed_form(rate, delay):
    s = scn(f"control.rate_hz={rate}", f"control.delay_s={delay}", "control.controller=x.py:X",
            duration=0.05)  # fmt: skip
    r = run_contract(s, controller=Recorder, record_dt=H)
    assert r.completed, r.error
    D = 1 if rate == 0 else round(1 / (rate * H))
    L = round(delay / H)
    k = np.round(r.t / H).astype(int)
    tick = np.maximum(0, (k - L) // D)
    # the sample at step k holds the controls of step k (the last sample, the final state,
    # those the clock gives its step: as the built-in clock of controller/realtime)
    expected = 0.001 * (tick + 1)[:, None] * np.arange(1, 4)
    np.testing.assert_allclose(r.tau, expected, rtol=0, atol=1e-15)
    assert r.summary()["controller_ticks"] == k[-1] // D + 1


def test_observation_is_mujoco_state_and_previous_step_sensors():
    """q, dq are MuJoCo's state at the tick (exact sensors; = q_true); the wrench is the
    MuJoCo wrist sensors' λ of the state one step earlier; tau_applied the previous step's."""
    s = scn("control.rate_hz=1000", "control.privileged=true", "control.controller=x.py:X",
            duration=0.05)  # fmt: skip
    rec = {}

    def make(spec):
        rec["c"] = Recorder(spec)
        return rec["c"]

    r = run_contract(s, controller=make, record_dt=H)
    obs = rec["c"].obs
    k = np.round(r.t / H).astype(int)
    for o in obs[1:-1]:
        step = o.tick * 4
        j = int(np.flatnonzero(k == step)[0])
        np.testing.assert_allclose(o.q, r.q[j, :6], rtol=0, atol=1e-15)
        np.testing.assert_allclose(o.dq, r.dq[j, :6], rtol=0, atol=1e-15)
        np.testing.assert_array_equal(o.q_true, o.q)
        mj = np.array([r.extra[f"mj_lam_{a}_{c}"][j - 1] for a in "LR" for c in "xym"])
        np.testing.assert_allclose(o.wrench, mj, rtol=0, atol=1e-9 * np.abs(mj).max())
        np.testing.assert_allclose(o.tau_applied, r.tau[j - 1], rtol=0, atol=1e-15)
        assert o.t == pytest.approx(o.tick * 1e-3, abs=1e-15)
    assert obs[0].q_true is not None and np.all(obs[0].tau_applied == 0.0)


def test_motor_limits_clip_and_count():
    class Big:
        def __init__(self, spec):
            self.n = spec.n_actuated

        def reset(self, seed):
            pass

        def step(self, obs):
            return np.array([7.0, -0.5, -9.0])[: self.n]

    s = scn("control.rate_hz=1000", "plant.torque_limit=2.0", "control.controller=x.py:X",
            duration=0.05)  # fmt: skip
    r = run_contract(s, controller=Big, record_dt=H)
    np.testing.assert_allclose(r.tau[1:], np.tile([2.0, -0.5, -2.0], (len(r.t) - 1, 1)),
                               rtol=0, atol=0)  # fmt: skip
    sm = r.summary()
    assert sm["max_abs_commanded_torque_Nm"] == pytest.approx({"L1": 7, "L2": 0.5, "R1": 9})
    assert sm["saturated_fraction"] == pytest.approx({"L1": 1.0, "L2": 0.0, "R1": 1.0})
    np.testing.assert_allclose(r.extra["tau_cmd_L1"], 7.0, rtol=0, atol=0)


def test_peaks_from_every_step_not_the_samples():
    """A one-tick torque spike between two samples 0.1 s apart is in the summary."""

    class Spike:
        def __init__(self, spec):
            self.n = spec.n_actuated

        def reset(self, seed):
            pass

        def step(self, obs):
            return np.full(self.n, 5.0 if obs.tick == 37 else 0.1)

    s = scn("control.rate_hz=1000", "control.controller=x.py:X", duration=0.2)
    r = run_contract(s, controller=Spike, record_dt=0.1)
    assert np.abs(r.tau).max() == pytest.approx(0.1, abs=1e-15)
    assert r.summary()["max_abs_torque_Nm"]["L1"] == pytest.approx(5.0, abs=1e-15)


@pytest.mark.parametrize("actuated", ["L1-L2-R1", "L1-R1-R2", "L2-L3-R3"])
def test_judge_force_equals_force_direction_on_the_samples(actuated):
    """The judge's F0 (MuJoCo's D sensor along the passive joints' anchors) equals
    g(q) · λ of controller.internal_force on the sampled q and MuJoCo's λ."""
    s = scn(f"control.actuated={actuated!r}".replace("'", '"'), "control.rate_hz=1000",
            "control.controller=x.py:X", "control.params.x=1", duration=0.1)  # fmt: skip
    r = run_contract(s, controller=Recorder, record_dt=0.005)
    mj = np.column_stack([r.extra[f"mj_lam_{a}_{c}"] for a in "LR" for c in "xym"])
    g = force_direction(s.plant_system, ActuationSet.parse(actuated), r.q)
    ref = np.einsum("ij,ij->i", g, mj)
    np.testing.assert_allclose(r.F0, ref, rtol=0, atol=1e-7 * np.abs(ref).max())
    assert np.abs(ref).max() > 0.5  # a force that a sign error would show


# -- bad controllers --------------------------------------------------------------------------
def _write(tmp_path, body: str) -> str:
    p = tmp_path / "c.py"
    p.write_text("import numpy as np\n" + textwrap.dedent(body))
    return str(p)


@pytest.mark.parametrize("body,msg", [
    ("class C:\n  def __init__(self, s): pass\n  def reset(self, seed): pass\n"
     "  def step(self, o): return [1.0, 2.0]\n", "returned 2 torques of shape (2,), expected 3"),
    ("class C:\n  def __init__(self, s): pass\n  def reset(self, seed): pass\n"
     "  def step(self, o): return [1.0, float('nan'), 0.0]\n",
     "non-finite torque (nan at index 1)"),
    ("class C:\n  def __init__(self, s): pass\n  def reset(self, seed): pass\n"
     "  def step(self, o): return 1 / 0\n", "step raised ZeroDivisionError: division by zero"),
    ("class C:\n  def __init__(self, s): pass\n  def reset(self, seed): pass\n"
     "  def step(self, o): return 'abc'\n", "step returned str, not 3 numbers"),
])  # fmt: skip
def test_bad_controller_output_fails_the_run(tmp_path, body, msg):
    path = _write(tmp_path, body)
    r = run_contract(scn(f"control.controller={path}:C", "control.rate_hz=1000"))
    assert not r.completed
    assert msg in r.error and "tick 0, t = 0.0000 s" in r.error


@pytest.mark.parametrize("ref,msg", [
    ("{d}/missing.py:C", "no file"), ("{d}/c.py:Other", "has no 'Other'"),
    ("no_such_module_xyz:C", "no module 'no_such_module_xyz'"),
    ("{d}/c.py:NoStep", r"has no step\(\) method"), ("{d}/c.py:Boom", "creating the controller "
     "raised RuntimeError: bad gain"),
])  # fmt: skip
def test_controller_load_errors(tmp_path, ref, msg):
    _write(tmp_path, """
        class NoStep:
            def __init__(self, spec): pass
            def reset(self, seed): pass
        class Boom:
            def __init__(self, spec): raise RuntimeError("bad gain")
        """)
    s = scn(f"control.controller={ref.format(d=tmp_path)}")
    with pytest.raises(ControllerLoadError, match=msg):
        run_contract(s)


CLI = [sys.executable, "-m", "experiments.cli"]


def test_cli_bad_controller_exit_2_and_step_error_exit_1(tmp_path):
    path = _write(tmp_path, """
        class C:
            def __init__(self, spec): self.n = spec.n_actuated
            def reset(self, seed): pass
            def step(self, obs):
                if obs.tick == 5:
                    raise KeyError("gain")
                return np.zeros(self.n)
        """)
    out = tmp_path / "run"
    p = subprocess.run([*CLI, "run", "--set", f"control.controller={path}:Missing", "--out",
                        str(out), "--quiet"], capture_output=True, text=True)  # fmt: skip
    assert p.returncode == 2 and p.stderr.strip().count("\n") == 0
    assert p.stderr.startswith("error: ") and "has no 'Missing'" in p.stderr
    assert not out.exists()
    p = subprocess.run([*CLI, "run", "--set", f"control.controller={path}:C", "--set",
                        "control.rate_hz=1000", "--set", "trajectory.duration=0.2", "--out",
                        str(out), "--quiet", "--no-record"],
                       capture_output=True, text=True)  # fmt: skip
    assert p.returncode == 1, p.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["completed"] is False and "step raised KeyError: 'gain' (tick 5" in s["error"]
    tb = (out / "controller_traceback.txt").read_text()
    assert "raise KeyError" in tb and "Traceback" in tb
    prov = json.loads((out / "provenance.json").read_text())
    import hashlib

    assert prov["controller"]["sha256"] == hashlib.sha256(Path(path).read_bytes()).hexdigest()


def test_same_run_twice_identical_files(tmp_path):
    from experiments.output.folders import write_run

    s = scn("control.rate_hz=1000", "control.controller=x.py:X", "sensors.position_noise_rad=1e-4",
            "sensors.wrist_force_noise_N=0.05", duration=0.1)  # fmt: skip
    a = write_run(run_contract(s, controller=Recorder), tmp_path / "a")
    b = write_run(run_contract(s, controller=Recorder), tmp_path / "b")
    assert (a / "timeseries.csv").read_bytes() == (b / "timeseries.csv").read_bytes()
    sa = json.loads((a / "summary.json").read_text())
    sb = json.loads((b / "summary.json").read_text())
    assert sa == sb
