"""Installing the native control callback of :mod:`controller.compiled.native` for one MuJoCo run.

The callback reads the time from the ``mjData`` struct it is handed, so it needs the byte
offset of ``mjData.time``. The Python bindings do not expose struct offsets; it is found
here by writing two sentinel values into ``data.time`` and locating them in the struct's
memory before the ``qpos`` pointer field (itself located by its value, the address of
``data.qpos``), then checked. Anything unexpected returns None and the caller uses the
Python callback instead.
"""

from __future__ import annotations

import ctypes

import mujoco
import numpy as np

__all__ = ["mjdata_time_offset", "native_context"]

_SCAN_LIMIT = 1 << 22
"""Bytes of mjData searched for the qpos pointer field at most (4 MiB)."""
_CHUNK = 512
_cache: dict[str, int] = {}


def _read(address: int, n: int, dtype) -> np.ndarray:
    return np.frombuffer(ctypes.string_at(address, n), dtype=dtype)


def _qpos_field_offset(data: mujoco.MjData) -> int | None:
    """Offset of the first mjData word that holds qpos's address: only an upper bound for
    the search of ``time`` (in MuJoCo 4.0.1 it is the ``buffer`` field, 160672, which holds the
    same address as ``qpos`` at 160688 because qpos is the first array of the buffer; the
    batch option's checked table, experiments/batch.py, has the exact field offsets)."""
    base, target = int(data._address), int(data.qpos.ctypes.data)
    for off in range(0, _SCAN_LIMIT, _CHUNK):
        hit = np.flatnonzero(_read(base + off, _CHUNK, np.uint64) == target)
        if hit.size:
            return off + 8 * int(hit[0])
    return None


def _time_reads_back(data: mujoco.MjData, off: int) -> bool:
    saved = data.time
    try:
        for probe in (1.2345678901234567e-3, -9.87654321e7):
            data.time = probe
            if _read(int(data._address) + off, 8, np.float64)[0] != probe:
                return False
        return True
    finally:
        data.time = saved


def mjdata_time_offset(data: mujoco.MjData) -> int | None:
    """Byte offset of ``time`` in the mjData struct behind data, or None if not found."""
    if not hasattr(data, "_address"):
        return None
    key = mujoco.__version__
    if key in _cache and _time_reads_back(data, _cache[key]):
        return _cache[key]
    q = _qpos_field_offset(data)
    if q is None:
        return None
    saved = data.time
    try:
        data.time = 1.2345678901234567e-3
        hits = np.flatnonzero(_read(int(data._address), q, np.float64) == data.time)
    finally:
        data.time = saved
    for h in hits:
        if _time_reads_back(data, 8 * int(h)):
            _cache[key] = 8 * int(h)
            return _cache[key]
    return None


def native_context(fl, data: mujoco.MjData, idx: np.ndarray, stats: np.ndarray,
                   lim: np.ndarray, discrete=None, model: mujoco.MjModel | None = None):
    """A :class:`controller.compiled.native.NativeContext` for this run, or None where the native
    callback is unavailable (no numba, unsupported law, offset not found). discrete: a
    controller on a clock (its native mode; needs the model for the timestep and
    integrator)."""
    from controller.compiled import native

    if not (fl is not None and fl.supported and native.available()):
        return None
    off = mjdata_time_offset(data)
    if off is None:
        return None
    if discrete is not None:
        rk4 = mujoco.mjtIntegrator(model.opt.integrator) == mujoco.mjtIntegrator.mjINT_RK4
        return native.NativeContext(fl, data.qpos, data.qvel, data.ctrl, idx, off, stats, lim,
                                    discrete, float(model.opt.timestep), rk4)  # fmt: skip
    return native.NativeContext(fl, data.qpos, data.qvel, data.ctrl, idx, off, stats, lim)
