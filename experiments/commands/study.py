"""The engine of every study that multiplies runs (sweep, reproduce, robustness, sets).

A study is a list of run specifications (name, resolved scenario, parameters); each run is one
deterministic function of its resolved scenario to a run folder (:func:`run_one`), so every
executor gives byte-identical files:

- ``workers=1``: in this process, one run after the other;
- ``workers=N`` (default: one per core): a process pool (spawned workers, one run at a time
  per process, as ``mujoco.set_mjcb_control`` is process-global);
- ``scheduler="tcp://host:port"``: the runs as tasks on an existing Dask ``distributed``
  scheduler. The workers must see the same file system (they write the run folders).

Each run is written to ``ROOT/.NAME.tmp-PID`` and renamed to ``ROOT/NAME`` only when all its
files are complete, so an interrupted study never leaves a folder that looks like a result;
started again, it skips every run whose folder is complete and whose scenario.toml is the run's
resolved scenario (``force=True`` redoes all). A lock stops two studies on one folder.
"""

from __future__ import annotations

import concurrent.futures as cf
import fcntl
import multiprocessing
import os
import re
import shutil
import time
import traceback
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from controller.errors import TestbedError
from controller.scenario import scenario_to_toml
from experiments.commands.sweep_spec import RunSpec
from experiments.output.progress import Progress

__all__ = [
    "RECORDING", "LOCK", "run_one", "is_complete", "study_folder", "execute", "Execution",
    "check_scheduler",
]

RECORDING = "recording.rrd"
LOCK = ".study.lock"


def is_complete(spec: RunSpec, folder: Path, record: bool) -> bool:
    """True if folder holds a finished run of exactly this scenario."""
    folder = Path(folder)
    try:
        if not (folder / "summary.json").is_file():
            return False
        if (folder / "scenario.toml").read_text() != scenario_to_toml(spec.scenario):
            return False
    except OSError:
        return False
    return not record or (folder / RECORDING).is_file()


def _check_controller_unchanged(spec: RunSpec, folder: Path) -> None:
    """Refuse to reuse a complete run whose controller file changed since it was written
    (provenance.json's sha256 against the file now)."""
    if spec.scenario.control.controller is None:
        return
    import json

    from experiments.plugins.base import controller_files, file_hash

    try:
        prov = json.loads((folder / "provenance.json").read_text())
    except (OSError, ValueError):
        return
    then = (prov.get("controller") or {}).get("sha256")
    files = controller_files(spec.scenario)
    now = file_hash(files)
    if then is not None and now is not None and then != now:
        raise TestbedError(
            f"{folder}: the controller {', '.join(str(f) for f in files)} changed since this "
            f"run was written (sha256 {then[:12]}... then, {now[:12]}... now); run the study "
            "again with --force, or into a new folder"
        )


def run_one(spec: RunSpec, root: str, record: bool = True, video: bool = False) -> dict[str, Any]:
    """Run one member of a study in MuJoCo and write its folder atomically.

    Returns ``{"name", "summary", "error"}``: the run's summary (completed or not), or None
    with the error. Errors of the run itself (TestbedError: out of reach, singular solve ...)
    are results: the folder is written with completed = false. An unexpected exception (a
    bug) is reported in the error only, with no folder, so that the next start retries it.
    """
    from experiments.output.folders import read_summary, write_outputs
    from experiments.sim.dispatch import run_scenario

    final = Path(root) / spec.name
    tmp = Path(root) / f".{spec.name}.tmp-{os.getpid()}"
    try:
        shutil.rmtree(tmp, ignore_errors=True)
        result = run_scenario(spec.scenario)
        props = {"run": spec.name, **{k: v for k, v in spec.params.items() if v is not None}}
        write_outputs(result, tmp, record=record, properties=props, name=spec.name, video=video)
        if final.exists():
            shutil.rmtree(final)
        os.rename(tmp, final)
        return {"name": spec.name, "summary": read_summary(final), "error": None}
    except TestbedError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        return {"name": spec.name, "summary": None, "error": str(exc)}
    except Exception as exc:  # noqa: BLE001 - a bug must not stop the other runs
        shutil.rmtree(tmp, ignore_errors=True)
        tb = traceback.format_exception_only(type(exc), exc)[-1].strip()
        return {"name": spec.name, "summary": None,
                "error": f"internal error (not written, retried next time): {tb}"}  # fmt: skip


def _lock(folder: Path):
    f = open(folder / LOCK, "w")  # noqa: SIM115 - held for the study's lifetime
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        raise TestbedError(f"{folder}: another study is writing into this folder") from None
    f.write(f"{os.getpid()}\n")
    f.flush()
    return f


def _clean_stale(folder: Path) -> None:
    for p in folder.glob(".*.tmp-*"):
        if p.is_dir():
            shutil.rmtree(p, ignore_errors=True)


@contextmanager
def study_folder(out: Path, root: Path | None = None):
    """Create out, hold its lock, remove stale temporary run folders under root (default
    out); yields out."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    root = out if root is None else Path(root)
    root.mkdir(parents=True, exist_ok=True)
    lock = _lock(out)
    try:
        _clean_stale(root)
        yield out
    finally:
        lock.close()


_SCHEDULER = re.compile(r"^(tcp|tls)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):\d{1,5}$")


def check_scheduler(address: str) -> None:
    """Raise TestbedError unless address looks like a Dask scheduler, tcp://host:port."""
    if not _SCHEDULER.match(address):
        raise TestbedError(
            f"--scheduler {address!r}: expected a Dask scheduler address such as "
            "tcp://127.0.0.1:8786"
        )


def _executor_serial(todo, root, record, done, video) -> None:
    for i, spec in todo:
        done(i, run_one(spec, str(root), record, video))


def _worker_init() -> None:
    """Pool workers leave SIGINT to the parent (a Ctrl-C in a terminal reaches the whole
    process group; the parent stops them, so no worker prints a traceback)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _executor_pool(todo, root, record, done, workers: int, video) -> None:
    ctx = multiprocessing.get_context("spawn")
    ex = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init)
    try:
        futs = {ex.submit(run_one, spec, str(root), record, video): i for i, spec in todo}
        for fut in cf.as_completed(futs):
            done(futs[fut], fut.result())
    except BaseException:
        # interrupted (SIGTERM/SIGINT) or failed: stop the runs in flight now; their
        # .NAME.tmp-PID folders are removed at the next start
        for p in list(getattr(ex, "_processes", {}).values()):  # no public API for this
            p.terminate()
        ex.shutdown(wait=True, cancel_futures=True)
        raise
    ex.shutdown(wait=True)


def _executor_dask(todo, root, record, done, scheduler: str, video) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise TestbedError(
            "--scheduler needs dask distributed: pip install -c constraints.txt -e '.[dask]'"
        ) from None
    try:
        client = Client(scheduler, timeout="5s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise TestbedError(f"cannot connect to the Dask scheduler {scheduler}: {exc}") from None
    try:
        specs = [spec for _, spec in todo]
        futs = client.map(
            run_one, specs, [str(root)] * len(specs), [record] * len(specs),
            [video] * len(specs), pure=False,
        )
        index = {f.key: i for f, (i, _) in zip(futs, todo, strict=True)}
        try:
            for fut in as_completed(futs):
                done(index[fut.key], fut.result())
        except BaseException:
            client.cancel(futs)
            raise
    finally:
        client.close()


@dataclass
class Execution:
    """What a study's runs gave."""

    results: list[dict[str, Any]]
    """One {"name", "summary", "error"} per run, in the study's order."""
    ran: list[str]
    """Names of the runs executed now (the others were complete already)."""
    wall_s: float


def execute(
    specs: Sequence[RunSpec],
    root: Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    force: bool = False,
    record: bool = True,
    progress: bool = True,
    video: bool = False,
    desc: str = "runs",
    status: Callable[[dict], bool] | None = None,
) -> Execution:
    """Run every spec not complete under root (call inside :func:`study_folder`).

    Args:
        status: whether a result counts as ok for the progress display (default: the run
            completed).
    """
    from experiments.output.folders import read_summary

    if scheduler is not None:
        check_scheduler(scheduler)
    root = Path(root)
    t0 = time.perf_counter()
    results: list[dict | None] = [None] * len(specs)
    todo = []
    for i, spec in enumerate(specs):
        if not force and is_complete(spec, root / spec.name, record):
            _check_controller_unchanged(spec, root / spec.name)
            results[i] = {"name": spec.name, "summary": read_summary(root / spec.name),
                          "error": None}  # fmt: skip
        else:
            todo.append((i, spec))
    ok = status or (lambda r: bool(r["summary"] and r["summary"].get("completed")))
    bar = Progress(len(specs), desc, enabled=progress, initial=len(specs) - len(todo))

    def done(i: int, res: dict) -> None:
        results[i] = res
        good = ok(res)
        bar.update(1, failed=not good, note=f"{res['name']}: {'ok' if good else 'FAILED'}")

    n = workers if workers is not None else (os.cpu_count() or 1)
    try:
        if not todo:
            pass
        elif scheduler:
            _executor_dask(todo, root, record, done, scheduler, video)
        elif n <= 1 or len(todo) == 1:
            _executor_serial(todo, root, record, done, video)
        else:
            _executor_pool(todo, root, record, done, min(n, len(todo)), video)
    finally:
        bar.close()
    final = [r for r in results if r is not None]
    return Execution(final, [s.name for _, s in todo], time.perf_counter() - t0)

