"""Command-line conventions: --version, -q/--quiet on every command, "did you mean" for a
mistyped section or key, a hint for a list the shell split at a space."""

from __future__ import annotations

import subprocess
import sys
from importlib.metadata import version

import pytest

from controller.errors import ScenarioError
from controller.scenario import load_scenario
from experiments import cli

CLI = [sys.executable, "-m", "experiments.cli"]


def test_version():
    p = subprocess.run([*CLI, "--version"], capture_output=True, text=True)
    assert p.returncode == 0 and p.stdout.strip() == f"asc-testbed {version('asc-testbed')}"


def test_quiet_on_every_command():
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, sp in sub.choices.items():
        opts = {o for a in sp._actions for o in a.option_strings}
        assert {"-q", "--quiet"} <= opts, name


@pytest.mark.parametrize("sets,msg", [
    (["control.F0max=3"], "unknown key 'F0max' in [control] (did you mean 'F0_max'?)"),
    (["contrl.kp=3"], "unknown section [contrl] (did you mean 'control'?)"),
    (["system.kp=3"], "unknown key 'kp' in [system] (it is a key of [control])"),
    (["sensors.seeds=1"], "(did you mean 'seed'?)"),
])  # fmt: skip
def test_did_you_mean(sets, msg):
    with pytest.raises(ScenarioError) as e:
        load_scenario(overrides=sets)
    assert msg in str(e.value)


def test_did_you_mean_in_a_file():
    with pytest.raises(ScenarioError, match=r"unknown section \[sensor\] \(did you mean "
                                            r"'sensors'\?\)"):  # fmt: skip
        load_scenario("[sensor]\nseed = 1\n", "f.toml")


def test_unquoted_list_split_by_the_shell(tmp_path):
    p = subprocess.run([*CLI, "run", "--set", "control.window=[2.7,", "3.4]", "--out",
                        str(tmp_path / "x")], capture_output=True, text=True)  # fmt: skip
    assert p.returncode == 2 and p.stderr.count("\n") == 1
    assert "the shell split" in p.stderr and "--set 'control.window=[2.7, 3.4]'" in p.stderr
    with pytest.raises(ScenarioError, match="an unfinished list; the shell split it"):
        load_scenario(overrides=["control.window=[2.7,"])
