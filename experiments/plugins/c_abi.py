"""A C controller of asc_testbed/include/asc_controller.h, loaded with ctypes (no new dependency).

:class:`CSupplier` loads the shared library, checks its ABI version, fills the
:class:`CSpec` struct from the run's :class:`controller.contract.ControllerSpec` (kept alive
until ``close``), creates the instance and steps it on the flat observation. Every problem is
one line naming it: :class:`controller.errors.ControllerLoadError` for the library (missing
file, not loadable, missing symbol, wrong ABI version, ``asc_create`` failed, bad diagnostic
names), :class:`controller.errors.ControllerError` during the run (a nonzero return code, a
non-finite torque).

The supplier also hands the native path (:mod:`experiments.plugins.c_native`) the addresses
it calls without Python: :attr:`CSupplier.step_address` and :attr:`CSupplier.instance`.

Nothing here installs a signal handler: a library that crashes (SIGSEGV) kills the process
with that signal, and whoever started the process sees it.

Decisions (documented in the header): [control.params] numbers and booleans (1.0 / 0.0) go
into ``param_values``, lists flattened as ``name[i]``, strings into ``string_param_values``;
before each step ``tau`` and ``diag`` are filled with NaN, so an unwritten torque fails the
run and an unwritten diagnostic is recorded as NaN.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from controller.contract import ABI_VERSION, ControllerSpec, check_torques
from controller.errors import ControllerError, ControllerLoadError
from experiments.plugins.supplier import Supplier

__all__ = ["CSupplier", "CSpec", "REQUIRED_SYMBOLS", "flatten_params"]

REQUIRED_SYMBOLS = ("asc_abi_version", "asc_create", "asc_reset", "asc_step", "asc_destroy")
"""The functions every controller library exports."""

ERR_LEN = 1024
"""Bytes of the message buffer asc_create may write into."""

_c_char_pp = ctypes.POINTER(ctypes.c_char_p)
_c_double_p = ctypes.POINTER(ctypes.c_double)


class CSpec(ctypes.Structure):
    """The ``asc_spec`` struct of asc_controller.h (same fields, same order)."""

    _fields_ = [
        ("abi_version", ctypes.c_int),
        ("n_joints", ctypes.c_int),
        ("joint_names", _c_char_pp),
        ("n_actuated", ctypes.c_int),
        ("actuated_names", _c_char_pp),
        ("actuated_joint", ctypes.POINTER(ctypes.c_int)),
        ("period_s", ctypes.c_double),
        ("delay_s", ctypes.c_double),
        ("timestep_s", ctypes.c_double),
        ("n_system", ctypes.c_int),
        ("system_names", _c_char_pp),
        ("system_values", _c_double_p),
        ("n_trajectory", ctypes.c_int),
        ("trajectory_names", _c_char_pp),
        ("trajectory_values", _c_double_p),
        ("n_params", ctypes.c_int),
        ("param_names", _c_char_pp),
        ("param_values", _c_double_p),
        ("n_string_params", ctypes.c_int),
        ("string_param_names", _c_char_pp),
        ("string_param_values", _c_char_pp),
        ("plan_rows", ctypes.c_int),
        ("plan_cols", ctypes.c_int),
        ("plan", _c_double_p),
        ("plan_columns", _c_char_pp),
        ("n_obs", ctypes.c_int),
        ("privileged", ctypes.c_int),
        ("seed", ctypes.c_uint64),
    ]


def flatten_params(table: Mapping[str, Any]) -> tuple[list[tuple[str, float]],
                                                      list[tuple[str, str]]]:  # fmt: skip
    """([control.params] as (name, number) pairs, (name, string) pairs): booleans as 1.0 and
    0.0, a list element by element as ``name[i]``, nested tables as ``name.key``."""
    nums: list[tuple[str, float]] = []
    strs: list[tuple[str, str]] = []

    def add(name: str, v: Any) -> None:
        if isinstance(v, str):
            strs.append((name, v))
        elif isinstance(v, bool):
            nums.append((name, 1.0 if v else 0.0))
        elif isinstance(v, (int, float)):
            nums.append((name, float(v)))
        elif isinstance(v, Mapping):
            for k, x in v.items():
                add(f"{name}.{k}", x)
        elif isinstance(v, (list, tuple)):
            for i, x in enumerate(v):
                add(f"{name}[{i}]", x)
        else:
            raise ControllerLoadError(
                f"[control.params] {name} = {v!r}: a C controller takes numbers, booleans, "
                "strings and lists of them"
            )

    for k, v in table.items():
        add(str(k), v)
    return nums, strs


class _Keep:
    """The C arrays behind one CSpec (alive as long as the instance)."""

    def __init__(self):
        self.objs: list[Any] = []

    def names(self, names) -> Any:
        raw = [n.encode() for n in names]
        self.objs.append(raw)
        arr = (ctypes.c_char_p * max(1, len(raw)))(*raw)
        self.objs.append(arr)
        return ctypes.cast(arr, _c_char_pp)

    def doubles(self, values) -> Any:
        a = np.ascontiguousarray(np.asarray(values, dtype=np.float64).ravel())
        if a.size == 0:
            a = np.zeros(1)
        self.objs.append(a)
        return a.ctypes.data_as(_c_double_p)

    def ints(self, values) -> Any:
        arr = (ctypes.c_int * max(1, len(values)))(*values)
        self.objs.append(arr)
        return ctypes.cast(arr, ctypes.POINTER(ctypes.c_int))


def build_spec(spec: ControllerSpec) -> tuple[CSpec, _Keep]:
    """The asc_spec struct of a ControllerSpec and the arrays it points to."""
    keep = _Keep()
    cs = CSpec()
    cs.abi_version = ABI_VERSION
    cs.n_joints = spec.n_joints
    cs.joint_names = keep.names(spec.joints)
    cs.n_actuated = spec.n_actuated
    cs.actuated_names = keep.names(spec.actuated)
    cs.actuated_joint = keep.ints([spec.joints.index(a) if a in spec.joints else -1
                                   for a in spec.actuated])  # fmt: skip
    cs.period_s, cs.delay_s, cs.timestep_s = spec.period_s, spec.delay_s, spec.timestep_s
    system = [(k, float(v)) for k, v in spec.system.items()]
    cs.n_system = len(system)
    cs.system_names = keep.names([k for k, _ in system])
    cs.system_values = keep.doubles([v for _, v in system])
    traj, _ = flatten_params({k: v for k, v in spec.trajectory.items()
                              if not isinstance(v, str)})  # fmt: skip
    cs.n_trajectory = len(traj)
    cs.trajectory_names = keep.names([k for k, _ in traj])
    cs.trajectory_values = keep.doubles([v for _, v in traj])
    nums, strs = flatten_params(dict(spec.params))
    cs.n_params = len(nums)
    cs.param_names = keep.names([k for k, _ in nums])
    cs.param_values = keep.doubles([v for _, v in nums])
    cs.n_string_params = len(strs)
    cs.string_param_names = keep.names([k for k, _ in strs])
    cs.string_param_values = keep.names([v for _, v in strs])
    table = np.zeros((0, len(spec.plan_columns))) if spec.plan_table is None else spec.plan_table
    cs.plan_rows, cs.plan_cols = int(table.shape[0]), int(table.shape[1])
    cs.plan = keep.doubles(table)
    cs.plan_columns = keep.names(spec.plan_columns)
    cs.n_obs = spec.n_obs
    cs.privileged = 1 if spec.privileged else 0
    cs.seed = int(spec.seed) & 0xFFFFFFFFFFFFFFFF
    return cs, keep


def _symbol(lib, label: str, name: str, restype, argtypes, required: bool = True):
    try:
        f = getattr(lib, name)
    except AttributeError:
        if not required:
            return None
        raise ControllerLoadError(
            f"{label}: no symbol {name} (a controller exports {', '.join(REQUIRED_SYMBOLS)}; "
            "asc_controller.h)"
        ) from None
    f.restype, f.argtypes = restype, argtypes
    return f


def _text(b: bytes | None) -> str:
    if not b:
        return ""
    return " ".join(b.decode("utf-8", errors="replace").split())


class CSupplier(Supplier):
    """The supplier of a C controller library.

    Args:
        ref: the library's path (control.controller, made absolute by the scenario loader).
        spec: the run's spec (filled into the asc_spec struct).
        scenario: the run's scenario (unused; the signature every supplier shares).

    Attributes:
        name: ref, as the run's summary names the controller.
        label: the library's file name, as messages name it.
        instance: the address the library's asc_create returned (0 after close).
        step_address: the address of asc_step (for the native path).

    Raises:
        ControllerLoadError: the library cannot be used (the message says why).
    """

    def __init__(self, ref: str, spec: ControllerSpec, scenario=None):
        path = Path(ref)
        self.name, self.label, self.spec = ref, path.name, spec
        self.instance = 0
        self._destroy = None
        if not path.is_file():
            raise ControllerLoadError(f"control.controller = {ref!r}: no file {path}")
        try:
            lib = ctypes.CDLL(str(path.resolve()))
        except OSError as exc:
            raise ControllerLoadError(f"{self.label}: cannot load the library: {exc}") from None
        self.lib = lib
        label, vp, i32 = self.label, ctypes.c_void_p, ctypes.c_int
        version = _symbol(lib, label, "asc_abi_version", i32, [])
        create = _symbol(lib, label, "asc_create", vp,
                         [ctypes.POINTER(CSpec), ctypes.c_char_p, i32])  # fmt: skip
        self._reset = _symbol(lib, label, "asc_reset", i32, [vp, ctypes.c_uint64])
        self._step = _symbol(lib, label, "asc_step", i32,
                             [vp, vp, i32, vp, i32, vp, i32])  # fmt: skip
        destroy = _symbol(lib, label, "asc_destroy", None, [vp])
        n_diag = _symbol(lib, label, "asc_n_diagnostics", i32, [vp], required=False)
        diag_name = _symbol(lib, label, "asc_diagnostic_name", ctypes.c_char_p, [vp, i32],
                            required=False)  # fmt: skip
        self._last_error = _symbol(lib, label, "asc_last_error", ctypes.c_char_p, [vp],
                                   required=False)  # fmt: skip
        if (n_diag is None) != (diag_name is None):
            have, lack = (("asc_n_diagnostics", "asc_diagnostic_name") if diag_name is None
                          else ("asc_diagnostic_name", "asc_n_diagnostics"))  # fmt: skip
            raise ControllerLoadError(f"{label}: exports {have} but not {lack} (both or neither)")
        v = int(version())
        if v != ABI_VERSION:
            raise ControllerLoadError(f"{label}: ABI version {v}, the testbed speaks {ABI_VERSION}")
        self.step_address = int(ctypes.cast(self._step, vp).value)
        self._cspec, self._keep = build_spec(spec)
        err = ctypes.create_string_buffer(ERR_LEN)
        inst = create(ctypes.byref(self._cspec), err, ERR_LEN)
        if not inst:
            msg = _text(err.value) or "no message"
            raise ControllerLoadError(f"{label}: asc_create failed: {msg}")
        self.instance = int(inst)
        self._destroy = destroy
        try:
            self.diagnostics = self._diagnostic_names(n_diag, diag_name)
        except ControllerLoadError:
            self.close()
            raise
        self._ptrs: dict[int, tuple[np.ndarray, int]] = {}

    def _diagnostic_names(self, n_diag, diag_name) -> tuple[str, ...]:
        if n_diag is None:
            return ()
        n = int(n_diag(self.instance))
        if n < 0:
            raise ControllerLoadError(f"{self.label}: asc_n_diagnostics returned {n}")
        names = []
        for i in range(n):
            raw = diag_name(self.instance, i)
            if not raw:
                raise ControllerLoadError(f"{self.label}: asc_diagnostic_name({i}) returned NULL")
            names.append(raw.decode("utf-8", errors="replace"))
        if len(set(names)) != len(names):
            dup = next(x for x in names if names.count(x) > 1)
            raise ControllerLoadError(f"{self.label}: diagnostic name {dup!r} appears twice")
        return tuple(names)

    # -- the run --------------------------------------------------------------------------
    def last_error(self) -> str:
        """The library's asc_last_error text ("" without one)."""
        if self._last_error is None or not self.instance:
            return ""
        return _text(self._last_error(self.instance))

    def step_error(self, code: int, tick: int, t: float) -> str:
        """The message of a step that returned code (also used by the native path)."""
        msg = f"{self.label}: step returned error code {code} at tick {tick}, t = {t:.4f} s"
        why = self.last_error()
        return f"{msg}: {why}" if why else msg

    def reset(self, seed: int) -> None:
        code = int(self._reset(self.instance, int(seed) & 0xFFFFFFFFFFFFFFFF))
        if code != 0:
            why = self.last_error()
            raise ControllerError(
                f"{self.label}: reset returned error code {code}" + (f": {why}" if why else "")
            )

    def _address(self, a: np.ndarray) -> int:
        """The data address of a C-contiguous float64 array (cached per array object)."""
        hit = self._ptrs.get(id(a))
        if hit is not None and hit[0] is a:
            return hit[1]
        if not (a.dtype == np.float64 and a.flags.c_contiguous):
            raise ValueError("the C supplier needs C-contiguous float64 arrays")
        if len(self._ptrs) > 16:
            self._ptrs.clear()
        self._ptrs[id(a)] = (a, a.ctypes.data)
        return self._ptrs[id(a)][1]

    def step(self, obs: np.ndarray, tau: np.ndarray, diag: np.ndarray) -> None:
        tau.fill(math.nan)
        diag.fill(math.nan)
        code = self._step(self.instance, self._address(obs), obs.shape[0], self._address(tau),
                          tau.shape[0], self._address(diag), diag.shape[0])  # fmt: skip
        if code != 0:
            raise ControllerError(self.step_error(int(code), int(obs[0]), float(obs[1])))
        if not np.isfinite(tau).all():
            check_torques(tau, tau.shape[0], self.label, int(obs[0]), float(obs[1]))

    def close(self) -> None:
        """asc_destroy, once (safe to call again)."""
        if self.instance and self._destroy is not None:
            inst, self.instance = self.instance, 0
            self._destroy(inst)
        self._ptrs = {}
