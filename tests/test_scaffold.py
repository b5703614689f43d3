"""``asc-testbed new-controller``: the projects it writes pass their own tests.

References: the generated project's own pytest run in a fresh process (the claim "passes out
of the box", with the scenario exactly as written); the PD law written out here from the
plan table; the Python and the C template against each other (two implementations of the
same law); a controller without gains, which must fail the same checks.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest

import asc_testbed
from asc_testbed.scaffold import ScaffoldError, new_controller
from controller.contract import Observation

ROOT = Path(__file__).resolve().parents[1]
HEADER = ROOT / "asc_testbed" / "include" / "asc_controller.h"
CC = shutil.which(os.environ.get("CC", "cc"))


def _env() -> dict[str, str]:
    """The environment of a user's shell: asc_testbed importable, the venv's tools on PATH."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    return env


def _own_pytest(folder: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider"],
                          cwd=folder, env=_env(), capture_output=True, text=True,
                          timeout=300)  # fmt: skip


def _cli(argv: list[str], capsys) -> tuple[int, str, str]:
    """The command through experiments.cli.main (argparse's errors exit with SystemExit 2)."""
    from experiments import cli

    try:
        code = cli.main(argv)
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


def test_python_project_passes_its_own_test(tmp_path, capsys):
    proj = tmp_path / "my-controller"
    code, out, err = _cli(["new-controller", str(proj)], capsys)
    assert code == 0, err
    names = {str(p.relative_to(proj)) for p in proj.rglob("*") if p.is_file()}
    assert names == {"controller_impl.py", "scenario.toml", "test_controller.py", "README.md",
                     ".gitignore", ".github/workflows/controller.yml"}  # fmt: skip
    assert "controller.py" not in names  # it would shadow the testbed's package controller
    run = _own_pytest(proj)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "1 passed" in run.stdout


def test_scenario_and_workflow_as_documented(tmp_path):
    new_controller(tmp_path / "p")
    text = (tmp_path / "p" / "scenario.toml").read_text()
    assert 'controller = "controller_impl.py:Controller"' in text  # relative in the file
    scn = asc_testbed.load_scenario(tmp_path / "p" / "scenario.toml")
    ref = scn.control.controller
    assert ref == f"{(tmp_path / 'p' / 'controller_impl.py').resolve()}:Controller"
    assert scn.control.rate_hz == 1000.0
    assert scn.trajectory.duration == 2.0
    assert scn.checks.max_abs_torque_Nm == 5.0 and scn.checks.max_path_deviation_m == 0.002
    yaml = pytest.importorskip("yaml")
    wf = yaml.safe_load((tmp_path / "p" / ".github/workflows/controller.yml").read_text())
    job = wf["jobs"]["test"]
    assert job["env"]["ASC_TESTBED"] == f"asc-testbed=={version('asc-testbed')}"
    runs = " ".join(s.get("run", "") for s in job["steps"])
    assert 'pip install "$ASC_TESTBED"' in runs and "python -m pytest" in runs


def test_generated_python_passes_ruff(tmp_path):
    ruff = shutil.which("ruff", path=str(Path(sys.executable).parent))
    if ruff is None:
        pytest.skip("ruff is not installed beside the interpreter")
    new_controller(tmp_path / "p")
    r = subprocess.run([ruff, "check", "--no-cache", "--isolated", "--line-length", "100",
                        "--select", "E,F,W,I,B,UP", str(tmp_path / "p")],
                       capture_output=True, text=True)  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr


def test_python_template_is_the_pd_law(tmp_path):
    new_controller(tmp_path / "p")
    scn = asc_testbed.load_scenario(tmp_path / "p" / "scenario.toml")
    from experiments.plugins.base import _import_python, make_spec

    spec = make_spec(scn)
    ctl = _import_python(scn.control.controller)(spec)
    ctl.reset(0)
    i = 700  # a tick
    row = dict(zip(spec.plan_columns, spec.plan_table[i], strict=True))
    rng = np.random.default_rng(1)
    q = np.array([row[f"q_{j}"] for j in spec.joints]) + rng.normal(0, 0.01, 6)
    dq = np.array([row[f"dq_{j}"] for j in spec.joints]) + rng.normal(0, 0.1, 6)
    obs = Observation(tick=i, t=i * spec.period_s, q=q, dq=dq, wrench=np.zeros(6),
                      tau_applied=np.zeros(3))  # fmt: skip
    tau, diag = ctl.step(obs)
    kp, kd = 400.0, 9.0  # scenario.toml's [control.params]
    for m, j in enumerate(("L1", "L2", "R1")):
        k = spec.joints.index(j)
        expect = kp * (row[f"q_{j}"] - q[k]) + kd * (row[f"dq_{j}"] - dq[k])
        assert tau[m] == pytest.approx(expect, rel=1e-12, abs=1e-12)
    err = max(abs(row[f"q_{j}"] - q[spec.joints.index(j)]) for j in ("L1", "L2", "R1"))
    assert diag["tracking_error_rad"] == pytest.approx(err, rel=1e-12)


def test_the_checks_fail_without_control(tmp_path):
    """The gates bite: the same project with kp = kd = 0 lets the chain fall."""
    new_controller(tmp_path / "p")
    scn = asc_testbed.load_scenario(tmp_path / "p" / "scenario.toml",
                                    ["control.params.kp=0.0", "control.params.kd=0.0",
                                     "trajectory.duration=0.3"])  # fmt: skip
    s = asc_testbed.run(scn).summary()
    assert not s["checks_passed"]
    dev = next(c for c in s["checks"] if c["name"] == "max_path_deviation_m")
    assert dev["passed"] is False and dev["value"] > 0.01


def test_refuses_a_folder_that_is_not_empty(tmp_path, capsys):
    proj = tmp_path / "busy"
    proj.mkdir()
    (proj / "notes.txt").write_text("mine")
    code, out, err = _cli(["new-controller", str(proj)], capsys)
    assert code == 2
    assert err.startswith("error: ") and err.count("\n") == 1
    assert str(proj) in err and "not empty" in err
    assert sorted(p.name for p in proj.iterdir()) == ["notes.txt"]  # nothing written
    with pytest.raises(ScaffoldError, match="not a folder"):
        new_controller(proj / "notes.txt")
    with pytest.raises(ScaffoldError, match="--lang 'rust'"):
        new_controller(tmp_path / "x", lang="rust")
    assert not (tmp_path / "x").exists()
    code, _, err = _cli(["new-controller", str(tmp_path / "y"), "--lang", "rust"], capsys)
    assert code == 2 and "invalid choice" in err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert "scenario.toml" in {str(p) for p in new_controller(empty, lang="python")}


needs_c = pytest.mark.skipif(not HEADER.is_file() or CC is None,
                             reason="needs asc_testbed/include/asc_controller.h and a C "
                                    "compiler (cc or $CC)")  # fmt: skip


def _compile(src: Path) -> Path:
    lib = src.parent / "libcontroller.so"
    subprocess.run([CC, "-O2", "-shared", "-fPIC", "-std=c99", "-Wall", "-Wextra", "-Werror",
                    "-pedantic", "-I", asc_testbed.include_dir(), str(src), "-o", str(lib),
                    "-lm"], check=True, capture_output=True, text=True)  # fmt: skip
    return lib


@needs_c
def test_c_project_compiles_and_passes_its_own_test(tmp_path):
    proj = tmp_path / "c-controller"
    files = {str(p) for p in new_controller(proj, lang="c")}
    assert {"controller.c", "scenario.toml", "test_controller.py"} <= files
    assert _compile(proj / "controller.c").is_file()  # strict: -Wall -Wextra -Werror -pedantic
    pytest.importorskip("experiments.plugins.c_abi", reason="the C supplier is not there yet")
    run = _own_pytest(proj)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "1 passed" in run.stdout


@needs_c
def test_c_template_equals_python_template(tmp_path):
    """Two implementations of the same PD: the same MuJoCo trajectory."""
    pytest.importorskip("experiments.plugins.c_abi", reason="the C supplier is not there yet")
    new_controller(tmp_path / "py")
    new_controller(tmp_path / "c", lang="c")
    _compile(tmp_path / "c" / "controller.c")
    ov = ["trajectory.duration=0.3", "sensors.position_noise_rad=1e-4", "sensors.seed=3"]
    a = asc_testbed.run(asc_testbed.load_scenario(tmp_path / "py" / "scenario.toml", ov))
    b = asc_testbed.run(asc_testbed.load_scenario(tmp_path / "c" / "scenario.toml", ov))
    assert a.completed and b.completed
    np.testing.assert_allclose(b.tau, a.tau, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-12)
    assert np.abs(a.tau).max() > 0.5  # N m: the law acts (holds the chain against gravity)
