"""The engine of every study that multiplies runs (sweep, reproduce, robustness, sets).

A study is a list of run specifications (name, resolved scenario, parameters); each run is one
deterministic function of its resolved scenario to a run folder (:func:`run_one`), so every
executor gives byte-identical files:

- ``workers=1``: in this process, one run after the other;
- ``workers=N`` (default: one per core): a process pool (spawned workers, one run at a time
  per process), or a pool of N threads in this process (``executor="thread"``: the built-in
  methods' runs step in the compiled loop of experiments/sim/native_loop.py with the GIL
  released, several at once; their outputs are written one at a time, under a lock).
  ``executor="auto"`` (the default) takes threads where every run can use them (a
  built-in method, on either grasp, no video) and the process pool otherwise: a C
  controller must stay in a worker process (a crashing library costs one run), a Python
  law or controller holds the GIL;
- ``scheduler="tcp://host:port"``: the runs as tasks on an existing Dask ``distributed``
  scheduler. The workers must see the same file system (they write the run folders).

Each run is written to ``ROOT/.NAME.tmp-PID`` and renamed to ``ROOT/NAME`` only when all its
files are complete, so an interrupted study never leaves a folder that looks like a result;
started again, it skips every run whose folder is complete and whose scenario.toml is the run's
resolved scenario (``force=True`` redoes all). A lock stops two studies on one folder.
"""

from __future__ import annotations

import multiprocessing
import os
import re
import shutil
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

from controller.errors import TestbedError
from controller.scenario import scenario_to_toml
from experiments.commands.sweep_spec import RunSpec
from experiments.output.progress import Progress

__all__ = [
    "RECORDING", "LOCK", "run_one", "is_complete", "study_folder", "execute", "Execution",
    "check_scheduler", "EXECUTORS", "set_default_executor", "threads_apply", "Outputs",
]

RECORDING = "recording.rrd"
LOCK = ".study.lock"
EXECUTORS = ("auto", "process", "thread")
"""The executors of N workers (:func:`execute`'s ``executor``; ``--executor``)."""
_default_executor = "auto"
_OUTPUT_LOCK = threading.Lock()
"""Held while a run writes its folder (the rerun recording and the figures are not written
from two threads at once)."""


class Outputs(NamedTuple):
    """The files each run folder of a study gets beside summary.json, scenario.toml and
    provenance.json (the commands' --no-record, --video, --no-timeseries)."""

    record: bool = True
    """recording.rrd, the run's rerun recording."""
    video: bool = False
    """video.mp4, MuJoCo's frames."""
    timeseries: bool = True
    """timeseries.csv, the recorded samples (7.8 MB for a 10 s run at the default
    recording rate: a 10,000-run study's would be 78 GB; a study's tables and robustness
    figure are made from the summaries alone)."""


ALL_OUTPUTS = Outputs()
"""Every file but the video (the default of :func:`run_one`)."""


def set_default_executor(name: str) -> None:
    """The executor of :func:`execute` calls that name none (the commands' ``--executor``)."""
    global _default_executor
    if name not in EXECUTORS:
        raise TestbedError(f"--executor must be one of {', '.join(EXECUTORS)}, got {name!r}")
    _default_executor = name


def is_complete(spec: RunSpec, folder: Path, outputs: Outputs = ALL_OUTPUTS) -> bool:
    """True if folder holds a finished run of exactly this scenario with the files outputs
    asks for (a folder with more is complete too)."""
    folder = Path(folder)
    try:
        if not (folder / "summary.json").is_file():
            return False
        if (folder / "scenario.toml").read_text() != scenario_to_toml(spec.scenario):
            return False
    except OSError:
        return False
    if outputs.timeseries and not (folder / "timeseries.csv").is_file():
        return False
    return not outputs.record or (folder / RECORDING).is_file()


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


def run_one(spec: RunSpec, root: str, outputs: Outputs = ALL_OUTPUTS) -> dict[str, Any]:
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
        if spec.scenario.system.mjcf is not None:  # a mechanism (experiments/output/mechanism.py)
            from experiments.output.mechanism import write_study_member

            write_study_member(spec, tmp, **outputs._asdict())  # (never on threads)
        else:
            result = run_scenario(spec.scenario)
            props = {"run": spec.name, **{k: v for k, v in spec.params.items() if v is not None}}
            with _OUTPUT_LOCK:
                write_outputs(result, tmp, record=outputs.record, properties=props,
                              name=spec.name, video=outputs.video,
                              timeseries=outputs.timeseries)  # fmt: skip
        if final.exists():
            shutil.rmtree(final)
        os.rename(tmp, final)
        return {"name": spec.name, "summary": read_summary(final), "error": None}
    except TestbedError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        return {"name": spec.name, "summary": None, "error": str(exc)}
    except OSError as exc:  # the environment: a full disk, a read-only or vanished folder
        shutil.rmtree(tmp, ignore_errors=True)
        from controller.errors import environment_line

        return {"name": spec.name, "summary": None, "error": environment_line(exc),
                "environment": True}  # fmt: skip
    except Exception as exc:  # noqa: BLE001 - a bug must not stop the other runs
        shutil.rmtree(tmp, ignore_errors=True)
        tb = traceback.format_exception_only(type(exc), exc)[-1].strip()
        return {"name": spec.name, "summary": None,
                "error": f"internal error (not written, retried next time): {tb}"}  # fmt: skip


class _HeldLock:
    """The study folder's lock while the study runs (filelock: flock on POSIX, msvcrt on
    Windows; chosen over fcntl so that the command line also starts on Windows)."""

    def __init__(self, lock):
        self.lock = lock

    def close(self) -> None:
        self.lock.release()


def _lock(folder: Path) -> _HeldLock:
    from filelock import FileLock, Timeout

    lock = FileLock(folder / LOCK, timeout=0)
    try:
        lock.acquire()
    except Timeout:
        raise TestbedError(f"{folder}: another study is writing into this folder") from None
    return _HeldLock(lock)


def _clean_stale(folder: Path) -> None:
    for p in folder.glob(".*.tmp-*"):
        if p.is_dir():
            shutil.rmtree(p, ignore_errors=True)


def check_controllers(specs: Sequence[RunSpec]) -> None:
    """Raise ControllerLoadError (bad input, exit 2) if a run's control.controller cannot
    be loaded, before the study writes anything (experiments.plugins.base.check_loadable,
    once per distinct controller)."""
    from experiments.plugins.base import check_loadable

    seen = set()
    for spec in specs:
        ref = spec.scenario.control.controller
        if ref is not None and ref not in seen:
            seen.add(ref)
            check_loadable(spec.scenario)


@contextmanager
def study_folder(out: Path, root: Path | None = None, specs: Sequence[RunSpec] = ()):
    """Check the runs' controllers (:func:`check_controllers`), then create out, hold its
    lock, remove stale temporary run folders under root (default out); yields out."""
    check_controllers(specs)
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
    """Raise TestbedError unless address looks like a Dask scheduler, tcp://host:port, and
    something listens there (:func:`_reachable`): checked before the study's folder is made,
    so a wrong address leaves nothing behind."""
    if not _SCHEDULER.match(address) or int(address.rsplit(":", 1)[1]) > 65535:
        raise TestbedError(
            f"--scheduler {address!r}: expected a Dask scheduler address such as "
            "tcp://127.0.0.1:8786"
        )
    if address in _ANSWERED:  # the command checked it, then execute again
        return
    try:
        _reachable(address)
    except OSError as exc:
        raise TestbedError(f"cannot connect to the Dask scheduler {address}: {exc}") from None
    _ANSWERED.add(address)


_ANSWERED: set[str] = set()
"""Scheduler addresses that answered the probe in this process (probed once: a command
checks its --scheduler before it makes the study's folder, :func:`execute` again)."""


def _native_code(spec: RunSpec) -> bool:
    """True if the run loads a C library (it runs in a worker process even with one worker,
    so that a crash costs one run, not the study)."""
    ref = spec.scenario.control.controller
    if ref is None:
        return False
    from controller.contract import controller_kind

    return controller_kind(ref) == "c"


class WorkerDied(Exception):
    """The process that ran one run died (its reason is the message)."""


def _isolated_main(conn, scenario, t_end) -> None:
    _worker_init()
    from experiments.sim.dispatch import run_scenario

    try:
        conn.send(("ok", run_scenario(scenario, t_end=t_end)))
    except TestbedError as exc:
        conn.send(("testbed", exc))


def run_isolated(scenario, t_end: float | None = None):
    """One MuJoCo run in a spawned process (a C controller's crash costs this run only).

    Raises:
        WorkerDied: the process died (message: :func:`death_reason`).
        TestbedError: what the run raised (e.g. a controller that cannot be loaded).
    """
    ctx = multiprocessing.get_context("spawn")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_isolated_main, args=(child, scenario, t_end), daemon=True)
    proc.start()
    child.close()
    try:
        kind, value = parent.recv()
    except EOFError:
        proc.join(timeout=10)
        raise WorkerDied(death_reason(RunSpec("run", (), {}, scenario), proc.exitcode)) from None
    finally:
        parent.close()
    proc.join(timeout=10)
    if kind == "testbed":
        raise value
    return value


def threads_apply(spec: RunSpec) -> bool:
    """True if the run can share a process with others on threads: a built-in method (not
    the contract's "pd" and no user controller), on the weld or the frictional grasp, whose
    whole run is the compiled loop with the GIL released (experiments/sim/native_loop.py);
    not a mechanism of system.mjcf (its numerical law is Python)."""
    sc = spec.scenario
    return (sc.control.controller is None and sc.control.method != "pd"
            and sc.system.mjcf is None)  # fmt: skip


def _executor_threads(todo, root, outputs: Outputs, done, workers: int) -> None:
    """A pool of threads in this process, each running whole runs (:func:`run_one`). An
    interruption cancels the runs not started and stops those in flight at their next chunk
    of steps (experiments.sim.native_loop.interrupt_runs); nothing of theirs is written."""
    from concurrent.futures import ThreadPoolExecutor, as_completed

    pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="asc-run")
    try:
        futs = {pool.submit(run_one, spec, str(root), outputs): i for i, spec in todo}
        for fut in as_completed(futs):
            done(futs[fut], fut.result())
    except BaseException:
        from experiments.sim.native_loop import interrupt_runs

        interrupt_runs()  # the runs in flight stop at their next chunk of steps
        try:
            pool.shutdown(wait=True, cancel_futures=True)
        finally:
            interrupt_runs(False)
        raise
    pool.shutdown(wait=True)


def _executor_serial(todo, root, outputs: Outputs, done) -> None:
    for i, spec in todo:
        done(i, run_one(spec, str(root), outputs))


def _worker_init() -> None:
    """Pool workers leave SIGINT to the parent (a Ctrl-C in a terminal reaches the whole
    process group; the parent stops them, so no worker prints a traceback); where the
    command announces numba's compiles on its terminal, so does each worker (at most one
    line each: experiments.output.progress.announce_compiles)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    from experiments.output.progress import ANNOUNCE_ENV, announce_compiles

    if os.environ.get(ANNOUNCE_ENV) == "1":
        announce_compiles()


def _worker_main(conn) -> None:
    """A pool worker: run the (index, spec, root, outputs) tasks it is sent, one at a
    time, and send back (index, result); None ends it."""
    _worker_init()
    while True:
        task = conn.recv()
        if task is None:
            return
        i, spec, root, outputs = task
        conn.send((i, run_one(spec, root, outputs)))


def death_reason(spec: RunSpec, exitcode: int | None) -> str:
    """The error of a run whose worker process died: "controller crashed: signal 11
    (SIGSEGV)" for a C controller, else "worker died: signal 9 (SIGKILL)"."""
    import signal

    if exitcode is not None and exitcode < 0:
        try:
            sig = f"signal {-exitcode} ({signal.Signals(-exitcode).name})"
        except ValueError:
            sig = f"signal {-exitcode}"
    else:
        sig = f"exit status {exitcode}"
    ref = spec.scenario.control.controller
    if ref is not None:
        from controller.contract import controller_kind

        if controller_kind(ref) == "c":
            return f"controller crashed: {sig}"
    return f"worker died: {sig}"


def _executor_pool(todo, root, outputs: Outputs, done, workers: int) -> None:
    """A pool of spawned worker processes that survives the death of any of them: the run
    the dead worker held is recorded as failed (:func:`death_reason`, a marker the next start
    honours, :func:`record_failure`), a new worker takes its place, the study goes on."""
    from multiprocessing.connection import wait

    ctx = multiprocessing.get_context("spawn")
    queue = list(todo)
    pool: dict = {}  # sentinel -> [process, connection, (i, spec) or None]

    def start() -> None:
        parent, child = ctx.Pipe()
        proc = ctx.Process(target=_worker_main, args=(child,), daemon=True)
        proc.start()
        child.close()
        pool[proc.sentinel] = [proc, parent, None]

    def feed(entry) -> None:
        if queue and entry[2] is None:
            i, spec = queue.pop(0)
            entry[2] = (i, spec)
            entry[1].send((i, spec, str(root), outputs))

    try:
        for _ in range(min(workers, len(queue))):
            start()
        for entry in list(pool.values()):
            feed(entry)
        while any(e[2] is not None for e in pool.values()):
            conns = {e[1]: s for s, e in pool.items() if e[2] is not None}
            ready = wait([*conns, *(s for s, e in pool.items() if e[2] is not None)])
            for r in ready:
                if r in conns:  # a result (read before looking at deaths)
                    entry = pool[conns[r]]
                    try:
                        i, res = r.recv()
                    except (EOFError, OSError):
                        continue  # the worker died while answering: its sentinel says so
                    entry[2] = None
                    done(i, res)
                    feed(entry)
            for sentinel in [s for s in ready if s in pool]:
                entry = pool[sentinel]
                proc = entry[0]
                proc.join(timeout=5)
                if proc.is_alive() or entry[2] is None and proc.exitcode == 0:
                    continue
                del pool[sentinel]
                entry[1].close()
                if entry[2] is not None:
                    i, spec = entry[2]
                    reason = death_reason(spec, proc.exitcode)
                    record_failure(spec, Path(root), reason)
                    done(i, {"name": spec.name, "summary": None, "error": reason})
                if queue:
                    start()
                    feed(list(pool.values())[-1])
    except BaseException:
        # interrupted (SIGTERM/SIGINT) or failed: stop the runs in flight now; their
        # .NAME.tmp-PID folders are removed at the next start
        for proc, _, _ in pool.values():
            proc.terminate()
        for proc, _, _ in pool.values():
            proc.join(timeout=5)
        raise
    for _, conn, _ in pool.values():
        try:
            conn.send(None)
        except OSError:
            pass
    for proc, conn, _ in pool.values():
        proc.join(timeout=10)
        conn.close()


FAILED_SUFFIX = ".failed.json"


def failure_marker(root: Path, name: str) -> Path:
    """The marker of a run whose worker died: ROOT/.NAME.failed.json (a hidden file, never
    a run folder)."""
    return Path(root) / f".{name}{FAILED_SUFFIX}"


def record_failure(spec: RunSpec, root: Path, reason: str) -> None:
    """Remember that the run's worker died (reason, and the scenario it ran), atomically."""
    import json

    from experiments.output.folders import atomic_write

    body = {"name": spec.name, "error": reason, "scenario": scenario_to_toml(spec.scenario)}
    try:
        atomic_write(failure_marker(root, spec.name), json.dumps(body, indent=1).encode())
    except OSError:
        pass  # the study's table still reports the failure


def recorded_failure(spec: RunSpec, root: Path) -> str | None:
    """The reason of a recorded worker death of exactly this run, or None."""
    import json

    try:
        body = json.loads(failure_marker(root, spec.name).read_text())
    except (OSError, ValueError):
        return None
    if body.get("scenario") != scenario_to_toml(spec.scenario):
        return None
    return str(body.get("error"))


PROBE_S = 10.0
"""How long the scheduler probe waits for Dask's handshake (seconds)."""


def _reachable(scheduler: str) -> None:
    """Raise OSError unless a Dask scheduler answers at the address: a TCP connect first (a
    refused connection, e.g. a wrong port, is said at once: Dask's Client retries it for
    its whole timeout), then, for tcp://, Dask's own handshake within :data:`PROBE_S` (a
    listener that is not a Dask scheduler made the Client wait for good, or raise a
    MemoryError from the bytes it read). tls:// addresses are left to the Client (its
    security settings)."""
    import asyncio
    import errno
    import socket

    host, port = scheduler.split("://", 1)[1].rsplit(":", 1)
    with socket.create_connection((host.strip("[]"), int(port)), timeout=PROBE_S):
        pass
    if not scheduler.startswith("tcp://"):
        return
    try:
        from distributed.comm import connect
    except ImportError:  # the executor says that dask is needed
        return

    async def handshake() -> None:
        comm = await connect(scheduler, timeout=PROBE_S)
        await comm.close()

    try:
        asyncio.run(asyncio.wait_for(handshake(), PROBE_S))
    except TimeoutError:
        raise OSError(errno.ETIMEDOUT, f"no Dask handshake within {PROBE_S:g} s (is a Dask "
                      "scheduler listening there?)") from None  # fmt: skip
    except OSError:
        raise
    except Exception as exc:  # noqa: BLE001 - what a non-Dask server's bytes make of the read
        raise OSError(errno.EPROTO, f"not a Dask scheduler ({type(exc).__name__} in Dask's "
                      "handshake)") from None  # fmt: skip


def _executor_dask(todo, root, outputs: Outputs, done, scheduler: str) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise TestbedError(
            "--scheduler needs dask distributed: pip install -c constraints.txt -e '.[dask]'"
        ) from None
    try:
        client = Client(scheduler, timeout="5s")
    except Exception as exc:  # noqa: BLE001 - OSError, a timeout, a non-Dask server's bytes
        raise TestbedError(f"cannot connect to the Dask scheduler {scheduler}: {exc}") from None
    try:
        specs = [spec for _, spec in todo]
        futs = client.map(
            run_one, specs, [str(root)] * len(specs), [outputs] * len(specs),
            pure=False, retries=0,
        )
        index = {f.key: i for f, (i, _) in zip(futs, todo, strict=True)}
        by_index = dict(todo)
        try:
            for fut in as_completed(futs):
                i = index[fut.key]
                try:
                    res = fut.result()
                except Exception as exc:  # noqa: BLE001 - KilledWorker: the worker died
                    spec = by_index[i]
                    reason = death_reason(spec, None).split(":")[0] + (
                        f": {type(exc).__name__} (the Dask worker running it died)")
                    record_failure(spec, root, reason)
                    res = {"name": spec.name, "summary": None, "error": reason}
                done(i, res)
        except BaseException:
            client.cancel(futs)
            raise
    finally:
        client.close()


def _use_threads(executor: str, todo, video: bool) -> bool:
    """Threads for this study: asked for ("thread", "auto") and every run allows them."""
    if executor not in EXECUTORS:
        raise TestbedError(f"executor must be one of {', '.join(EXECUTORS)}, got {executor!r}")
    if executor == "process" or video:
        return False
    return all(threads_apply(spec) for _, spec in todo)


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
    timeseries: bool = True,
    desc: str = "runs",
    status: Callable[[dict], bool] | None = None,
    retry_failed: bool = False,
    executor: str | None = None,
) -> Execution:
    """Run every spec not complete under root (call inside :func:`study_folder`).

    Args:
        record, video, timeseries: the files of each run folder (:class:`Outputs`).
        status: whether a result counts as ok for the progress display (default: the run
            completed).
        retry_failed: run again the runs whose worker died and those that did not complete
            (default: they are results, kept).
        executor: for N > 1 workers, "process" (the process pool), "thread" (threads in
            this process, where every run allows it: :func:`threads_apply`; else the pool)
            or "auto" (threads where they apply); default the commands' ``--executor``
            (:func:`set_default_executor`), else "auto".
    """
    from experiments.output.folders import read_summary

    if scheduler is not None:
        check_scheduler(scheduler)
    root = Path(root)
    outputs = Outputs(record, video, timeseries)
    t0 = time.perf_counter()
    results: list[dict | None] = [None] * len(specs)
    todo = []
    for i, spec in enumerate(specs):
        died = None if force or retry_failed else recorded_failure(spec, root)
        if died is not None:
            results[i] = {"name": spec.name, "summary": None,
                          "error": f"{died} (recorded; --retry-failed runs it again)"}  # fmt: skip
        elif not force and is_complete(spec, root / spec.name, outputs):
            _check_controller_unchanged(spec, root / spec.name)
            summary = read_summary(root / spec.name)
            if retry_failed and not (summary or {}).get("completed", True):
                todo.append((i, spec))
                continue
            results[i] = {"name": spec.name, "summary": summary, "error": None}
        else:
            todo.append((i, spec))
    ok = status or (lambda r: bool(r["summary"] and r["summary"].get("completed")))
    bar = Progress(len(specs), desc, enabled=progress, initial=len(specs) - len(todo))

    def done(i: int, res: dict) -> None:
        if res.get("environment"):  # every other run would fail alike: stop the study
            from controller.errors import EnvironmentProblem

            raise EnvironmentProblem(
                f"{res['error']} (run {res['name']}); the complete runs in {root} are kept: "
                "free the space or fix the folder and start the same command again"
            )
        results[i] = res
        good = ok(res)
        bar.update(1, failed=not good, note=f"{res['name']}: {'ok' if good else 'FAILED'}")

    n = workers if workers is not None else (os.cpu_count() or 1)
    try:
        if not todo:
            pass
        elif scheduler:
            _executor_dask(todo, root, outputs, done, scheduler)
        elif (n <= 1 or len(todo) == 1) and not any(_native_code(s) for _, s in todo):
            _executor_serial(todo, root, outputs, done)
        elif _use_threads(executor or _default_executor, todo, video):
            _executor_threads(todo, root, outputs, done, max(1, min(n, len(todo))))
        else:
            _executor_pool(todo, root, outputs, done, max(1, min(n, len(todo))))
    finally:
        bar.close()
    final = [r for r in results if r is not None]
    return Execution(final, [s.name for _, s in todo], time.perf_counter() - t0)

