"""User controllers in the studies: a sweep over control.params, compare beside the built-in
methods, robustness on the same plants, a worker that dies, a controller file that changes."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

CLI = [sys.executable, "-m", "experiments.cli"]

PD = """
import os, signal
import numpy as np

class PD:
    def __init__(self, spec):
        self.spec = spec
        self.idx = [spec.joints.index(j) for j in spec.actuated]
        self.kp = float(spec.params.get("kp", 3.0))
        self.flag = spec.params.get("kill_flag", "")

    def reset(self, seed):
        pass

    def step(self, obs):
        if self.flag and obs.tick == 50 and self.kp == 2.0 and os.path.exists(self.flag):
            os.kill(os.getpid(), signal.SIGKILL)      # what the OOM killer does
        p = self.spec.plan(obs.t)
        e = p["q"][self.idx] - obs.q[self.idx]
        return self.kp * e + 0.3 * (p["dq"][self.idx] - obs.dq[self.idx])
"""


@pytest.fixture()
def pd_file(tmp_path):
    f = tmp_path / "pd_law.py"
    f.write_text(textwrap.dedent(PD))
    return f


def _sweep(tmp_path, pd_file, flag):
    body = f"""
        [sweep]
        F0_max = [50.0]
        set = ["control.controller=\\"{pd_file}:PD\\"", "control.rate_hz=1000",
               "trajectory.duration=0.2", "control.params.kill_flag=\\"{flag}\\""]
        [sweep.grid]
        "control.params.kp" = [1.0, 2.0, 3.0]
        """
    f = tmp_path / "sweep.toml"
    f.write_text(textwrap.dedent(body))
    return f


def _robustness_study(path, ref):
    """A small robustness study file: paper and the controller ref as "mine", 2 plants at
    ±10 %, 0.2 s at 1 kHz."""
    path.write_text(textwrap.dedent(f"""
        [robustness]
        methods = ["paper"]
        samples = 2
        levels = [0.1]
        set = ["trajectory.duration=0.2", "control.rate_hz=1000"]
        [robustness.controllers]
        mine = "{ref}"
        """))
    return path


def _run(args):
    """The command in a process of its own: for the runs that kill their process (a worker's
    SIGKILL, a C library's SIGSEGV) and need the process boundary to be what is tested."""
    return subprocess.run([*CLI, *args], capture_output=True, text=True)


def _main(args):
    """The command through experiments.cli.main in this process (what ``python -m
    experiments.cli`` calls, without the ~1.5 s of a new process's imports and kernel loads);
    returncode, stdout and stderr as subprocess.run gives them. The studies' worker
    processes are spawned, as from the console."""
    import contextlib
    import io
    from types import SimpleNamespace

    from experiments import cli

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = cli.main(args)
        except SystemExit as exc:  # argparse's usage errors
            code = exc.code
    return SimpleNamespace(returncode=code, stdout=out.getvalue(), stderr=err.getvalue())


def test_dead_worker_costs_one_run_and_resume_keeps_it(tmp_path, pd_file):
    flag = tmp_path / "kill"
    flag.write_text("1")
    sw = _sweep(tmp_path, pd_file, flag)
    out = tmp_path / "out"
    args = ["sweep", str(sw), "--out", str(out), "--workers", "2", "--no-record",
            "--no-figures", "--quiet"]  # fmt: skip
    p = _run(args)
    assert p.returncode == 1, p.stderr
    rows = {r["name"]: r for r in csv.DictReader((out / "sweep.csv").open())}
    dead = [n for n in rows if "kp_2" in n]
    assert len(rows) == 3 and len(dead) == 1
    assert rows[dead[0]]["error"] == "worker died: signal 9 (SIGKILL)"
    assert all(rows[n]["completed"] == "true" for n in rows if n not in dead)
    assert not (out / dead[0]).exists()  # no folder that looks like a result
    # the summary lines name the dead worker's run
    assert f"lost with their worker: {dead[0]} (worker died: signal 9 (SIGKILL))" in p.stdout
    assert not list(out.glob(".*.tmp-*"))
    # a resume keeps the recorded failure; --retry-failed runs it again
    p = _run(args)  # (its own process: while the flag exists a resume that ran the dead run
    # again, in this process with one run to do, would kill the test session)
    assert p.returncode == 1 and "(0 run now, 3 complete already)" in p.stdout
    flag.unlink()
    p = _main([*args, "--retry-failed"])
    assert p.returncode == 0, p.stdout + p.stderr
    rows = {r["name"]: r for r in csv.DictReader((out / "sweep.csv").open())}
    assert rows[dead[0]]["completed"] == "true"


def test_changed_controller_file_refuses_resume(tmp_path, pd_file):
    sw = _sweep(tmp_path, pd_file, "")
    out = tmp_path / "out"
    args = ["sweep", str(sw), "--out", str(out), "--workers", "1", "--no-record",
            "--no-figures", "--quiet"]  # fmt: skip
    assert _main(args).returncode == 0
    summary = out / "F0star_50__control.params.kp_1" / "summary.json"
    peak = json.loads(summary.read_text())["max_abs_torque_Nm"]
    pd_file.write_text(pd_file.read_text().replace("0.3 * (", "0.6 * ("))  # tuned: kd
    p = _main(args)
    assert p.returncode == 2
    assert p.stderr.startswith("error: ") and "changed since this run was written" in p.stderr
    assert _main([*args, "--force"]).returncode == 0
    # the edited file ran, not the module this process imported before (keyed by its bytes)
    assert json.loads(summary.read_text())["max_abs_torque_Nm"] != peak


def test_compare_and_robustness_take_controllers(tmp_path, pd_file):
    out = tmp_path / "cmp"
    p = _main(["compare", "--methods", "paper", "--controller", f"mine={pd_file}:PD", "--set",
              "trajectory.duration=0.3", "--set", "control.rate_hz=1000", "--out", str(out),
              "--no-record", "--quiet"])  # fmt: skip
    assert p.returncode == 0, p.stderr
    rows = {r["method"]: r for r in csv.DictReader((out / "compare.csv").open())}
    assert set(rows) == {"paper", "mine"} and rows["mine"]["completed"] == "true"
    s = json.loads((out / "mine" / "summary.json").read_text())
    assert s["controller"].endswith("pd_law.py:PD") and s["controller_ticks"] == 301
    assert float(rows["mine"]["max_abs_torque_Nm"]) == pytest.approx(
        max(s["max_abs_torque_Nm"].values()), rel=1e-12)
    p = _main(["compare", "--methods", "paper", "--controller", "paper=x.py:C", "--out",
              str(tmp_path / "c2")])  # fmt: skip
    assert p.returncode == 2 and "the name of a built-in method" in p.stderr
    study = _robustness_study(tmp_path / "rob.toml", f"{pd_file.name}:PD")
    out = tmp_path / "rob"
    p = _main(["robustness", str(study), "--out", str(out), "--workers", "2", "--no-record",
              "--no-figures", "--quiet"])  # fmt: skip
    assert p.returncode in (0, 1), p.stderr
    runs = list(csv.DictReader((out / "runs.csv").open()))
    mine = [r for r in runs if r["method"] == "mine"]
    paper = [r for r in runs if r["method"] == "paper"]
    assert len(mine) == len(paper) == 2
    # the same drawn plants for the controller as for the method
    for a, b in zip(sorted(mine, key=lambda r: r["sample"]),
                    sorted(paper, key=lambda r: r["sample"]), strict=True):
        assert a["plant.m3"] == b["plant.m3"] and a["plant.m1"] == b["plant.m1"]


def test_dead_dask_worker_costs_one_run(tmp_path, pd_file):
    """On a Dask LocalCluster a worker killed by its run (SIGKILL) is restarted by its nanny;
    after the scheduler's allowed-failures the task ends as KilledWorker: that run is
    recorded as failed and the others complete."""
    distributed = pytest.importorskip("distributed")
    import dask

    flag = tmp_path / "kill"
    flag.write_text("1")
    sw = _sweep(tmp_path, pd_file, flag)
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                      dashboard_address=None,
                                      host="127.0.0.1") as cluster:  # fmt: skip
            out = tmp_path / "out"
            p = _run(["sweep", str(sw), "--out", str(out), "--scheduler",
                      cluster.scheduler_address, "--no-record", "--no-figures",
                      "--quiet"])  # fmt: skip
    assert p.returncode == 1, p.stdout + p.stderr
    rows = {r["name"]: r for r in csv.DictReader((out / "sweep.csv").open())}
    dead = [n for n in rows if "kp_2" in n]
    assert len(dead) == 1 and rows[dead[0]]["error"].startswith("worker died: KilledWorker")
    assert all(rows[n]["completed"] == "true" for n in rows if n not in dead)


CRASH_C = r"""
#include "asc_controller.h"
#include <stdlib.h>
typedef struct { int n; double crash; } c_t;
ASC_EXPORT int asc_abi_version(void) { return ASC_ABI_VERSION; }
ASC_EXPORT void* asc_create(const asc_spec* s, char* err, int len) {
    c_t* c = calloc(1, sizeof(c_t));
    c->n = s->n_actuated;
    c->crash = asc_spec_param(s, "crash", 0.0);
    return c;
}
ASC_EXPORT int asc_reset(void* p, uint64_t seed) { return 0; }
ASC_EXPORT int asc_step(void* p, const double* obs, int n_obs, double* tau, int n_tau,
                        double* diag, int n_diag) {
    c_t* c = (c_t*)p;
    if (c->crash == 1.0 && obs[0] == 20.0) { volatile int* z = NULL; *z = 1; }  /* SIGSEGV */
    for (int m = 0; m < n_tau; m++) tau[m] = 0.0;
    return 0;
}
ASC_EXPORT void asc_destroy(void* p) { free(p); }
"""


def test_crashing_c_controller_costs_one_run(tmp_path):
    import shutil

    if shutil.which("cc") is None:
        pytest.skip("needs a C compiler (cc)")
    from experiments.commands.build_controller import build_controller

    src = tmp_path / "crash.c"
    src.write_text(CRASH_C)
    lib = build_controller(src)
    sw = tmp_path / "sweep.toml"
    sw.write_text(textwrap.dedent(f"""
        [sweep]
        F0_max = [50.0]
        set = ["control.controller=\\"{lib}\\"", "control.rate_hz=1000",
               "trajectory.duration=0.1"]
        [sweep.grid]
        "control.params.crash" = [0.0, 1.0, 2.0]
        """))
    out = tmp_path / "out"
    # one worker: a C controller still runs in a worker process, so the study survives
    p = _run(["sweep", str(sw), "--out", str(out), "--workers", "1", "--no-record",
              "--no-figures", "--quiet"])  # fmt: skip
    assert p.returncode == 1, p.stdout + p.stderr
    rows = {r["name"]: r for r in csv.DictReader((out / "sweep.csv").open())}
    bad = [n for n in rows if "crash_1" in n]
    assert len(rows) == 3 and len(bad) == 1
    assert rows[bad[0]]["error"] == "controller crashed: signal 11 (SIGSEGV)"
    assert all(rows[n]["completed"] == "true" for n in rows if n not in bad)
    # compare: the crashing controller's row, the others complete
    p = _run(["compare", "--methods", "paper", "--controller", f"bad={lib}", "--set",
              "control.params.crash=1", "--set", "trajectory.duration=0.1", "--set",
              "control.rate_hz=1000", "--out", str(tmp_path / "cmp"), "--no-record",
              "--quiet"])  # fmt: skip
    assert p.returncode == 0, p.stderr
    assert "bad: controller crashed: signal 11 (SIGSEGV)" in p.stdout
    rows = {r["method"]: r for r in csv.DictReader((tmp_path / "cmp" / "compare.csv").open())}
    assert rows["paper"]["completed"] == "true" and rows["bad"]["completed"] == "false"


def test_compare_rows_of_methods_ignore_the_scenarios_own_controller(tmp_path, pd_file):
    """A scenario that names a controller: the methods' rows run the built-in laws (a
    stranger's compare once ran the scenario's controller in every row), the --controller
    row runs the controller."""
    scn = tmp_path / "mine.toml"
    scn.write_text(f'[control]\ncontroller = "{pd_file}:PD"\nrate_hz = 1000.0\n'
                   '[control.params]\nkp = 3.0\n[trajectory]\nduration = 0.3\n')  # fmt: skip
    out = tmp_path / "cmp"
    p = _main(["compare", str(scn), "--methods", "paper,pd", "--controller",
              f"mine={pd_file}:PD", "--out", str(out), "--no-record", "--quiet"])  # fmt: skip
    assert p.returncode == 0, p.stderr
    s = {m: json.loads((out / m / "summary.json").read_text()) for m in ("paper", "pd", "mine")}
    assert "controller" not in s["paper"] and s["paper"]["method"] == "paper"
    assert s["pd"]["method"] == "pd" and s["pd"]["controller"].startswith("method pd")
    assert s["mine"]["method"] == "controller" and s["mine"]["controller"].endswith(":PD")
    assert s["paper"]["max_abs_torque_Nm"] != s["mine"]["max_abs_torque_Nm"]


def test_a_user_controller_ignores_the_builtin_methods_set_rules(tmp_path, pd_file):
    """control.method = 'paper' (the default) needs 3 joints; with a controller of its own the
    method is unused, so 4 motors are accepted."""
    from controller.scenario import load_scenario

    s = load_scenario(overrides=[f"control.controller={pd_file}:PD",
                                 'control.actuated=["L1", "L2", "R1", "R2"]'])  # fmt: skip
    assert s.control.actuated == ("L1", "L2", "R1", "R2")


def test_an_unloadable_controller_is_bad_input_before_anything_runs(tmp_path, pd_file):
    """compare, sweep and robustness with a controller that cannot be loaded: exit 2, one
    line, nothing written, an earlier result in --out as it was (a stranger's audit found
    compare writing every built-in row first and sweep counting it as 9 failed runs). A
    constructor that raises is found only by creating the controller: compare runs the
    controllers' rows first and writes nothing until every row ran."""
    (tmp_path / "boom.py").write_text(textwrap.dedent("""
        class Boom:
            def __init__(self, spec): raise RuntimeError("bad gain")
            def reset(self, seed): pass
            def step(self, obs): return [0.0, 0.0, 0.0]
        class NoStep:
            def __init__(self, spec): pass
            def reset(self, seed): pass
        """))
    common = ["--set", "trajectory.duration=0.2", "--set", "control.rate_hz=1000",
              "--no-record", "--quiet"]  # fmt: skip
    out = tmp_path / "cmp"
    p = _main(["compare", "--methods", "paper", "--controller", f"mine={pd_file}:PD",
              "--out", str(out), *common])  # fmt: skip
    assert p.returncode == 0, p.stderr
    before = {f.relative_to(out): f.read_bytes() for f in out.rglob("*") if f.is_file()}
    assert Path("paper/summary.json") in before and Path("compare.csv") in before
    for ref, msg in ((f"{tmp_path}/missing.py:X", "no file"),
                     (f"{tmp_path}/boom.py:Nope", "has no 'Nope'"),
                     (f"{tmp_path}/boom.py:NoStep", r"has no step() method"),
                     (f"{tmp_path}/boom.py:Boom", "creating the controller raised "
                      "RuntimeError: bad gain")):  # fmt: skip
        p = _main(["compare", "--methods", "paper", "--controller", f"mine={ref}", "--out",
                  str(out), *common])  # fmt: skip
        assert p.returncode == 2, (ref, p.stdout, p.stderr)
        assert p.stderr.startswith("error: ") and p.stderr.strip().count("\n") == 0, p.stderr
        assert msg in p.stderr, p.stderr
        after = {f.relative_to(out): f.read_bytes() for f in out.rglob("*") if f.is_file()}
        assert after == before, ref  # the earlier result, byte for byte
        assert not list(out.glob(".compare-tmp-*"))  # no staging folder left
    p = _main(["compare", "--methods", "paper", "--controller", f"mine={tmp_path}/boom.py:Boom",
              "--out", str(tmp_path / "new"), *common])  # fmt: skip
    assert p.returncode == 2 and not (tmp_path / "new").exists()
    assert not list(tmp_path.glob(".new.compare-tmp-*"))
    sw = tmp_path / "sweep.toml"
    sw.write_text(textwrap.dedent(f"""
        [sweep]
        F0_max = [50.0]
        set = ["control.controller=\\"{tmp_path}/nofile.py:X\\"", "control.rate_hz=1000",
               "trajectory.duration=0.2"]
        [sweep.grid]
        "control.params.kp" = [1.0, 2.0]
        """))
    p = _main(["sweep", str(sw), "--out", str(tmp_path / "sw"), "--no-record", "--no-figures",
              "--quiet"])  # fmt: skip
    assert p.returncode == 2 and "no file" in p.stderr and p.stderr.count("\n") == 1, p.stderr
    assert not (tmp_path / "sw").exists()
    study = _robustness_study(tmp_path / "rob.toml", "boom.py:NoStep")
    p = _main(["robustness", str(study), "--out", str(tmp_path / "rob"), "--no-record",
              "--no-figures", "--quiet"])  # fmt: skip
    assert p.returncode == 2 and "has no step() method" in p.stderr, p.stderr
    assert not (tmp_path / "rob").exists()


def test_compare_keeps_a_users_files_in_a_rows_folder(tmp_path, pd_file):
    """A row's folder in --out may hold the user's own files (the controller's source in a
    folder of its row's name, a reviewer's case): compare replaces the earlier run's files
    there, removes those the new run does not write, and leaves the rest; a row whose path
    is a file is refused before any run; a staging folder left by a killed compare goes."""
    import shutil

    out = tmp_path / "cmp"
    mine = out / "mine"
    mine.mkdir(parents=True)
    shutil.copy(pd_file, mine / "pd_law.py")
    (mine / "notes.txt").write_text("keep")
    (mine / "recording.rrd").write_bytes(b"an earlier run's")
    stale = out / ".compare-tmp-999999999"  # no such process
    stale.mkdir()
    common = ["--set", "trajectory.duration=0.2", "--set", "control.rate_hz=1000",
              "--no-record", "--quiet"]  # fmt: skip
    p = _main(["compare", "--methods", "none", "--controller", f"mine={mine / 'pd_law.py'}:PD",
              "--out", str(out), *common])  # fmt: skip
    assert p.returncode == 0, p.stderr
    # (the controller is run from its source: no __pycache__ beside it)
    assert sorted(f.name for f in mine.iterdir()) == [
        "notes.txt", "pd_law.py", "provenance.json", "scenario.toml", "summary.json",
        "timeseries.csv"]  # fmt: skip
    assert (mine / "notes.txt").read_text() == "keep"
    assert json.loads((mine / "summary.json").read_text())["completed"] is True
    assert not stale.exists() and not list(out.glob(".compare-tmp-*"))
    (out / "none").rename(out / "none.bak")
    (out / "none").write_text("a file")
    p = _main(["compare", "--methods", "none", "--out", str(out), *common])
    assert p.returncode == 2 and "exists and is not a folder" in p.stderr, p.stderr
    assert (out / "none").read_text() == "a file"


def test_compare_names_the_run_folders_of_an_earlier_compare(tmp_path):
    """A compare into the folder of an earlier one with more rows leaves those rows' folders
    as they were (nothing of the user's is deleted) and says so in one line: they are in
    neither compare.csv nor compare.rrd, but `view` opens every recording below --out."""
    out = tmp_path / "cmp"
    sets = ["--set", "trajectory.duration=0.2", "--set", "control.rate_hz=1000", "--quiet",
            "--out", str(out)]  # fmt: skip
    common = [*sets, "--no-record"]
    p = _main(["compare", "--methods", "paper,none", *sets])
    assert p.returncode == 0 and "not rows of this compare" not in p.stdout, p.stdout
    assert (out / "compare.rrd").is_file()  # recorded: the overlay of paper and none
    before = (out / "paper" / "summary.json").read_bytes()
    p = _main(["compare", "--methods", "none", *common])
    assert p.returncode == 0, p.stderr
    line = [x for x in p.stdout.splitlines() if "not rows of this compare" in x]
    assert len(line) == 1 and line[0].endswith(": paper/"), p.stdout
    rows = [r["method"] for r in csv.DictReader((out / "compare.csv").open())]
    assert rows == ["none"] and (out / "paper" / "summary.json").read_bytes() == before
    # --no-record: the earlier overlay (paper and none) is not left beside the new table
    assert not (out / "compare.rrd").exists()
