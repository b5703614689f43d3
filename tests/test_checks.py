"""[checks]: CI gates on a run's summary (controller/checks.py), in plan, run, sweep, compare."""

from __future__ import annotations

import csv
import json

import pytest

from controller.checks import evaluate_checks, failure_lines
from controller.errors import ScenarioError
from controller.params import ChecksParams
from controller.scenario import load_scenario, scenario_to_toml
from experiments.cli import main

SHORT = ["--set", "trajectory.duration=3.5", "--set", "sim.plan_timestep=0.002"]


def _summary(tmp_path, name="r"):
    return json.loads((tmp_path / name / "summary.json").read_text())


def test_passing_checks_exit_0_and_are_listed(tmp_path, capsys):
    args = ["plan", *SHORT, "--set", "checks.max_abs_torque_Nm=25.0",
            "--set", "checks.max_abs_F0_N=55.0", "--set", "checks.max_path_deviation_m=0.3",
            "--no-record", "--out", str(tmp_path / "r")]  # fmt: skip
    assert main(args) == 0
    s = _summary(tmp_path)
    names = [(c["name"], c.get("joint")) for c in s["checks"]]
    assert names == [("max_abs_torque_Nm", "L1"), ("max_abs_torque_Nm", "L2"),
                     ("max_abs_torque_Nm", "R1"), ("max_abs_F0_N", None),
                     ("max_path_deviation_m", None), ("require_completed", None)]  # fmt: skip
    assert all(c["passed"] for c in s["checks"]) and s["checks_passed"] is True
    # the values are the summary's peaks
    assert s["checks"][0]["value"] == s["max_abs_torque_Nm"]["L1"]
    assert s["checks"][3]["value"] == s["max_abs_F0_N"]
    assert "check failed" not in capsys.readouterr().err


def test_a_failed_check_is_one_line_each_and_exit_1(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text("[trajectory]\nduration = 3.5\n[sim]\nplan_timestep = 0.002\n"
                 "[checks]\nmax_abs_torque_Nm = {L1 = 10.0, R1 = 25.0}\n"
                 "max_weld_violation_m = 1e-6\n")  # fmt: skip
    assert main(["plan", str(f), "--no-record", "--out", str(tmp_path / "r")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("check failed: max_abs_torque_Nm L1 = 19.13 N m")
    assert err[0].endswith("> 10 N m")
    s = _summary(tmp_path)
    (l1, r1, weld, done) = s["checks"]
    assert (l1["joint"], l1["passed"], r1["joint"], r1["passed"]) == ("L1", False, "R1", True)
    assert weld["value"] is None and weld["passed"] is None  # plan: no welds, not applicable
    assert done["passed"] is True and s["checks_passed"] is False


def test_weld_check_applies_to_mujoco_runs(tmp_path):
    args = ["run", "--set", "trajectory.duration=0.2", "--set", "checks.max_weld_violation_m=1e-12",
            "--no-record", "--quiet", "--out", str(tmp_path / "r")]  # fmt: skip
    assert main(args) == 1
    (weld, done) = _summary(tmp_path)["checks"]
    assert weld["passed"] is False and 1e-12 < weld["value"] < 1e-6  # m, the soft welds
    assert done["passed"] is True


def test_require_completed_can_be_switched_off():
    s = {"completed": False, "max_abs_torque_Nm": {"L1": 3.0}}
    on = evaluate_checks(ChecksParams(), s, mujoco=True)
    assert on == [{"name": "require_completed", "limit": True, "value": False, "unit": "",
                   "passed": False}]  # fmt: skip
    assert failure_lines(on) == ["check failed: require_completed: the run did not complete"]
    assert evaluate_checks(ChecksParams(require_completed=False), s, mujoco=True) == []


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("checks.max_abs_torque=3", "unknown key 'max_abs_torque' in [checks]"),
        ("checks.max_abs_torque_Nm=-3", "[checks] max_abs_torque_Nm must be > 0"),
        ("checks.max_abs_torque_Nm={L1=0}", "max_abs_torque_Nm.L1 must be > 0"),
        ("checks.max_abs_torque_Nm={L7=3.0}", "unknown joint(s) L7"),
        ("checks.max_abs_torque_Nm={R2=3.0}", "names R2, which is not actuated"),
        ("checks.max_abs_torque_Nm={}", "must not be an empty table"),
        ("checks.max_abs_F0_N=true", "must be a number"),
        ("checks.require_completed=1", "must be true or false"),
    ],
)
def test_bad_checks_are_one_line_and_exit_2(tmp_path, capsys, override, message):
    out = tmp_path / "r"
    assert main(["plan", "--set", override, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and len(err.strip().splitlines()) == 1
    assert message in err, err
    assert not out.exists()


def test_checks_round_trip_through_scenario_toml():
    scn = load_scenario("[checks]\nmax_abs_torque_Nm = {R1 = 25, L2 = 12.0}\nmax_abs_F0_N = 55\n")
    assert scn.checks.max_abs_torque_Nm == (("L2", 12.0), ("R1", 25.0))  # order L1..R3
    assert load_scenario(scenario_to_toml(scn)) == scn
    with pytest.raises(ScenarioError, match="checks"):
        load_scenario("[checks]\nmax_abs_torque_Nm = [1, 2]\n")


def test_sweep_csv_has_checks_passed_and_a_failed_check_fails_the_sweep(tmp_path, capsys):
    f = tmp_path / "sweep.toml"
    f.write_text('[sweep]\nset = ["trajectory.duration=3.5", "checks.max_abs_F0_N=55.0"]\n'
                 "F0_max = [50, 70]\n")  # fmt: skip
    rc = main(["sweep", str(f), "--out", str(tmp_path / "o"), "--workers", "1", "--quiet",
               "--no-record", "--no-figures"])  # fmt: skip
    assert rc == 1  # F0* = 70 N exceeds the 55 N gate
    rows = list(csv.DictReader((tmp_path / "o" / "sweep.csv").open()))
    assert [(r["name"], r["completed"], r["checks_passed"]) for r in rows] == [
        ("F0star_50", "true", "true"), ("F0star_70", "true", "false")]  # fmt: skip
    err = capsys.readouterr().err
    assert "check failed: F0star_70: max_abs_F0_N = 70" in err and "F0star_50" not in err


def test_checks_line_counts_only_the_limits_that_apply():
    """A limit that does not apply to the run (passed None: a slip limit on welds) counts
    neither as passed nor as failed (a stranger read "0 of 1 limits passed; the failures
    on stderr" with nothing on stderr and exit 0)."""
    from experiments.commands.run import checks_line

    na = {"name": "max_slip_m", "passed": None}
    ok = {"name": "max_abs_F0_N", "passed": True}
    bad = {"name": "max_abs_torque_Nm", "passed": False, "joint": "L1"}
    done = {"name": "require_completed", "passed": True}
    assert checks_line([done], "joint") is None
    assert checks_line([na, done], "joint") == "  checks: no limit applies to this run (max_slip_m)"
    line = checks_line([na, ok, done], "joint")
    assert line.startswith("  checks: 1 of 1 limits passed") and "failures" not in line
    assert line.endswith("; not applicable to this run: max_slip_m")
    line = checks_line([ok, bad, done], "motor")
    assert line.startswith("  checks: 1 of 2 limits passed (one per motor")
    assert line.endswith("; the failures on stderr")
    # a run that stopped: its peaks are those before the stop (not a pass of the whole run)
    line = checks_line([ok, done], "joint", completed=False)
    assert line.startswith("  checks: 1 of 1 limits passed by the peaks before the run stopped")
    assert "require_completed is the run's completion" in line
    # require_completed = false (not among the checks): the line says so, not the default
    line = checks_line([ok], "joint", completed=False)
    assert "require_completed = false" in line and "run's completion" not in line
