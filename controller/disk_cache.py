"""The one on-disk cache of solved results (the optimal passages, the LQR's gains).

A cached entry is an ``.npz`` file of arrays under :func:`cache_root`/<kind>/<key>.npz, where
the key is a SHA-256 of (kind, the inputs, :func:`source_digest`, :func:`package_version`):

- the inputs are what the caller passes (the model, the motion, the set, the limits, the
  keys of the method), serialised as sorted JSON (``default=str`` for anything else);
- :func:`source_digest` is a SHA-256 of the path and contents of every ``.py`` file of the
  controller package (controller/**/*.py), so that an edit of any file a result depends on
  (reduced.py, trajectory.py, the kinematics, the planner, the method itself) misses the old
  entries instead of reusing them silently;
- :func:`package_version` is the installed asc-testbed version (an upgrade misses too).

A missing, unreadable or corrupt entry is a miss; an unwritable folder only costs the
computation next time (:func:`store` never raises OSError). Entries are written to a
temporary file and renamed, so concurrent runs never read half a file; and a caller that
misses computes under :func:`exclusive` (a lock file beside the entry), so that processes
and threads that miss the same entry at once solve it once: the others wait and load it.

:func:`memo` keeps values derived from an entry (or from any inputs) in the process, keyed the
same way: a study's thousands of runs of one law on random plants build the law's tables once
per process (the plant is not in the law's inputs).

(numba's cache of the compiled kernels is a different thing: controller/compiled/cache.py.)
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import json
import os
import threading
import zipfile
from collections import OrderedDict
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["PACKAGE_ROOT", "cache_root", "source_digest", "package_version", "key", "path",
           "load", "store", "exclusive", "memo"]  # fmt: skip

PACKAGE_ROOT = Path(__file__).resolve().parents[1]
"""The folder that holds controller/."""


def cache_root() -> Path:
    """The cache's folder: $ASC_TESTBED_CACHE, else ($XDG_CACHE_HOME or ~/.cache)/asc-testbed."""
    root = os.environ.get("ASC_TESTBED_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "asc-testbed")
    return Path(root)


@functools.cache
def _digest(root: str) -> str:
    h = hashlib.sha256()
    base = Path(root)
    for f in sorted((base / "controller").rglob("*.py")):
        h.update(f.relative_to(base).as_posix().encode())
        h.update(b"\0")
        h.update(f.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def source_digest(root: Path = PACKAGE_ROOT) -> str:
    """SHA-256 (hex) of the paths and contents of every .py file under root/controller
    (computed once per process and root)."""
    return _digest(str(Path(root).resolve()))


@functools.cache
def package_version() -> str:
    """The installed asc-testbed version ("unknown" if the package is not installed; read
    once per process)."""
    try:
        return metadata.version("asc-testbed")
    except metadata.PackageNotFoundError:
        return "unknown"


def key(kind: str, inputs: dict[str, Any]) -> str:
    """SHA-256 (hex) of the kind, the inputs, the controller's sources and the version."""
    data = {"kind": kind, "inputs": inputs, "source": source_digest(),
            "version": package_version()}  # fmt: skip
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()


def path(kind: str, inputs: dict[str, Any]) -> Path:
    """The entry's file: cache_root()/kind/key(kind, inputs).npz."""
    return cache_root() / kind / f"{key(kind, inputs)}.npz"


def load(kind: str, inputs: dict[str, Any]) -> dict[str, np.ndarray] | None:
    """The stored arrays of this entry, or None (a miss: absent, unreadable or corrupt)."""
    p = path(kind, inputs)
    try:
        with np.load(p, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return None


def store(kind: str, inputs: dict[str, Any], arrays: dict[str, Any]) -> Path | None:
    """Write the arrays as this entry (atomically); the file, or None if it could not be
    written (an unwritable cache only costs the computation next time)."""
    p = path(kind, inputs)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.with_suffix(f".tmp-{os.getpid()}.npz")
        np.savez(tmp, **arrays)
        os.replace(tmp, p)
    except OSError:
        return None
    return p


@contextlib.contextmanager
def exclusive(kind: str, inputs: dict[str, Any]):
    """Held while the caller computes the entry (kind, inputs): an exclusive lock on
    :func:`path` with the suffix ``.lock`` (filelock; the operating system releases it if
    the holder dies). A caller that missed calls :func:`load` again inside it, since another
    process or thread may have stored the entry while it waited. Where the lock cannot be
    taken (an unwritable folder, filelock not installed) it holds nothing: the entry may
    then be computed twice, as before."""
    p = path(kind, inputs).with_suffix(".lock")
    lock = None
    try:
        from filelock import FileLock

        p.parent.mkdir(parents=True, exist_ok=True)
        lock = FileLock(p)
        lock.acquire()
    except (ImportError, OSError):
        lock = None
    try:
        yield
    finally:
        if lock is not None:
            lock.release()


_MEMO: OrderedDict[str, Any] = OrderedDict()
_MEMO_LOCK = threading.Lock()
MEMO_SIZE = 64
"""Entries :func:`memo` keeps (the least recently used beyond it are dropped)."""


def _read_only(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        value.setflags(write=False)
    elif isinstance(value, tuple | list):
        for v in value:
            _read_only(v)
    elif isinstance(value, dict):
        for v in value.values():
            _read_only(v)
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value):
            _read_only(getattr(value, f.name))
    return value


def memo(kind: str, inputs: dict[str, Any], compute: Callable[[], Any]) -> Any:
    """compute(), once per process for each (kind, inputs) and cache folder (:func:`key`,
    :func:`cache_root`: what compute loads from the disk cache is of that folder); later calls
    return the same value, its arrays made read-only so that no caller can change another's.
    Two threads asking at once may both compute (the value is a pure function of the inputs,
    so either is kept)."""
    k = key(kind, {"inputs": inputs, "cache": str(cache_root())})
    with _MEMO_LOCK:
        if k in _MEMO:
            _MEMO.move_to_end(k)
            return _MEMO[k]
    value = _read_only(compute())
    with _MEMO_LOCK:
        _MEMO[k] = value
        while len(_MEMO) > MEMO_SIZE:
            _MEMO.popitem(last=False)
    return value
