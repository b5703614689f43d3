"""Writers of one run's folder: summary.json, timeseries.csv, scenario.toml, provenance.json.

A run folder is written under a temporary name beside its final name and renamed when every
file is complete, so an interrupted write never leaves a folder that looks like a result.
"""

from __future__ import annotations

import contextlib
import functools
import json
import os
import platform
import subprocess
import threading
from collections.abc import Callable
from pathlib import Path

import numpy as np

from controller.errors import ScenarioError, TestbedError
from controller.result import RunResult
from controller.scenario import scenario_to_toml
from experiments.output.atomic import atomic_path, atomic_write

__all__ = [
    "write_run", "write_outputs", "atomic_write", "atomic_path", "check_out_dir", "read_text",
    "write_rows_csv", "provenance",
    "write_json", "json_bytes", "read_summary",
]


def _fmt(v: float) -> str:
    return repr(float(v)) if np.isfinite(v) else ("inf" if v > 0 else "-inf" if v < 0 else "nan")


def json_bytes(data: object) -> bytes:
    """The bytes :func:`write_json` writes (stable layout, non-finite floats as strings)."""

    def clean(x):
        if isinstance(x, float) and not np.isfinite(x):
            return _fmt(x)
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        if isinstance(x, np.generic):
            return clean(x.item())
        return x

    return (json.dumps(clean(data), indent=2) + "\n").encode()


def write_json(path: Path, data: object) -> None:
    """JSON with sorted-free stable layout, non-finite floats as strings, atomically."""
    atomic_write(Path(path), json_bytes(data))


def read_summary(folder: Path) -> dict:
    """The summary.json of a run folder."""
    return json.loads((Path(folder) / "summary.json").read_text())


def write_csv(path: Path, columns: dict[str, np.ndarray]) -> None:
    """Columns as CSV with a header; floats in shortest round-trip form (byte-deterministic).

    The body is formatted by Arrow's C++ CSV writer (pyarrow, already installed with rerun):
    8x faster than formatting value by value in Python (0.13 s against 1.1 s for the 10001 x 80
    table of a paper run), with the same shortest round-trip floats (``nan``, ``inf``, ``-0``).
    Text columns must not contain commas or quotes (set names such as L1-L2-R1 do not).
    """
    import pyarrow as pa
    import pyarrow.csv as pacsv

    names = list(columns)
    arrays = [np.asarray(columns[n]) for n in names]
    for n, a in zip(names, arrays, strict=True):
        if a.dtype.kind in "US" and any(("," in str(x) or '"' in str(x)) for x in a):
            raise ValueError(f"column {n} has a comma or a quote")
    table = pa.table({f"c{i}": a for i, a in enumerate(arrays)})
    with path.open("wb") as f:
        f.write((",".join(names) + "\n").encode())
        if len(table):
            pacsv.write_csv(
                table, f, pacsv.WriteOptions(include_header=False, quoting_style="none")
            )


@functools.cache
def git_commit() -> str | None:
    """The git commit of the source tree when first asked in this process (the code this
    process runs was loaded then), or None."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


@functools.cache
def _version(name: str) -> str | None:
    """The installed version of the distribution name, or None (read once per process)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(name)
    except PackageNotFoundError:
        return None


def provenance(scenario=None) -> dict[str, object]:
    """Versions that a result depends on; with a scenario whose control.controller is set,
    the controller's reference, kind and the sha256 of its files."""
    return {
        "asc_testbed": _version("asc-testbed"),
        "git_commit": git_commit(),
        "mujoco": _version("mujoco"),
        "numpy": _version("numpy"),
        "python": platform.python_version(),
        **(_controller_provenance(scenario) if scenario is not None else {}),
    }


def _controller_provenance(scenario) -> dict[str, object]:
    ref = scenario.control.controller
    if ref is None:
        return {}
    from controller.contract import controller_kind
    from experiments.plugins.base import controller_files, file_hash

    files = controller_files(scenario)
    return {"controller": {"ref": ref, "kind": controller_kind(ref),
                           "files": [str(f) for f in files], "sha256": file_hash(files)}}


def _cell(v: object) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return " ".join(_cell(x) for x in v)
    return str(v)


def write_rows_csv(path: Path, rows: list[dict], columns: list[str]) -> None:
    """Summary rows (sweep.csv, compare.csv) as CSV, atomically: floats as repr, booleans as
    true/false, None as an empty cell, lists space-separated."""
    import csv
    import io

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n", extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: _cell(r.get(k)) for k in columns})
    atomic_write(Path(path), buf.getvalue().encode())


def read_text(path: Path | str, what: str) -> str:
    """The UTF-8 text of an input file (a scenario, a sweep file).

    Raises:
        ScenarioError: one line naming the file and why it cannot be read.
    """
    path = Path(path)
    try:
        return path.read_text()
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read {what}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise ScenarioError(f"{path}: {what} is not UTF-8 text") from None


def check_out_dir(path: Path | str) -> Path:
    """The output folder path, checked before any work is done (nothing is created here).

    Raises:
        TestbedError: the path exists and is not a folder, or its nearest existing parent is
            not a writable folder.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise TestbedError(f"--out {p}: exists and is not a folder")
    parent = p
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise TestbedError(f"--out {p}: {parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK) or _read_only(parent):
        from controller.errors import EnvironmentProblem

        raise EnvironmentProblem(f"--out {p}: {parent} is not writable (exit status 3: the "
                                 "environment, not the input)")  # fmt: skip
    return p


def _read_only(folder: Path) -> bool:
    """True on a file system mounted read-only (os.access says writable to root there)."""
    try:
        return bool(os.statvfs(folder).f_flag & os.ST_RDONLY)
    except (OSError, AttributeError):  # no statvfs (Windows)
        return False


def _write_timeseries(result: RunResult, out: Path) -> None:
    """out/timeseries.csv through a temporary name and an atomic rename."""
    tmp = out / f".timeseries.csv.tmp-{os.getpid()}"
    try:
        write_csv(tmp, result.columns())
        os.replace(tmp, out / "timeseries.csv")
    except OSError as exc:  # pyarrow's errors name no file
        tmp.unlink(missing_ok=True)
        if exc.filename:
            raise
        raise OSError(exc.errno, exc.strerror or str(exc), str(out / "timeseries.csv")) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _in_thread(fn: Callable[..., None], *args) -> Callable[[], None]:
    """fn(*args) started in a thread of its own; returns the function that waits for it and
    raises what it raised."""
    box: list[BaseException] = []

    def target() -> None:
        try:
            fn(*args)
        except BaseException as exc:  # handed to the caller by join()
            box.append(exc)

    thread = threading.Thread(target=target, name="asc-testbed-timeseries", daemon=True)
    thread.start()

    def join() -> None:
        thread.join()
        if box:
            raise box[0]

    return join


def write_run(result: RunResult, out: Path, extra_files: dict[str, bytes] | None = None, *,
              timeseries: bool = True) -> Path:
    """Write a run's files into the folder out (created if needed). Returns the folder.

    timeseries=False leaves out timeseries.csv (a large study's runs, ``--no-timeseries``:
    the summary is computed from the whole run either way, never from the samples).

    summary.json marks a complete folder: an old one is removed first and the new one is
    written last, each file through a temporary name and an atomic rename, so an interrupted
    write never leaves a summary beside files of another run. Other files in out are kept.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").unlink(missing_ok=True)
    if timeseries:
        _write_timeseries(result, out)
    else:
        (out / "timeseries.csv").unlink(missing_ok=True)  # none of another run's
    return _write_rest(result, out, extra_files)


def _write_rest(result: RunResult, out: Path, extra_files: dict[str, bytes] | None,
                summary: dict[str, object] | None = None) -> Path:
    """write_run after timeseries.csv: the scenario, the result's files, provenance, and
    summary.json last (summary: ``result.summary()`` if the caller has it already)."""
    atomic_write(out / "scenario.toml", scenario_to_toml(result.scenario).encode())
    for name, data in {**result.files, **(extra_files or {})}.items():
        atomic_write(out / name, data)
    atomic_write(out / "provenance.json", json_bytes(provenance(result.scenario)))
    atomic_write(out / "summary.json",
                 json_bytes(summary if summary is not None else result.summary()))
    return out


EXTRA_FILES = ("controller_traceback.txt",)
"""Files a run folder holds only for some runs (RunResult.files)."""
RUN_FILES = ("timeseries.csv", "scenario.toml", "provenance.json", "summary.json",
             "recording.rrd", "video.mp4", *EXTRA_FILES)  # fmt: skip
"""Every file a run writes into its folder (record.RECORDING_NAME, video.VIDEO_NAME among
them)."""


def remove_stale(out: Path, *, record: bool, video: bool, files) -> None:
    """Remove from a run folder the files of an earlier run there that this run does not
    write (its recording with --no-record, its video without --video, a controller's
    traceback): what stays in the folder is this run's alone."""
    from experiments.output.record import RECORDING_NAME
    from experiments.output.video import VIDEO_NAME

    names = [n for n in EXTRA_FILES if n not in files]
    names += [] if record else [RECORDING_NAME]
    names += [] if video else [VIDEO_NAME]
    for n in names:
        (out / n).unlink(missing_ok=True)


def write_outputs(
    result: RunResult,
    out: Path,
    *,
    record: bool = True,
    properties: dict[str, object] | None = None,
    name: str | None = None,
    video: bool = False,
    timeseries: bool = True,
) -> Path:
    """Everything a run folder holds: the rerun recording (``recording.rrd``, unless
    record is False), the video (``video.mp4``, if video is True) and the files of
    :func:`write_run` (timeseries.csv unless timeseries is False; summary.json last). Returns
    the folder.

    timeseries.csv is written in a thread beside the recording and the video: Arrow formats
    it without holding the GIL (measured on the 10 s paper run: 0.054 s for the CSV and 0.064
    s for the recording one after the other, 0.069-0.093 s together), and it is complete
    before the other files of write_run, summary.json last, as there.

    Args:
        properties: the recording's ``parameters`` property (e.g. the swept values; default
            the method and the actuation set).
        name: the recording's name in the viewer (default: the folder's name).
    """
    out = Path(out)
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").unlink(missing_ok=True)
    remove_stale(out, record=record, video=video, files=result.files)
    written: list[Path] = []
    join = None
    try:
        summary = result.summary()  # once, for the recording and summary.json
        if timeseries:
            result.planned()  # cached once here, not by both threads at once
            join = _in_thread(_write_timeseries, result, out)
        else:
            (out / "timeseries.csv").unlink(missing_ok=True)  # none of another run's
        if record:
            from experiments.output.record import RECORDING_NAME, write_recording

            props = properties if properties is not None else {
                "method": result.scenario.control.method, "actuated": result.actuation.name,
            }  # fmt: skip
            written.append(out / RECORDING_NAME)
            write_recording(result, out / RECORDING_NAME, props, recording_name=name,
                            summary=summary)  # fmt: skip
        if video:
            from experiments.output.video import VIDEO_NAME, write_video

            written.append(out / VIDEO_NAME)
            write_video(result, out / VIDEO_NAME)
        if join is not None:
            join, wait = None, join
            wait()
        return _write_rest(result, out, None, summary)
    except BaseException:
        if join is not None:  # the CSV's thread ends (and removes its temporary file) first
            with contextlib.suppress(BaseException):
                join()
        # a full disk or a vanished folder: nothing of this run is left (no summary.json is
        # ever written before the rest, so no half-written folder looks like a result)
        names = ["timeseries.csv", "scenario.toml", "provenance.json", *result.files]
        for p in [*written, *(out / n for n in names)]:
            with contextlib.suppress(OSError):
                p.unlink(missing_ok=True)
        for p in out.glob(".*.tmp-*") if out.is_dir() else ():
            with contextlib.suppress(OSError):
                p.unlink()
        if created:
            with contextlib.suppress(OSError):
                out.rmdir()
        raise
