"""The plan and asc commands: outputs, and one-line errors with exit status 2."""

from __future__ import annotations

import csv
import io
import json
import os
import subprocess
import sys

import pytest

from experiments.cli import main

REQUIRED_SUMMARY = {
    "t_asc_s",
    "window_s",
    "energy_J",
    "net_work_J",
    "max_abs_torque_Nm",
    "max_abs_F0_N",
    "max_path_deviation_m",
    "completed",
    "error",
}
REQUIRED_COLUMNS = {
    "t",
    "tau_L1",
    "tau_L2",
    "tau_R1",
    "lam_L_x",
    "lam_L_y",
    "lam_L_m",
    "lam_R_x",
    "lam_R_y",
    "lam_R_m",
    "F0_raw",
    "F0",
    "in_window",
    "dev_P",
    "x_p",
    "y_p",
    "theta_b",
}


def test_plan_writes_summary_and_timeseries(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(
        [
            "plan",
            "--set",
            "trajectory.duration=3.5",
            "--set",
            "sim.plan_timestep=0.002",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    s = json.loads((out / "summary.json").read_text())
    assert REQUIRED_SUMMARY <= set(s)
    assert s["completed"] is True and s["error"] is None
    assert set(s["max_abs_torque_Nm"]) == {"L1", "L2", "R1"}
    assert s["t_asc_s"][0] == pytest.approx(3.04, abs=0.01)
    with (out / "timeseries.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert REQUIRED_COLUMNS <= set(rows[0])
    assert len(rows) == 1751
    assert {r["in_window"] for r in rows} == {"0", "1"}
    assert (out / "scenario.toml").exists() and (out / "provenance.json").exists()
    assert "energy=" in capsys.readouterr().out


def test_plan_reads_a_scenario_file_and_redundant_set(tmp_path):
    scn = tmp_path / "s.toml"
    scn.write_text(
        '[trajectory]\nduration = 1.0\n[control]\n'
        'actuated = ["L1", "L2", "R1", "R2"]\nmethod = "none"\n'
    )
    out = tmp_path / "run"
    assert main(["plan", str(scn), "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert set(s["max_abs_torque_Nm"]) == {"L1", "L2", "R1", "R2"} and s["t_asc_s"] == []


def test_plan_with_method_none_through_the_asc_is_not_completed(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(
        [
            "plan",
            "--set",
            "control.method=none",
            "--set",
            "trajectory.duration=3.5",
            "--out",
            str(out),
        ]
    )
    assert rc == 1
    s = json.loads((out / "summary.json").read_text())
    assert s["completed"] is False and "ASC of L1-L2-R1 at t = 3.0" in s["error"]


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--set", "control.F0_max=0"], "F0_max must be > 0"),
        (["--set", "control.F0_max=-5"], "F0_max must be > 0"),
        (["--set", "control.foo=1"], "unknown key 'foo' in [control]"),
        (["--set", "nosection.x=1"], "unknown section [nosection]"),
        (["--set", 'control.actuated=["L1","L2","Q7"]'], "unknown joint(s) Q7"),
        (["--set", 'control.actuated=["L1","L2"]'], "at least 3 must be actuated"),
        (["--set", 'control.kp="fast"'], "kp must be a number"),
        (["--set", "trajectory.start=[0.6,0.5,0.0]"], "arm L is out of reach at t = 0.0000 s"),
        (
            [
                "--set",
                "trajectory.start=[0.1582,0.0498,0.0]",
                "--set",
                "trajectory.velocity=[0.1,0.0,0.0]",
            ],
            "out of reach at t = ",
        ),
        (["--set", "control.weights=[1,0,1]"], "weights[1] must be > 0"),
        (["--set", "control.window=[3.3,2.8]"], "must satisfy 0 <= t0 < t1"),
        (["--set", "sim.timestep=0"], "timestep must be > 0"),
        (["--set", "system.m3=inf"], "m3 must be finite"),
        (["--set", 'control.method="magic"'], "method must be one of"),
        (
            ["--set", "control.method=paper", "--set", 'control.actuated=["L1","L2","R1","R2"]'],
            "bounds the internal force of a non-redundant set",
        ),
        (["--set", "noequals"], "expected section.key=value"),
    ],
)
def test_bad_input_is_one_line_error_with_status_2(tmp_path, capsys, args, fragment):
    out = tmp_path / "run"
    rc = main(["plan", *args, "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err
    assert fragment in err
    assert not (out / "summary.json").exists()


def test_malformed_toml_names_the_file(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[control\nkp = 1\n")
    assert main(["plan", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "bad.toml: malformed TOML" in err and err.count("\n") == 1


def test_asc_json_lists_all_twenty_sets(capsys):
    assert main(["asc", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data) == 20 and all(len(k.split("-")) == 3 for k in data)
    assert data["L1-L2-R1"][0] == pytest.approx(3.04, abs=0.01)


def test_console_script_runs():
    out = subprocess.run(
        [sys.executable, "-m", "experiments.cli", "asc"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0 and "L1-L2-R1" in out.stdout and "<- active" in out.stdout


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_compile_is_announced_once_on_a_terminal_only(monkeypatch):
    """A first run on an empty numba cache compiles for ~30 s: on a terminal one line says
    so at numba's first compile event of the process; captured or piped stderr (what the
    tests and scripts read) gets nothing."""
    from numba.core import event

    from experiments.output import progress

    monkeypatch.setattr(progress, "_announcing", False)
    monkeypatch.setattr(progress, "_listener", None)
    monkeypatch.setenv(progress.ANNOUNCE_ENV, "0")  # restored (unset) after the test
    assert progress.announce_compiles(io.StringIO()) is None  # not a terminal
    term = _Terminal()
    listener = progress.announce_compiles(term)
    try:
        assert listener is not None and progress.announce_compiles(term) is None  # once
        assert term.getvalue() == ""  # nothing before a compile
        for _ in range(2):
            with event.trigger_event("numba:compile", data={"dispatcher": None}):
                pass
        assert term.getvalue() == progress.COMPILE_NOTICE + "\n"
    finally:
        event.unregister("numba:compile", listener)


def test_the_cli_arms_the_notice_on_a_terminal_unless_quiet(monkeypatch, capsys):
    """main() arms it (and hands it to spawned workers through the environment) unless -q;
    a real compile then prints the one line, a second compile nothing."""
    import numba
    from numba.core import event

    from experiments.output import progress

    monkeypatch.setattr(progress, "_announcing", False)
    monkeypatch.setattr(progress, "_listener", None)
    monkeypatch.setenv(progress.ANNOUNCE_ENV, "0")  # restored (unset) after the test
    monkeypatch.delenv(progress.ANNOUNCE_ENV)
    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    assert main(["asc", "--json", "-q"]) == 0 and progress._listener is None
    assert main(["asc", "--json"]) == 0 and progress._listener is not None
    try:
        assert os.environ[progress.ANNOUNCE_ENV] == "1" and term.getvalue() == ""
        assert numba.njit(lambda x: x + 1.5)(1.0) == 2.5  # a compile (no cache)
        assert numba.njit(lambda x: x * 3.0)(1.0) == 3.0
        assert term.getvalue() == progress.COMPILE_NOTICE + "\n"
    finally:
        event.unregister("numba:compile", progress._listener)


@pytest.mark.parametrize("command", ["plan", "run"])
def test_every_run_folder_has_a_recording_unless_no_record(tmp_path, command):
    """Issue 11.2: `run --out x` wrote no recording.rrd, so `view x` failed."""
    sets = ["--set", "trajectory.duration=0.2", "--set", "sim.plan_timestep=0.002"]
    out = tmp_path / "r"
    assert main([command, *sets, "--out", str(out)]) == 0
    assert (out / "recording.rrd").stat().st_size > 0 and (out / "summary.json").exists()
    assert main(["view", "--print", str(out)]) == 0
    bare = tmp_path / "bare"
    assert main([command, *sets, "--out", str(bare), "--no-record"]) == 0
    assert (bare / "summary.json").exists() and not (bare / "recording.rrd").exists()
