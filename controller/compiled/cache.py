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
"""

from __future__ import annotations

import hashlib
from pathlib import Path

__all__ = ["PACKAGE_ROOT", "source_hash", "install", "KERNEL_HASH"]

PACKAGE_ROOT = Path(__file__).resolve().parents[2]
"""The folder that holds controller/ and experiments/."""


def source_hash(root: Path = PACKAGE_ROOT) -> str:
    """SHA-1 (hex) of the paths and contents of every .py file under root/controller."""
    h = hashlib.sha1()
    for f in sorted((Path(root) / "controller").rglob("*.py")):
        h.update(str(f.relative_to(root)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()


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
