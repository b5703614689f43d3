"""A full disk, a read-only or a vanished output folder: one ``error:`` line naming the path
and the cause, exit status 3, every temporary file removed, nothing half-written that looks
like a result, the complete runs of a study kept (docs/errors.md)."""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from controller.scenario import load_scenario
from experiments import cli
from experiments.output import folders

SHORT = ["--set", "trajectory.duration=0.05", "--quiet"]
HANG_S = 180
"""A run on the full tmpfs that has not ended after this many seconds hangs (alone it takes
~10 s): it fails as TimeoutExpired instead of stopping the suite (rerun 0.41's file sink,
used before the recording was encoded in memory, blocked in flush for good twice after its
writer thread died of ENOSPC)."""


def _enospc(path):
    return OSError(errno.ENOSPC, "No space left on device", str(path))


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.rglob("*")) if folder.exists() else []


@pytest.mark.parametrize("victim", ["timeseries.csv", "scenario.toml", "provenance.json",
                                    "summary.json", "recording.rrd"])  # fmt: skip
def test_full_disk_at_each_output_file(tmp_path, monkeypatch, capsys, victim):
    real_atomic, real_csv = folders.atomic_write, folders.write_csv

    def atomic(path, data):
        if Path(path).name == victim:
            raise _enospc(path)
        return real_atomic(path, data)

    def csv(path, cols):
        if victim == "timeseries.csv":
            Path(path).write_bytes(b"t\n0\n")  # a partial temporary file ...
            raise OSError(errno.ENOSPC, "No space left on device")  # ... and no file name
        return real_csv(path, cols)

    def recording(result, path, *a, **k):
        tmp = Path(path).parent / f".{Path(path).name}.tmp-{os.getpid()}"
        tmp.write_bytes(b"partial")
        raise _enospc(path)

    monkeypatch.setattr(folders, "atomic_write", atomic)
    monkeypatch.setattr(folders, "write_csv", csv)
    import experiments.output.record as record

    if victim == "recording.rrd":
        monkeypatch.setattr(record, "write_recording", recording)
    out = tmp_path / "run"
    code = cli.main(["run", "--out", str(out), *SHORT])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3
    assert len(err) == 1 and err[0].startswith("error: ")
    assert victim in err[0] and "No space left on device" in err[0]
    assert _leftovers(out) == []  # the folder it created is gone, temporary files too


def test_full_disk_in_a_study_keeps_the_complete_runs(tmp_path, monkeypatch, capsys):
    real = folders.atomic_write
    calls = {"n": 0}

    def atomic(path, data):
        if Path(path).name == "summary.json" and "kp_2" in str(path):
            raise _enospc(path)
        calls["n"] += 1
        return real(path, data)

    monkeypatch.setattr(folders, "atomic_write", atomic)
    sw = tmp_path / "sweep.toml"
    sw.write_text(textwrap.dedent("""
        [sweep]
        F0_max = [50.0]
        set = ["trajectory.duration=0.05"]
        [sweep.grid]
        "control.kp" = [1.0, 2.0, 3.0]
        """))
    out = tmp_path / "study"
    code = cli.main(["sweep", str(sw), "--out", str(out), "--workers", "1", "--no-record",
                     "--no-figures", "--quiet"])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3 and len(err) == 1
    assert "No space left on device" in err[0] and "the complete runs in" in err[0]
    kept = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    # complete, kept; kp_2 left nothing; kp_3 not started
    assert kept == ["F0star_50__control.kp_1"]
    assert (out / "F0star_50__control.kp_1" / "summary.json").is_file()
    assert not list(out.glob(".*.tmp-*"))
    monkeypatch.setattr(folders, "atomic_write", real)
    assert cli.main(["sweep", str(sw), "--out", str(out), "--workers", "1", "--no-record",
                     "--no-figures", "--quiet"]) == 0  # fmt: skip
    assert "(2 run now, 1 complete already)" in capsys.readouterr().out


def test_vanished_study_folder(tmp_path, monkeypatch, capsys):
    import experiments.commands.study as study

    def rename(src, dst):
        raise FileNotFoundError(errno.ENOENT, "No such file or directory", str(dst))

    monkeypatch.setattr(study.os, "rename", rename)
    sw = tmp_path / "sweep.toml"
    sw.write_text('[sweep]\nF0_max = [50.0, 60.0]\nset = ["trajectory.duration=0.05"]\n')
    code = cli.main(["sweep", str(sw), "--out", str(tmp_path / "s"), "--workers", "1",
                     "--no-record", "--no-figures", "--quiet"])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3 and len(err) == 1 and "No such file or directory" in err[0]
    assert not list((tmp_path / "s").glob(".*.tmp-*"))


def _mount(point: Path, opts: str) -> bool:
    if os.geteuid() != 0 or shutil.which("mount") is None:
        return False
    point.mkdir(parents=True, exist_ok=True)
    return subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(point)],
                          capture_output=True).returncode == 0  # fmt: skip


def test_real_tiny_and_read_only_file_systems(tmp_path):
    """A 3 MB tmpfs (the recording does not fit) and a read-only one, for real."""
    point = tmp_path / "tiny"
    if not _mount(point, "size=3m"):
        pytest.skip("needs root and mount (a tmpfs of 3 MB)")
    try:
        for extra in ([], ["--no-record"]):
            p = subprocess.run([sys.executable, "-m", "experiments.cli", "run", "--out",
                                str(point / "run"), "--quiet", *extra],
                               capture_output=True, text=True, timeout=HANG_S)  # fmt: skip
            lines = [x for x in p.stderr.splitlines() if x.startswith("error: ")]
            assert p.returncode == 3, p.stderr
            assert len(lines) == 1 and "No space left on device" in lines[0]
            assert str(point / "run") in lines[0]
            assert _leftovers(point) == []
        subprocess.run(["mount", "-o", "remount,ro", str(point)], check=True)
        p = subprocess.run([sys.executable, "-m", "experiments.cli", "run", "--out",
                            str(point / "run"), *SHORT],
                           capture_output=True, text=True, timeout=HANG_S)  # fmt: skip
        assert p.returncode == 3, p.stderr  # refused before the run: the environment
        assert p.stderr.startswith("error: ") and p.stderr.count("\n") == 1
        assert "is not writable" in p.stderr
    finally:
        subprocess.run(["umount", str(point)], capture_output=True)


def test_full_disk_at_the_video_and_at_the_study_table(tmp_path, monkeypatch, capsys):
    """The video writer and sweep.csv: the same one line and exit 3, nothing half-written."""
    import experiments.output.video as video

    def no_room(result, path, *a, **k):
        Path(path).write_bytes(b"partial mp4")
        raise _enospc(path)

    monkeypatch.setattr(video, "write_video", no_room)
    monkeypatch.setattr("experiments.commands.run.prepare_video", lambda args: args.video)
    out = tmp_path / "run"
    code = cli.main(["run", "--out", str(out), "--video", "--no-record", *SHORT])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3 and len(err) == 1 and "video.mp4: No space left on device" in err[0]
    assert _leftovers(out) == []
    real = folders.write_rows_csv

    def table(path, rows, columns):
        if Path(path).name == "sweep.csv":
            raise _enospc(path)
        return real(path, rows, columns)

    monkeypatch.setattr(folders, "write_rows_csv", table)
    sw = tmp_path / "sweep.toml"
    sw.write_text('[sweep]\nF0_max = [50.0]\nset = ["trajectory.duration=0.05"]\n')
    code = cli.main(["sweep", str(sw), "--out", str(tmp_path / "s"), "--workers", "1",
                     "--no-record", "--no-figures", "--quiet"])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3 and len(err) == 1 and "sweep.csv: No space left on device" in err[0]
    assert (tmp_path / "s" / "F0star_50" / "summary.json").is_file()  # the run is kept
    assert not (tmp_path / "s" / "sweep.csv").exists()


def test_the_csv_beside_the_recording_is_complete_before_the_summary(tmp_path, monkeypatch):
    """write_outputs formats timeseries.csv in a thread while the recording is written: the
    folder's files equal write_run's byte for byte (but provenance.json, which holds the
    time), and summary.json is written only after the CSV is complete, however slow it is."""
    import threading
    import time

    from experiments.output import record
    from experiments.sim.simulate import run_mujoco

    result = run_mujoco(load_scenario("", "t", ["trajectory.duration=0.05"]))
    folders.write_run(result, tmp_path / "plain")
    real_csv = folders.write_csv
    seen = {}

    def slow_csv(path, cols):
        seen["thread"] = threading.current_thread().name
        time.sleep(0.5)  # far longer than the recording of a 0.05 s run
        real_csv(path, cols)
        seen["csv_done"] = time.monotonic()

    def recording(result, path, *a, **k):
        seen["recording"] = threading.current_thread().name
        Path(path).write_bytes(b"rrd")

    real_atomic = folders.atomic_write

    def atomic(path, data):
        if Path(path).name == "summary.json":
            seen["summary"] = time.monotonic()
        return real_atomic(path, data)

    monkeypatch.setattr(folders, "write_csv", slow_csv)
    monkeypatch.setattr(record, "write_recording", recording)
    monkeypatch.setattr(folders, "atomic_write", atomic)
    out = folders.write_outputs(result, tmp_path / "both")
    assert seen["thread"] != seen["recording"] == threading.main_thread().name
    assert seen["csv_done"] < seen["summary"]
    for name in ("timeseries.csv", "summary.json", "scenario.toml"):
        assert (out / name).read_bytes() == (tmp_path / "plain" / name).read_bytes(), name
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [*(p.name for p in (tmp_path / "plain").iterdir()), "recording.rrd"])
