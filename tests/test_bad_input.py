"""Bad input: plan, run and sweep exit with status 2, one line ``error: ...`` naming the file
(or --set), the key and the problem, no traceback, and no summary.json (issue 5, item 1).

Each case is a scenario file text (None: the paper scenario) and --set options. For plan and
run the file is the positional SCENARIO; for sweep it is the base scenario of a sweep file
(``[sweep] scenario = "s.toml"``), and the --set options override the sweep's base.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from controller.actuation import NONREDUNDANT_SETS, system_matrix
from controller.params import SystemParams
from experiments.cli import main
from tests.conftest import random_states

COMMANDS = ("plan", "run", "sweep")

# (id, scenario file text or None, --set options, fragment naming the key and the problem)
CASES = [
    ("malformed-toml", "[control\nkp = 1\n", [], "malformed TOML"),
    ("unknown-section-file", "[simulation]\ntimestep = 1e-3\n", [], "unknown section [simulation]"),
    ("unknown-key-file", "[control]\nF0max = 50\n", [], "unknown key 'F0max' in [control]"),
    ("section-not-table", "control = 5\n", [], "[control] must be a table"),
    ("wrong-type-string", '[control]\nkp = "fast"\n', [], "[control] kp must be a number"),
    ("wrong-type-bool", "[control]\nkd = true\n", [], "[control] kd must be a number"),
    (
        "wrong-type-vector",
        "[trajectory]\nstart = 0.1\n",
        [],
        "[trajectory] start must be a list of 3",
    ),
    ("wrong-length", "[control]\nweights = [1, 1]\n", [], "[control] weights must be a list of 3"),
    (
        "wrong-type-int",
        "[sim]\niterations = 1.5\n",
        [],
        "[sim] iterations must be a positive integer",
    ),
    (
        "wrong-elbow",
        "[trajectory]\nelbows = [1, 0]\n",
        [],
        "[trajectory] elbows[1] must be +1 or -1",
    ),
    ("wrong-method", None, ["control.method=magic"], "[control] method must be one of"),
    ("wrong-window", None, ["control.window=thresh"], '[control] window must be "threshold"'),
    ("inf-file", "[system]\nm3 = inf\n", [], "[system] m3 must be finite, got inf"),
    ("nan-set", None, ["control.kd=nan"], "[control] kd must be finite, got nan"),
    ("minus-inf-in-vector", None, ["trajectory.start=[0.15,-inf,0]"], "start[1] must be finite"),
    ("nan-window", None, ["control.window=[nan,3]"], "[control] window[0] must be finite"),
    ("nan-duration", None, ["trajectory.duration=nan"], "[trajectory] duration must be finite"),
    ("unknown-joint", None, ['control.actuated=["L1","L2","X9"]'], "unknown joint(s) X9"),
    ("repeated-joint", None, ['control.actuated=["L1","L1","R1"]'], "joint(s) L1 repeated"),
    ("repeated-joint-str", None, ["control.actuated=L1-L2-L2"], "joint(s) L2 repeated"),
    ("two-joints", None, ['control.actuated=["L1","R1"]'], "at least 3 must be actuated"),
    ("no-joints", None, ["control.actuated=[]"], "at least 3 must be actuated"),
    ("joints-not-names", None, ["control.actuated=[1,2,3]"], "actuated must be a list of joint"),
    ("F0-zero", None, ["control.F0_max=0"], "[control] F0_max must be > 0, got 0"),
    ("F0-negative", "[control]\nF0_max = -5.0\n", [], "[control] F0_max must be > 0, got -5.0"),
    ("weight-zero", None, ["control.weights=[1,0,1]"], "[control] weights[1] must be > 0"),
    ("weight-negative", None, ["control.weights=[1,1,-2]"], "[control] weights[2] must be > 0"),
    ("window-reversed", None, ["control.window=[3.3,2.8]"], "[control] window = [3.3, 2.8] must"),
    ("window-equal", None, ["control.window=[3,3]"], "[control] window = [3.0, 3.0] must"),
    ("window-negative", None, ["control.window=[-0.1,3]"], "[control] window = [-0.1, 3.0] must"),
    ("window-past-end", None, ["control.window=[2,10.5]"], "<= duration = 10.0 s"),
    (
        "window-past-shorter-duration",
        "[trajectory]\nduration = 2.0\n",
        ["control.window=[1,3]"],
        "[control] window = [1.0, 3.0] must satisfy 0 <= t0 < t1 <= duration = 2.0 s",
    ),
    ("timestep-zero", None, ["sim.timestep=0"], "[sim] timestep must be > 0, got 0"),
    ("timestep-negative", None, ["sim.timestep=-1e-3"], "[sim] timestep must be > 0"),
    # MuJoCo would raise the welds' timeconst to 2 timesteps silently (refsafe)
    ("weld-solref-refsafe", None, ["sim.timestep=0.001"],
     "[sim] solref's timeconst 0.0005 s is below 2 timesteps (0.002 s)"),
    ("plan-timestep-zero", None, ["sim.plan_timestep=0"], "[sim] plan_timestep must be > 0"),
    (
        "timestep-over-duration",
        None,
        ["trajectory.duration=0.5", "sim.timestep=0.6"],
        "[sim] timestep = 0.6 s is larger than [trajectory] duration = 0.5 s",
    ),
    (
        "plan-timestep-over-duration",
        "[sim]\nplan_timestep = 12.0\n",
        [],
        "[sim] plan_timestep = 12.0 s is larger than [trajectory] duration = 10.0 s",
    ),
    ("timestep-too-many-steps", None, ["sim.plan_timestep=1e-300"], "more than the limit"),
    ("solimp-over-one", None, ["sim.solimp=[2,0.9,0.001]"], "[sim] solimp[0] must be in"),
    (
        "start-out-of-reach-L",
        None,
        ["trajectory.start=[0.6,0.5,0]"],
        "arm L is out of reach at t = 0.0000 s",
    ),
    (
        "start-out-of-reach-R",
        "[trajectory]\nstart = [-0.2, 0.0, 0.0]\n",
        [],
        "arm R is out of reach at t = 0.0000 s",
    ),
    (
        "motion-leaves-L",
        None,
        ["trajectory.velocity=[0.1,0,0]"],
        "arm L is out of reach at t = 0.37",
    ),
    (
        "motion-leaves-R-first",
        None,
        ["trajectory.velocity=[-0.1,0,0]"],
        "arm R is out of reach at t = 3.05",
    ),
    ("set-unknown-key", None, ["control.foo=1"], "unknown key 'foo' in [control]"),
    ("set-unknown-section", None, ["nosection.x=1"], "unknown section [nosection]"),
    ("set-no-value", None, ["control.kp"], "expected section.key=value"),
    ("set-no-section", None, ["kp=1"], "expected section.key=value"),
    # issue 14: [plant], [sensors], the controller's clock
    ("plant-unknown-key", "[plant]\nmass3 = 0.6\n", [], "unknown key 'mass3' in [plant]"),
    ("plant-negative-mass", None, ["plant.m3=-0.6"], "[plant] m3 must be > 0"),
    ("plant-damping-length", None, ["plant.damping=[0,0,0]"], "damping must be a list of 6"),
    ("plant-damping-negative", None, ["plant.damping=[0,0,-1,0,0,0]"], "damping[2] must be >= 0"),
    ("torque-limit-zero", None, ["plant.torque_limit=0"], "[plant] torque_limit must be > 0"),
    ("torque-limit-negative-list", None, ["plant.torque_limit=[5,-1,5]"],
     "torque_limit[1] must be > 0"),
    ("torque-limit-count", None, ["plant.torque_limit=[5,5]"], "has 2 numbers for the 3"),
    ("torque-limit-no-motor", None, ["plant.torque_limit={R2=5.0}"], "R2, which has no motor"),
    ("plant-b1-over-a1", None, ["plant.b1=0.3"], "[plant] b1 <= a1 and b2 <= a2 are required"),
    ("plant-cannot-start", None, ["plant.a1=0.3"], "the plant cannot start at the planned pose"),
    ("sensors-unknown-key", None, ["sensors.noise=1"], "unknown key 'noise' in [sensors]"),
    ("sensors-negative-noise", None, ["control.rate_hz=1000", "sensors.position_noise_rad=-1e-3"],
     "[sensors] position_noise_rad must be >= 0"),
    ("sensors-velocity-mode", None, ["control.rate_hz=1000", "sensors.velocity=guess"],
     "[sensors] velocity must be one of exact, difference"),
    ("sensors-counts-float", None, ["control.rate_hz=1000", "sensors.encoder_counts=1.5"],
     "[sensors] encoder_counts must be an integer >= 0"),
    ("sensors-without-rate", None, ["sensors.encoder_counts=65536"],
     "[sensors] need a control rate"),
    ("rate-negative", None, ["control.rate_hz=-1"], "[control] rate_hz must be >= 0"),
    ("rate-above-step", None, ["control.rate_hz=8000"], "is above 1/timestep = 4000 Hz"),
    ("rate-not-whole-steps", None, ["control.rate_hz=300"], "not a whole number"),
    ("delay-not-whole-steps", None, ["control.rate_hz=1000", "control.delay_s=0.0003"],
     "is not a multiple of the timestep"),
    ("delay-without-rate", None, ["control.delay_s=0.001"], "needs a control rate"),
    ("state-window-method", None, ['control.window="state"', "control.method=none"],
     "window = 'state' is a neighbourhood of method 'paper'"),
    ("epsilon-range", None, ["control.epsilon=1.5"], "[control] epsilon must be in (0, 1)"),
    ("epsilon-off-below", None, ["control.epsilon=0.1", "control.epsilon_off=0.05"],
     "epsilon_off = 0.05 must be >= epsilon = 0.1"),
]


def _argv(cmd: str, tmp_path: Path, text: str | None, sets: list[str], out: Path) -> list[str]:
    argv = [cmd]
    if text is not None:
        scn = tmp_path / "s.toml"
        scn.write_text(text)
        if cmd == "sweep":
            sw = tmp_path / "sw.toml"
            sw.write_text('[sweep]\nscenario = "s.toml"\nF0_max = [50.0]\n')
            argv.append(str(sw))
        else:
            argv.append(str(scn))
    for s in sets:
        argv += ["--set", s]
    argv += ["--out", str(out)]
    if cmd != "plan":
        argv.append("--quiet")
    return argv


def _one_error_line(err: str) -> str:
    assert err.startswith("error: "), err
    assert err.count("\n") == 1 and err.endswith("\n"), err  # exactly one line
    assert "Traceback" not in err
    return err


def _tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


@pytest.mark.parametrize("cmd", COMMANDS)
@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_with_status_2_and_no_summary(tmp_path, capsys, cmd, case):
    _, text, sets, fragment = case
    out = tmp_path / "out"
    rc = main(_argv(cmd, tmp_path, text, sets, out))
    cap = capsys.readouterr()
    assert rc == 2, cap
    err = _one_error_line(cap.err)
    assert fragment in err, err
    # names where the bad value came from: the scenario file, or the --set option
    assert ("s.toml" in err) if text is not None and not sets else ("--set " in err), err
    assert not out.exists() and not list(tmp_path.rglob("summary.json"))


@pytest.mark.parametrize("cmd", COMMANDS)
def test_bad_input_leaves_an_earlier_result_untouched(tmp_path, capsys, cmd):
    """A bad invocation into a folder holding a good result changes nothing there."""
    out = tmp_path / "out"
    (out / "F0star_50").mkdir(parents=True)
    (out / "summary.json").write_text('{"completed": true}\n')
    (out / "timeseries.csv").write_text("t\n0.0\n")
    (out / "F0star_50" / "summary.json").write_text('{"completed": true}\n')
    (out / "sweep.csv").write_text("name\nF0star_50\n")
    before = _tree(out)
    mtimes = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    for sets in (["control.F0_max=-1"], ["trajectory.velocity=[0.1,0,0]"]):
        assert main(_argv(cmd, tmp_path, None, sets, out)) == 2
        _one_error_line(capsys.readouterr().err)
    assert _tree(out) == before
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == mtimes


def _reported_time(err: str) -> float:
    return float(re.search(r"at t = ([0-9.]+) s", err).group(1))


@pytest.mark.parametrize(
    "velocity, arm, radius",
    [
        # arm L's wrist moves towards its base: inside the inner radius a1 - a2 first
        ((0.1, 0.0, 0.0), "L", SystemParams().a1 - SystemParams().a2),
        # arm R's wrist moves away from its base: beyond a1 + a2 at 3.05 s, before arm L
        # leaves its workspace at 4.06 s (so the first time is not arm L's)
        ((-0.1, 0.0, 0.0), "R", SystemParams().a1 + SystemParams().a2),
    ],
)
def test_workspace_error_names_the_arm_and_the_first_time(capsys, velocity, arm, radius):
    sys_ = SystemParams()
    x0, y0, _ = (0.1582, 0.0498, 0.0)
    rc = main(["asc", "--set", f"trajectory.velocity={list(velocity)}"])
    err = _one_error_line(capsys.readouterr().err)
    assert rc == 2 and f"arm {arm} is out of reach" in err, err
    # closed form: the wrist (wx0 + vx t, y0) relative to the arm's base (both cases at x < 0)
    # reaches |w| = radius where wx0 + vx t = -sqrt(radius² - y0²)
    wx0 = x0 - sys_.b3 if arm == "L" else x0 + sys_.b3 - sys_.a0
    t_cross = (-math.sqrt(radius**2 - y0**2) - wx0) / velocity[0]
    t_rep = _reported_time(err)
    # the first sample (1 ms grid = plan_timestep) at or after the crossing
    assert t_cross <= t_rep + 5e-5 and t_rep - t_cross <= 1e-3 + 5e-5, (t_rep, t_cross)


def test_every_set_of_three_or_more_joints_can_control_the_chain():
    """Structurally deficient sets are exactly those with fewer than 3 joints.

    [B_S | Φ_qᵀ] is 9 x (n_S + 6): rank ≤ 8 for n_S < 3 at every configuration (rejected as bad
    input). Each of the 20 sets of 3 has full rank 9 at random configurations of the paper's
    system and of other geometries, so it is singular only at its ASCs, and every set of 4-6
    joints contains one of them, hence has rank 9 too. No set of ≥ 3 joints is refused.
    """
    systems = [
        SystemParams(),
        SystemParams(a0=0.6, a1=0.3, a2=0.3, b3=0.15),
        SystemParams(a0=0.4, a1=0.2, a2=0.3, b1=0.05, b2=0.25, b3=0.1, m3=2.0),
    ]
    for k, sys_ in enumerate(systems):
        for q, _, _, _ in random_states(sys_, 40, seed=10 + k):
            for S in NONREDUNDANT_SETS:
                sv = np.linalg.svd(system_matrix(sys_, S, q), compute_uv=False)
                # measured: min sigma_9 / sigma_1 over these states ~1e-5, median ~5e-2
                assert sv[-1] / sv[0] > 1e-8, (k, S.name, sv)


@pytest.mark.parametrize(
    "cmd, extra",
    [
        ("plan", ["--set", "control.F0_max=-5"]),
        ("run", ["--set", "trajectory.start=[0.6,0.5,0]", "--quiet"]),
        ("sweep", ["--set", "control.weights=[1,0,1]", "--quiet"]),
    ],
)
def test_console_gets_one_line_and_no_traceback(tmp_path, cmd, extra):
    """A real process: nothing but the one line reaches stderr (no traceback, no warning)."""
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "experiments.cli", cmd, *extra, "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc
    _one_error_line(proc.stderr)
    assert proc.stdout == "" and not out.exists()


SWEEP_FILE_CASES = [
    ("malformed", "[sweep\nF0_max = [50]\n", "malformed TOML"),
    ("unknown-key", "[sweep]\nF0max = [50]\n", "unknown key(s) F0max in [sweep]"),
    ("F0-zero", "[sweep]\nF0_max = [0]\n", "[control] F0_max must be > 0"),
    ("F0-inf", "[sweep]\nF0_max = [inf]\n", "F0_max[0] must be a finite number"),
    ("window-reversed", "[sweep]\nwindows = [[3, 2]]\n", "[control] window = [3.0, 2.0] must"),
    ("grid-unknown-key", '[sweep]\nF0_max = [50]\n[sweep.grid]\n"control.foo" = [1]\n', "'foo'"),
    (
        "grid-weights",
        '[sweep]\nF0_max = [50]\n[sweep.grid]\n"control.weights" = [[1, 0, 1]]\n',
        "[control] weights[1] must be > 0",
    ),
    (
        "grid-motion",
        '[sweep]\nF0_max = [50]\n[sweep.grid]\n"trajectory.velocity" = [[0.1, 0, 0]]\n',
        "arm L is out of reach at t = 0.37",
    ),
]


@pytest.mark.parametrize("case", SWEEP_FILE_CASES, ids=[c[0] for c in SWEEP_FILE_CASES])
def test_bad_sweep_file_is_one_line_naming_the_file(tmp_path, capsys, case):
    _, body, fragment = case
    sw = tmp_path / "sw.toml"
    sw.write_text(body)
    out = tmp_path / "out"
    assert main(["sweep", str(sw), "--out", str(out), "--quiet"]) == 2
    err = _one_error_line(capsys.readouterr().err)
    assert fragment in err and "sw.toml" in err, err
    assert not out.exists()


@pytest.mark.parametrize("command", ["plan", "run", "sweep", "reproduce", "compare"])
@pytest.mark.parametrize("below", [False, True])
def test_an_out_path_that_is_a_file_is_bad_input(tmp_path, capsys, command, below):
    """--out naming an existing file (or a folder below one) fails before any work, with one
    line, and leaves the file as it was."""
    blocker = tmp_path / "taken.txt"
    blocker.write_text("keep me\n")
    out = blocker / "sub" if below else blocker
    argv = [command, "--out", str(out)]
    if command in ("plan", "run", "compare"):
        argv += ["--set", "trajectory.duration=0.1"]
    if command == "sweep":
        f = tmp_path / "s.toml"
        f.write_text('[sweep]\nset = ["trajectory.duration=0.1"]\nF0_max = [50]\n')
        argv.insert(1, str(f))
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --out ") and "not a folder" in err[0]
    assert blocker.read_text() == "keep me\n"
