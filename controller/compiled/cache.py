"""numba's on-disk cache for the kernels, made to notice changes of the code they call.

numba checks a cached function against the stamp (modification time and size) of the one
file that defines it. The kernels call one another across files: the native callback
(controller/compiled/native.py) and the batch callback (experiments/sim/batch.py) compile
``fast._law`` into themselves, the discrete controller its sensors, and so on. After an edit of
fast.py their cached machine code would still hold the old law, silently (it happened: a
native run took the old route for a new actuation set while the Python callback did not).

:func:`install` puts a locator in front of numba's own, for the files of this package only,
whose stamp is (numba's stamp of the file, a SHA-1 of every ``.py`` file under
``controller/``): any change of the controller recompiles every kernel once. Where numba
would cache (``NUMBA_CACHE_DIR``, the in-tree ``__pycache__``, the user-wide cache) is
unchanged. This uses numba's cache locator classes (numba.core.caching, not a public API;
numba is pinned, and tests/test_fast.py checks that the locator is the one in use).

:func:`exclusive_compiles` makes processes that share the cache compile each kernel once:
the first to miss it compiles it, the others wait and load it.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

__all__ = ["PACKAGE_ROOT", "source_hash", "functions_hash", "install", "KERNEL_HASH",
           "exclusive_compiles"]

PACKAGE_ROOT = Path(__file__).resolve().parents[2]
"""The folder that holds controller/ and experiments/."""


def source_hash(root: Path = PACKAGE_ROOT) -> str:
    """SHA-1 (hex) of the paths and contents of every .py file under root/controller."""
    h = hashlib.sha1()
    for f in sorted((Path(root) / "controller").rglob("*.py")):
        h.update(str(f.relative_to(root)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def functions_hash(funcs) -> int:
    """A nonzero int (60 bits) of the sources of funcs (numba dispatchers, plain functions or
    modules): a key for a kernel made at run time that calls them (its closure does not
    show them to numba's cache stamp)."""
    import inspect

    h = hashlib.sha256()
    for f in funcs:
        h.update(inspect.getsource(getattr(f, "py_func", f)).encode())
    return int(h.hexdigest()[:15], 16) | 1


KERNEL_HASH = source_hash()
"""The controller's source hash at import (part of every kernel's cache stamp)."""

_DIRS = tuple(str(PACKAGE_ROOT / d) for d in ("controller", "experiments"))
_installed = False


def _ours(py_file: str) -> bool:
    p = str(Path(py_file).resolve())
    return any(p.startswith(d + "/") or p.startswith(d + "\\") for d in _DIRS)


def install() -> None:
    """Put the package's locators first in numba's list (once per process)."""
    global _installed
    if _installed:
        return
    from numba.core import caching

    class _Stamped:
        def get_source_stamp(self):
            return (super().get_source_stamp(), KERNEL_HASH)

        @classmethod
        def from_function(cls, py_func, py_file):
            if not _ours(py_file):
                return None
            return super().from_function(py_func, py_file)

    class KernelUserProvidedLocator(_Stamped, caching.UserProvidedCacheLocator):
        pass

    class KernelInTreeLocator(_Stamped, caching.InTreeCacheLocator):
        pass

    class KernelUserWideLocator(_Stamped, caching.UserWideCacheLocator):
        pass

    caching.CacheImpl._locator_classes[0:0] = [
        KernelUserProvidedLocator, KernelInTreeLocator, KernelUserWideLocator,
    ]
    _installed = True


COMPILE_WAIT_S = 600.0
"""How long a process waits for another one's compile of a kernel before it compiles the
kernel itself (a compile takes up to ~25 s here; the lock is released if its holder dies)."""


def exclusive_compiles(d):
    """Compile dispatcher d under a lock file beside its cache index (``<index>.nbi.lock``,
    filelock; the operating system releases it if the holder dies). Processes that start on
    an empty cache at once (the test suite's xdist workers, a study's worker processes, a
    Dask cluster) each compiled every kernel, in parallel: a whole second compile, ~45 CPU-s
    per process here. With the lock, a process that misses a kernel another one is compiling
    waits and then loads it from the cache (numba tries the cache again inside compile).

    The lock is taken inside numba's own compiler lock, which a thread holds for the whole
    of a compile and of the compiles it starts: within a process one thread at a time takes
    these locks, always a caller's before its callees', and the callees of a kernel never
    call it back, so no two processes can wait on each other. Where there is no cache file
    (numba found no writable cache folder) or no filelock, d is left as it is; a lock that
    cannot be taken in :data:`COMPILE_WAIT_S` is skipped (the kernel is compiled twice, as
    before). (numba's Dispatcher.compile and its cache's index path: not public API; numba
    is pinned.)"""
    index = getattr(getattr(getattr(d, "_cache", None), "_cache_file", None), "_index_path", None)
    if index is None:
        return d
    try:
        from filelock import FileLock, Timeout
        from numba.core.compiler_lock import global_compiler_lock
    except ImportError:  # pragma: no cover - filelock is a dependency
        return d
    lock = FileLock(index + ".lock", thread_local=False, preserve_lock_file=True)
    generic = d.compile

    def compile(sig):
        with global_compiler_lock:
            try:
                lock.acquire(timeout=COMPILE_WAIT_S)
            except (Timeout, OSError):
                return generic(sig)
            try:
                return generic(sig)
            finally:
                lock.release()

    d.compile = compile
    return d
