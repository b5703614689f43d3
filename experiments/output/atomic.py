"""Writing a file atomically: through a temporary name and a rename, removed on failure.

One helper for every writer of the testbed (run folders, figures, videos, recordings, study
tables), in a module of its own so that any writer can use it without importing the others.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

__all__ = ["atomic_path", "atomic_write"]


@contextlib.contextmanager
def atomic_path(path: Path, suffix: str = ""):
    """The temporary path ``DIR/.NAME.tmp-PID<suffix>`` to write path's content to (a writer
    that streams to a file: a figure, a video, a recording); renamed to path when the block
    ends, removed if it raises (a full disk leaves nothing behind). suffix keeps the file type
    for writers that go by it (".png", ".mp4")."""
    path = Path(path)
    tmp = path.parent / f".{path.name}.tmp-{os.getpid()}{suffix}"
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write(path: Path, data: bytes) -> None:
    """Write data to path through a temporary name and an atomic rename (:func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
