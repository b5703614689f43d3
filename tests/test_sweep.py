"""Sweeps: the run list, the table, failures that do not stop the others, resume after a
kill, and identical results whichever executor ran them.

Runs are short MuJoCo runs (0.3-0.6 s of motion) so the whole file costs ~1 min of CPU.
"""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from controller.errors import ScenarioError
from experiments.cli import main
from experiments.commands.sweep import ROW_COLUMNS, run_sweep
from experiments.commands.sweep_spec import DEFAULT_F0_MAX, PAPER_WINDOW, default_sweep, load_sweep
from experiments.output.folders import read_summary


def _sweep_file(tmp_path: Path, body: str, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text("[sweep]\n" + body)
    return p


def _bytes(folder: Path) -> dict[str, bytes]:
    """Every result file of a sweep folder (provenance.json is left out: it holds no result)."""
    out = {}
    for p in sorted(folder.rglob("*")):
        if p.is_file() and p.name in ("summary.json", "timeseries.csv", "scenario.toml"):
            out[str(p.relative_to(folder))] = p.read_bytes()
    out["sweep.csv"] = (folder / "sweep.csv").read_bytes()
    return out


def test_default_sweep_has_the_paper_cases_and_eight_widths():
    spec = default_sweep()
    assert len(DEFAULT_F0_MAX) >= 8 and min(DEFAULT_F0_MAX) <= 20 and max(DEFAULT_F0_MAX) >= 100
    names = [r.name for r in spec.runs]
    assert "F0star_50" in names and "window_2.64-3.44" in names
    wide = spec.runs[names.index("window_2.64-3.44")].scenario.control
    assert wide.window == PAPER_WINDOW and wide.method == "paper"
    assert len(set(names)) == len(names) == len(DEFAULT_F0_MAX) + 1


def test_grid_crosses_every_width_and_names_runs_by_their_parameters(tmp_path):
    f = _sweep_file(
        tmp_path,
        'F0_max = [40, 60]\nwindows = [[2.7, 3.3]]\n[sweep.grid]\n"control.kp" = [50.0, 150.0]\n',
    )
    spec = load_sweep(f)
    assert [r.name for r in spec.runs] == [
        "F0star_40__control.kp_50",
        "F0star_40__control.kp_150",
        "F0star_60__control.kp_50",
        "F0star_60__control.kp_150",
        "window_2.7-3.3__control.kp_50",
        "window_2.7-3.3__control.kp_150",
    ]
    kp = [r.scenario.control.kp for r in spec.runs]
    assert kp == [50.0, 150.0] * 3
    assert spec.runs[1].scenario.control.F0_max == 40.0
    assert spec.runs[4].scenario.control.window == (2.7, 3.3)


@pytest.mark.parametrize(
    "body, fragment",
    [
        ("F0_max = [50]\nbogus = 1\n", "unknown key(s) bogus"),
        ("F0_max = [50, -1]\n", "F0_max must be > 0"),
        ('F0_max = ["a"]\n', "F0_max[0] must be a finite number"),
        ("windows = [[3.5, 2.0]]\n", "window"),
        ("windows = [[1.0]]\n", "windows[0] must be [t0, t1]"),
        ('F0_max = [50]\n[sweep.grid]\n"control.nokey" = [1]\n', "unknown key 'nokey'"),
        ("", "needs an F0_max value, a window, a"),
    ],
)
def test_bad_sweep_files_fail_before_anything_runs(tmp_path, capsys, body, fragment):
    f = _sweep_file(tmp_path, body)
    out = tmp_path / "out"
    assert main(["sweep", str(f), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and fragment in err[0], err
    assert str(f) in err[0]
    assert not out.exists()


def test_sweep_table_failures_and_resume(tmp_path, capsys):
    """One run diverges (kp far beyond what the step can integrate); the others complete.
    The table shows the failure; a second call runs nothing; --force reruns everything."""
    f = _sweep_file(
        tmp_path,
        'set = ["trajectory.duration=0.3"]\nF0_max = [50]\nwindows = [[0.1, 0.2]]\n'
        '[sweep.grid]\n"control.kp" = [100.0, 1e9]\n',
    )
    out = tmp_path / "out"
    assert main(["sweep", str(f), "--out", str(out), "--quiet", "--workers", "1"]) == 1
    printed = capsys.readouterr().out
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert list(rows[0])[: len(ROW_COLUMNS)] == list(ROW_COLUMNS)
    assert [r["completed"] for r in rows] == ["true", "false", "true", "false"]
    for r in rows:
        s = read_summary(out / r["name"])
        assert r["completed"] == ("true" if s["completed"] else "false")
        if s["completed"]:
            # energy in the table from the run's own time series, independently integrated
            ts = np.genfromtxt(out / r["name"] / "timeseries.csv", delimiter=",", names=True)
            p = sum(np.abs(ts[f"tau_{j}"] * ts[f"dq_{j}"]) for j in ("L1", "L2", "R1"))
            e = float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(ts["t"])))
            assert float(r["energy_J"]) == pytest.approx(e, rel=1e-9)
        else:
            assert "t = " in s["error"] and r["error"] == s["error"]
            assert "NO:" in printed
    assert float(rows[2]["width_s"]) == pytest.approx(0.1, abs=1e-12)
    assert rows[2]["window_s"] == "0.1000-0.2000"

    before = _bytes(out)
    assert main(["sweep", str(f), "--out", str(out), "--quiet", "--workers", "1"]) == 1
    assert "(0 run now, 4 complete already)" in capsys.readouterr().out
    assert _bytes(out) == before
    (out / rows[0]["name"] / "summary.json").unlink()
    res = run_sweep(load_sweep(f), out, workers=1, progress=False, figures=False)
    assert res.ran == [rows[0]["name"]]
    assert _bytes(out) == before
    res = run_sweep(load_sweep(f), out, workers=1, force=True, progress=False, figures=False)
    assert len(res.ran) == 4 and _bytes(out) == before


SLOW = (
    'set = ["trajectory.duration=0.8"]\nF0_max = [30, 50, 70]\nwindows = [[0.1, 0.2], [0.2, 0.4]]\n'
)


def test_killed_sweep_resumes_and_matches_an_uninterrupted_one(tmp_path):
    f = _sweep_file(tmp_path, SLOW)
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "experiments.cli", "sweep", str(f), "--out", str(out),
           "--quiet", "--workers", "1", "--no-figures"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120

    def finished() -> set[str]:  # pathlib's glob also matches the hidden .NAME.tmp-PID folders
        return {p.parent.name for p in out.glob("*/summary.json")
                if not p.parent.name.startswith(".")}

    while time.monotonic() < deadline:
        if len(finished()) >= 2:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = finished()
    assert 2 <= len(done) < 5, done
    # every visible run folder is complete; unfinished work is only under .NAME.tmp-PID
    visible = {p.name for p in out.iterdir() if p.is_dir() and not p.name.startswith(".")}
    assert visible == done
    assert not (out / "sweep.csv").exists()
    mtimes = {n: (out / n / "summary.json").stat().st_mtime_ns for n in done}

    res = run_sweep(load_sweep(f), out, workers=1, progress=False, figures=False)
    assert set(res.ran) == {r.name for r in load_sweep(f).runs} - done
    assert {n: (out / n / "summary.json").stat().st_mtime_ns for n in done} == mtimes
    assert not [p for p in out.iterdir() if ".tmp-" in p.name]

    clean = tmp_path / "clean"
    run_sweep(load_sweep(f), clean, workers=2, progress=False, figures=False)
    assert _bytes(out) == _bytes(clean)


def test_dask_local_cluster_gives_the_same_results_as_the_process_pool(tmp_path):
    distributed = pytest.importorskip("distributed")
    f = _sweep_file(tmp_path, 'set = ["trajectory.duration=0.3"]\nF0_max = [50]\n'
                    "windows = [[0.1, 0.2]]\n")
    pool = tmp_path / "pool"
    run_sweep(load_sweep(f), pool, workers=2, progress=False, figures=False)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None,
        processes=True,
    ) as cluster:
        dask_dir = tmp_path / "dask"
        assert main(["sweep", str(f), "--out", str(dask_dir), "--quiet", "--no-figures",
                     "--scheduler", cluster.scheduler_address]) == 0
    assert _bytes(dask_dir) == _bytes(pool)


def test_unreachable_scheduler_is_a_clear_error(tmp_path, capsys):
    pytest.importorskip("distributed")
    f = _sweep_file(tmp_path, 'set = ["trajectory.duration=0.3"]\nF0_max = [50]\n')
    code = main(["sweep", str(f), "--out", str(tmp_path / "o"), "--quiet",
                 "--scheduler", "tcp://127.0.0.1:9"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "Dask scheduler tcp://127.0.0.1:9" in err[0]
    # said at once (a refused connection), not after Dask's Client retried it for 5 s, and
    # before the study's folder is made: nothing is left behind
    assert "Connection refused" in err[0], err[0]
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("answer", [None, b"HTTP/1.1 400 Bad Request\r\n\r\n" * 40])
def test_a_listener_that_is_not_a_dask_scheduler_is_a_clear_error(tmp_path, capsys,
                                                                   monkeypatch, answer):
    """A port where something else listens: silent (Dask's Client waited for good) or
    answering other bytes (the Client's read raised MemoryError, a traceback): one line
    within the probe's deadline, before the study's folder is made."""
    pytest.importorskip("distributed")
    import socket
    import threading

    from experiments.commands import study

    monkeypatch.setattr(study, "PROBE_S", 0.5)
    srv = socket.create_server(("127.0.0.1", 0))
    held = []

    def serve() -> None:
        while True:
            try:
                conn, _ = srv.accept()
            except OSError:
                return
            held.append(conn)
            if answer:
                conn.sendall(answer)

    threading.Thread(target=serve, daemon=True).start()
    address = f"tcp://127.0.0.1:{srv.getsockname()[1]}"
    f = _sweep_file(tmp_path, 'set = ["trajectory.duration=0.3"]\nF0_max = [50]\n')
    try:
        code = main(["sweep", str(f), "--out", str(tmp_path / "o"), "--quiet",
                     "--scheduler", address])  # fmt: skip
    finally:
        srv.close()
        for conn in held:
            conn.close()
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert f"cannot connect to the Dask scheduler {address}" in err[0]
    assert ("no Dask handshake within 0.5 s" if answer is None else "not a Dask scheduler") \
        in err[0], err[0]
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("address", ["foo", "tcp://host", "127.0.0.1:8786", "tcp://h:port",
                                     "tcp://127.0.0.1:99999"])  # fmt: skip
def test_a_malformed_scheduler_address_is_bad_input(tmp_path, capsys, address):
    f = _sweep_file(tmp_path, 'set = ["trajectory.duration=0.3"]\nF0_max = [50]\n')
    out = tmp_path / "o"
    assert main(["sweep", str(f), "--out", str(out), "--quiet", "--scheduler", address]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"--scheduler {address!r}" in err[0]
    assert not out.exists()


def test_a_second_sweep_on_the_same_folder_is_refused(tmp_path):
    from filelock import FileLock

    out = tmp_path / "o"
    out.mkdir()
    with FileLock(out / ".study.lock"):  # held by another study
        f = _sweep_file(tmp_path, 'set = ["trajectory.duration=0.3"]\nF0_max = [50]\n')
        r = subprocess.run(
            [sys.executable, "-m", "experiments.cli", "sweep", str(f), "--out", str(out),
             "--quiet"], capture_output=True, text=True, env={**os.environ},
        )
    assert r.returncode == 2 and "another study is writing" in r.stderr
    assert not (out / "sweep.csv").exists()


def test_bad_set_names_the_override(tmp_path, capsys):
    assert main(["sweep", "--set", "control.kq=3", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "control.kq=3" in err and "unknown key 'kq'" in err
    with pytest.raises(ScenarioError, match="windows"):
        load_sweep(_sweep_file(tmp_path, "windows = 3\n"))


def test_a_run_meeting_the_asc_with_method_none_fails_and_the_sweep_goes_on(tmp_path):
    """Issue 5.2: the ASC at 3.038 s met with method "none" is a failed run with its reason
    and time in sweep.csv; the "paper" run of the same sweep completes."""
    f = _sweep_file(
        tmp_path,
        'set = ["trajectory.duration=3.2"]\nF0_max = [50]\n'
        '[sweep.grid]\n"control.method" = ["none", "paper"]\n',
    )
    res = run_sweep(load_sweep(f), tmp_path / "o", workers=1, progress=False, figures=False,
                    record=False)
    none, paper = res.rows
    assert not none["completed"] and paper["completed"], res.rows
    assert "ASC of L1-L2-R1 at t = 3.0380 s" in none["error"]
    assert 49.9 < paper["max_abs_F0_N"] <= 50.0 + 1e-9  # saturates at F0*, never beyond
    rows = list(csv.DictReader((tmp_path / "o" / "sweep.csv").open()))
    assert [r["completed"] for r in rows] == ["false", "true"]
    assert rows[0]["error"] == none["error"] and rows[0]["control.method"] == "none"


@pytest.mark.parametrize(("sig", "status", "workers"), [(signal.SIGTERM, 143, "2"),
                                                          (signal.SIGINT, 130, "1")])  # fmt: skip
def test_terminated_sweep_stops_cleanly_and_resumes_to_the_same_files(tmp_path, sig, status,
                                                                      workers):  # fmt: skip
    f = _sweep_file(tmp_path, SLOW)
    out = tmp_path / "stopped"
    cmd = [sys.executable, "-m", "experiments.cli", "sweep", str(f), "--out", str(out),
           "--workers", workers, "--no-figures", "--no-record"]  # fmt: skip
    env = {**os.environ, "ASC_TESTBED_PROGRESS_S": "0"}  # a progress line per run
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env)  # fmt: skip
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list(out.glob("*/summary.json")):
        time.sleep(0.05)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == status, err
    lines = err.strip().splitlines()
    assert lines[-1].startswith(f"interrupted ({signal.Signals(sig).name}): the complete runs")
    assert "resume with: asc-testbed sweep" in lines[-1] and "--force" not in lines[-1]
    assert "Traceback" not in err and "Warning" not in err and "leaked" not in err
    assert all(line.startswith(("sweep: ", "resolving: ")) for line in lines[:-1]), lines
    left = [p.name for p in out.iterdir() if p.is_dir()]
    assert all(not n.startswith(".") or ".tmp-" in n for n in left)
    assert len([n for n in left if not n.startswith(".")]) < 5  # stopped before the end
    assert subprocess.run(cmd + ["--quiet"], capture_output=True, text=True,
                          timeout=300).returncode == 0  # fmt: skip
    assert not [p for p in out.iterdir() if ".tmp-" in p.name]
    clean = tmp_path / "clean"
    run_sweep(load_sweep(f), clean, workers=1, progress=False, figures=False, record=False)
    assert _bytes(out) == _bytes(clean)


def test_progress_without_a_terminal_is_one_end_line_and_quiet_is_silent(capsys, tmp_path):
    f = _sweep_file(tmp_path, 'set = ["trajectory.duration=0.3"]\nF0_max = [50, 200]\n')
    assert main(["sweep", str(f), "--out", str(tmp_path / "a"), "--workers", "1",
                 "--no-figures", "--no-record"]) == 0  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    # stderr is not a terminal here: no bar, only the end line (the interval is 10 s)
    assert len(err) == 1 and err[0].startswith("sweep: 2/2 runs, "), err
    assert "elapsed" in err[0] and ("0 failed" in err[0] or "1 failed" in err[0])
    assert main(["sweep", str(f), "--out", str(tmp_path / "b"), "--workers", "1",
                 "--no-figures", "--no-record", "--quiet"]) == 0  # fmt: skip
    assert capsys.readouterr().err == ""


def test_a_study_above_max_runs_is_refused_before_any_work(capsys, tmp_path):
    vals = ", ".join(str(50 + i) for i in range(12))
    f = _sweep_file(tmp_path, f'F0_max = [{vals}]\n[sweep.grid]\n"control.kp" = [50, 100]\n')
    out = tmp_path / "big"
    assert main(["sweep", str(f), "--out", str(out), "--max-runs", "20"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"error: {f}: the sweep has 24 runs, more than --max-runs 20; pass "
                   "--max-runs 24 to allow it")  # fmt: skip
    assert not out.exists()


def test_zip_pairs_values_key_by_key_and_tables_show_them(tmp_path):
    from experiments.commands.sweep import _row, format_table
    from experiments.commands.sweep_spec import build_sweep
    from experiments.output.figures import RunData

    zipped = {"control.kp": [25.0, 100.0, 400.0], "control.kd": [10.0, 20.0, 40.0]}
    sw = build_sweep(None, "<paper>", ["trajectory.duration=0.2"], [50.0, 60.0], [],
                     {"control.weights": [[1, 1, 1], [1, 2, 1]]}, "<t>", zipped=zipped)  # fmt: skip
    assert len(sw.runs) == 2 * 2 * 3  # widths x grid x zip rows (not x 3 x 3)
    pairs = {(r.scenario.control.kp, r.scenario.control.kd) for r in sw.runs}
    assert pairs == {(25.0, 10.0), (100.0, 20.0), (400.0, 40.0)}
    with pytest.raises(ScenarioError, match="must have one length"):
        build_sweep(None, "<paper>", [], [50.0], [], {}, "<t>",
                    zipped={"control.kp": [1.0, 2.0], "control.kd": [1.0]})  # fmt: skip
    with pytest.raises(ScenarioError, match="in both"):
        build_sweep(None, "<paper>", [], [50.0], [], {"control.kp": [1.0]}, "<t>",
                    zipped={"control.kp": [1.0]})  # fmt: skip
    rows = [_row(s, None, "x") for s in sw.runs]
    table = format_table(rows).splitlines()
    head = table[0].split()
    assert head[5:8] == ["weights", "kp", "kd"], head  # after run, width s, F0* N
    run = next(s for s in sw.runs if s.scenario.control.kp == 400.0)
    line = next(x for x in table if x.startswith(run.name + " "))
    assert " 400 " in line and " 40 " in line
    # the figures' run label names the swept values
    folder = tmp_path / run.name
    folder.mkdir()
    (folder / "timeseries.csv").write_text("t\n0\n")
    (folder / "summary.json").write_text("{}")
    assert "kp = 400, kd = 40" in RunData(folder).label


def test_a_grid_alone_is_a_sweep():
    """No F0* and no window (e.g. a controller of your own): the runs are the grid's, named by
    its values; nothing at all is refused with one line."""
    from experiments.commands.sweep_spec import build_sweep

    sw = build_sweep(None, "<paper>", ["trajectory.duration=0.2"], [], [],
                     {"control.kp": [50.0, 80.0]}, "<t>")  # fmt: skip
    assert [r.name for r in sw.runs] == ["control.kp_50", "control.kp_80"]
    assert [r.scenario.control.kp for r in sw.runs] == [50.0, 80.0]
    with pytest.raises(ScenarioError, match=r"needs an F0_max value, a window, a \[sweep.grid\]"):
        build_sweep(None, "<paper>", [], [], [], {}, "<t>")
