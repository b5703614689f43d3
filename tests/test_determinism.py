"""Determinism and provenance of run folders (issue 5, item 4).

The same scenario run twice gives byte-identical summary.json and timeseries.csv (analytic plan
of the full paper scenario; a short MuJoCo run, once in this process and once in a fresh one
with another hash seed). Every run folder records the versions (provenance.json) and the full
resolved scenario (scenario.toml), which loads back to the identical Scenario.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import mujoco
import pytest

from controller.params import Scenario
from controller.scenario import load_scenario, scenario_to_toml, with_overrides
from experiments.cli import main

RESULT_FILES = ("summary.json", "timeseries.csv")

# a short MuJoCo run that passes through an explicit neighbourhood (eq. 56/58 path active)
SHORT_RUN = ["--set", "trajectory.duration=0.5", "--set", "control.window=[0.2,0.35]"]


def _bytes(folder: Path) -> dict[str, bytes]:
    return {name: (folder / name).read_bytes() for name in RESULT_FILES}


def test_plan_of_the_paper_scenario_is_byte_identical_twice(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["plan", "--out", str(a)]) == 0
    assert main(["plan", "--out", str(b)]) == 0
    capsys.readouterr()
    assert _bytes(a) == _bytes(b)
    s = json.loads((a / "summary.json").read_text())
    assert s["completed"] is True and s["n_samples"] == 10001  # the full 10 s at 1 ms


def test_mujoco_run_is_byte_identical_in_this_and_a_fresh_process(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["run", *SHORT_RUN, "--quiet", "--out", str(a)]) == 0
    capsys.readouterr()
    env = dict(os.environ, PYTHONHASHSEED="12345")
    proc = subprocess.run(
        [sys.executable, "-m", "experiments.cli", "run", *SHORT_RUN, "--quiet", "--out", str(b)],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr
    assert _bytes(a) == _bytes(b)
    s = json.loads((a / "summary.json").read_text())
    assert s["completed"] is True and s["windows_s"] == [[0.2, 0.35]]
    assert s["n_samples"] == 501


def test_summary_holds_no_wall_time_or_host_data(tmp_path, capsys):
    """Nothing that varies between identical runs belongs in summary.json."""
    out = tmp_path / "r"
    assert main(["plan", "--set", "trajectory.duration=0.2", "--out", str(out)]) == 0
    capsys.readouterr()
    keys = set(json.loads((out / "summary.json").read_text()))
    suspicious = {k for k in keys if any(w in k.lower() for w in ("wall", "date", "host", "pid"))}
    assert not suspicious and "git_commit" not in keys


def test_provenance_records_versions_and_commit(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["run", "--set", "trajectory.duration=0.05", "--quiet", "--out", str(out)]) == 0
    capsys.readouterr()
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["asc_testbed"] == version("asc-testbed")
    assert prov["mujoco"] == mujoco.__version__
    assert prov["numpy"] == version("numpy")
    repo = Path(__file__).resolve().parents[1]
    head = subprocess.run(
        ["git", "rev-parse", "HEAD"], cwd=repo, capture_output=True, text=True, timeout=10
    )
    expected = head.stdout.strip() if head.returncode == 0 else None
    assert prov["git_commit"] == expected


NON_DEFAULT_TOML = """\
[system]
a0 = 0.55
m3 = 0.75
g = 9.80665
I3 = 0.0123

[trajectory]
start = [0.16, 0.05, 0.02]
velocity = [0.03, 0.01, -0.02]
duration = 0.3
elbows = [-1, 1]

[control]
actuated = ["R2", "L1", "R1", "L2"]
kp = 64
kd = 16.5
method = "none"
F0_max = 33.3
window = [0.1, 0.2]
weights = [1, 2.5, 0.3]

[sim]
timestep = 0.0002
integrator = "implicitfast"
solref = [0.001, 0.9]
solimp = [0.95, 0.99, 0.002]
tolerance = 1e-9
iterations = 50
plan_timestep = 0.002
"""


@pytest.mark.parametrize(
    "scn",
    [
        Scenario(),
        load_scenario(NON_DEFAULT_TOML, "non-default.toml"),
        with_overrides(
            Scenario(),
            trajectory={"start": (0.1 + 0.2 - 0.15, 0.05, 1 / 300), "duration": 7.0},
            control={"F0_max": 2.0 / 3.0, "kp": 1e-17, "window": (1.0 / 7.0, 2.0)},
        ),
    ],
    ids=["paper", "non-default", "awkward-floats"],
)
def test_scenario_toml_round_trips_to_the_identical_scenario(scn):
    back = load_scenario(scenario_to_toml(scn), "scenario.toml")
    assert back == scn
    assert scenario_to_toml(back) == scenario_to_toml(scn)


def test_run_folder_scenario_reloads_to_the_run_scenario(tmp_path, capsys):
    """The scenario.toml a run writes is the full resolved scenario of that run."""
    src = tmp_path / "non-default.toml"
    src.write_text(NON_DEFAULT_TOML)
    out = tmp_path / "r"
    rc = main(["plan", str(src), "--set", "control.kd=12", "--out", str(out)])
    capsys.readouterr()
    assert rc == 0
    expected = load_scenario(NON_DEFAULT_TOML, str(src), ["control.kd=12"])
    assert expected != Scenario()
    assert load_scenario((out / "scenario.toml").read_text(), "scenario.toml") == expected


def test_the_two_import_names_belong_to_this_distribution_only():
    """docs/design.md: controller and experiments stay top-level names; no other installed
    distribution may provide them in this environment."""
    from importlib.metadata import packages_distributions

    import controller
    import experiments

    pd = packages_distributions()
    for mod in (controller, experiments):
        assert set(pd.get(mod.__name__, [])) == {"asc-testbed"}, pd.get(mod.__name__)
        assert Path(mod.__file__).resolve().parent.parent == Path(__file__).resolve().parents[1]
