"""One interface for every supplier of a controller, and the spec a run hands to it.

A :class:`Supplier` is what the run's loop talks to: ``reset(seed)``, ``step(obs, tau,
diag)`` on flat arrays (the layout of controller/contract.py), ``close()``. The Python,
C and ZeroMQ suppliers implement it; each checks what its controller returns and raises
:class:`controller.errors.ControllerError` with one line naming the problem.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
import traceback
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from controller.contract import (
    ControllerSpec,
    Observation,
    check_torques,
    controller_kind,
    finite_or_nan,
    plan_columns,
)
from controller.errors import ControllerError, ControllerLoadError
from controller.params import JOINTS, Scenario
from controller.realtime.clock import Clock
from controller.trajectory import PlannedMotion
from experiments.plugins.supplier import Supplier

__all__ = ["Supplier", "PythonSupplier", "make_spec", "open_controller", "controller_files",
           "file_hash"]


class PythonSupplier(Supplier):
    """A Python object of the contract (``reset(seed)``, ``step(obs)``).

    Args:
        obj: the controller instance.
        spec: the run's spec (its sizes check the torques).
        name: how messages name it.
    """

    def __init__(self, obj: Any, spec: ControllerSpec, name: str):
        for method in ("reset", "step"):
            if not callable(getattr(obj, method, None)):
                raise ControllerLoadError(_no_method(name, method))
        self.obj, self.spec, self.name = obj, spec, name
        names = getattr(obj, "diagnostics", ())
        if isinstance(names, str) or not all(isinstance(x, str) for x in names):
            raise ControllerLoadError(f"{name}: diagnostics must be a tuple of names")
        self.diagnostics = tuple(names)

    def reset(self, seed: int) -> None:
        try:
            self.obj.reset(int(seed))
        except Exception as exc:  # noqa: BLE001 - the user's code: any exception
            self.traceback = traceback.format_exc()
            raise ControllerError(
                f"{self.name}: reset raised {type(exc).__name__}: {exc}"
            ) from None

    def step(self, obs: np.ndarray, tau: np.ndarray, diag: np.ndarray) -> None:
        o = Observation.from_array(obs, self.spec)
        try:
            out = self.obj.step(o)
        except Exception as exc:  # noqa: BLE001
            self.traceback = traceback.format_exc()
            raise ControllerError(
                f"{self.name}: step raised {type(exc).__name__}: {exc} (tick {o.tick}, "
                f"t = {o.t:.4f} s)"
            ) from None
        values: dict = {}
        if isinstance(out, tuple) and len(out) == 2 and isinstance(out[1], dict):
            out, values = out
        tau[:] = check_torques(out, len(tau), self.name, o.tick, o.t)
        for i, k in enumerate(self.diagnostics):
            diag[i] = finite_or_nan(values.get(k, np.nan))


def _system_dict(scenario: Scenario) -> dict[str, float]:
    s = scenario.system
    # the paper pair's numbers (a mechanism's file and task site are not the spec's system)
    d = {k: float(v) for k, v in asdict(s).items()
         if v is not None and k not in ("mjcf", "task_site")}  # fmt: skip
    d["a3"], d["I3"] = float(s.a3), float(s.inertia3)
    return d


def make_spec(scenario: Scenario, n_ticks: int | None = None,
              timestep: float | None = None) -> ControllerSpec:  # fmt: skip
    """The spec of the paper's pair for a scenario: the six arm joints measured, the motors
    of control.actuated, the clock, [system], [trajectory], [control.params] and the plan
    (a function and a table at the tick times)."""
    h = scenario.sim.timestep if timestep is None else timestep
    clock = Clock.of(scenario, h)
    period = clock.decimation * h
    T = scenario.trajectory.duration
    n = int(round(T / period)) + 1 if n_ticks is None else n_ticks
    plan = PlannedMotion(scenario.system, scenario.trajectory)
    joints = JOINTS

    t = np.arange(n) * period
    q, dq, ddq = plan.joints(t)
    cols = [t[:, None]]
    for i in range(9):  # six joints, then x_p, y_p, θb (q[6:9] is the object's pose)
        cols.append(np.stack([q[:, i], dq[:, i], ddq[:, i]], axis=1))
    table = np.concatenate(cols, axis=1)
    table.flags.writeable = False

    def at(t: float) -> dict[str, np.ndarray]:
        i = int(round(t / period))
        if 0 <= i < n and abs(i * period - t) <= 1e-12 * max(1.0, abs(t)):  # a tick: the table
            row = table[i, 1:].reshape(9, 3)
            return {"q": row[:6, 0].copy(), "dq": row[:6, 1].copy(), "ddq": row[:6, 2].copy(),
                    "pose": row[6:, 0].copy(), "dpose": row[6:, 1].copy(),
                    "ddpose": row[6:, 2].copy()}  # fmt: skip
        qs, dqs, ddqs = plan.joints(float(t))
        return {"q": qs[:6], "dq": dqs[:6], "ddq": ddqs[:6], "pose": qs[6:9],
                "dpose": dqs[6:9], "ddpose": ddqs[6:9]}  # fmt: skip

    tr = asdict(scenario.trajectory)
    return ControllerSpec(
        joints=joints,
        actuated=tuple(scenario.control.actuated),
        period_s=period,
        delay_s=float(scenario.control.delay_s),
        timestep_s=h,
        system=_system_dict(scenario),
        trajectory={k: (list(v) if isinstance(v, tuple) else v) for k, v in tr.items()},
        params=dict(scenario.control.params),
        privileged=bool(scenario.control.privileged),
        plan=at,
        plan_table=table,
        plan_columns=plan_columns(joints),
        seed=int(scenario.sensors.seed),
    )


def _import_python(ref: str):
    """The object named by 'package.module:attr' or 'path/file.py:attr'."""
    path, _, attr = ref.rpartition(":")
    if path.endswith(".py"):
        p = Path(path)
        if not p.is_file():
            raise ControllerLoadError(f"control.controller = {ref!r}: no file {p}")
        # keyed by the path and the file's bytes, and run from those bytes (not from
        # __pycache__, whose check of mtime in seconds and size misses a same-size edit
        # within the second, as a test's did): an edited file is imported anew in a process
        # that imported it before (a study's in-process runs, a notebook), and no bytecode
        # is written beside the user's file
        source = p.read_bytes()
        key = str(p.resolve()).encode() + b"\0" + source
        mod_name = "asc_user_controller_" + hashlib.sha1(key).hexdigest()[:12]
        module = sys.modules.get(mod_name)
        if module is None:
            spec = importlib.util.spec_from_file_location(mod_name, p)
            module = importlib.util.module_from_spec(spec)
            sys.modules[mod_name] = module
            # the file's folder first on the path, so that it can import its neighbours
            sys.path.insert(0, str(p.resolve().parent))
            try:
                exec(compile(source, str(p), "exec"), module.__dict__)  # noqa: S102
            except Exception as exc:  # noqa: BLE001 - the user's code
                del sys.modules[mod_name]
                raise ControllerLoadError(
                    f"control.controller = {ref!r}: importing {p} raised "
                    f"{type(exc).__name__}: {exc}"
                ) from None
            finally:
                sys.path.remove(str(p.resolve().parent))
    else:
        try:
            module = importlib.import_module(path)
        except ModuleNotFoundError as exc:
            raise ControllerLoadError(
                f"control.controller = {ref!r}: no module {exc.name!r} (is it installed, or "
                "on PYTHONPATH?)"
            ) from None
        except Exception as exc:  # noqa: BLE001
            raise ControllerLoadError(
                f"control.controller = {ref!r}: importing {path} raised "
                f"{type(exc).__name__}: {exc}"
            ) from None
    try:
        return getattr(module, attr)
    except AttributeError:
        raise ControllerLoadError(
            f"control.controller = {ref!r}: {path} has no {attr!r}"
        ) from None


def open_controller(scenario: Scenario, spec: ControllerSpec, obj: Any = None) -> Supplier:
    """The supplier for a run: obj (a Python controller instance, or a class called with the
    spec) if given, else the scenario's control.controller.

    Raises:
        ControllerLoadError: the controller cannot be loaded or created.
    """
    if obj is not None:
        name = getattr(type(obj), "__qualname__", "controller")
        if isinstance(obj, type) or (callable(obj) and not hasattr(obj, "step")):
            name = getattr(obj, "__qualname__", name)  # a class or factory: called with spec
            obj = _create(obj, spec, name)
        return PythonSupplier(obj, spec, name)
    ref = scenario.control.controller
    if ref is None:
        raise ControllerLoadError("no controller: set control.controller")
    kind = controller_kind(ref)
    if kind in ("python-module", "python-file"):
        cls = _import_python(ref)
        return PythonSupplier(_create(cls, spec, ref), spec, ref)
    if kind == "c":
        from experiments.plugins.c_abi import CSupplier

        return CSupplier(ref, spec, scenario)
    from experiments.plugins.zmq_link import ZmqSupplier

    return ZmqSupplier(ref, spec, scenario)


def check_loadable(scenario: Scenario) -> None:
    """Raise ControllerLoadError now if the scenario's control.controller cannot be loaded,
    as far as that is known without creating it (a study checks every controller before its
    first run, docs/errors.md): a Python controller's file, module and name, and that a class
    has reset() and step(); a C library's file (it is loaded only in its run's process, where
    a crash costs that run). A constructor that raises, an asc_create that fails and a ZeroMQ
    controller that does not answer are found when a run creates the controller."""
    ref = scenario.control.controller
    if ref is None:
        return
    kind = controller_kind(ref)
    if kind in ("python-module", "python-file"):
        obj = _import_python(ref)
        if not callable(obj):
            raise ControllerLoadError(f"{ref}: is not a class or factory (called with the spec)")
        if isinstance(obj, type):
            for method in ("reset", "step"):
                if not callable(getattr(obj, method, None)):
                    raise ControllerLoadError(_no_method(ref, method))
    elif kind == "c" and not Path(ref).is_file():
        raise ControllerLoadError(f"control.controller = {ref!r}: no file {Path(ref)}")


def _no_method(name: str, method: str) -> str:
    return (f"{name}: the controller has no {method}() method (the contract: reset(seed), "
            "step(observation) -> torques)")


def _create(cls, spec: ControllerSpec, name: str):
    if not callable(cls):
        raise ControllerLoadError(f"{name}: is not a class or factory (called with the spec)")
    try:
        return cls(spec)
    except Exception as exc:  # noqa: BLE001
        raise ControllerLoadError(
            f"{name}: creating the controller raised {type(exc).__name__}: {exc}"
        ) from None


def controller_files(scenario: Scenario) -> list[Path]:
    """The files a scenario's controller is loaded from (the .py file, the library), for
    the hash in provenance.json; [] for a module or another process."""
    ref = scenario.control.controller
    if ref is None:
        return []
    kind = controller_kind(ref)
    if kind == "python-file":
        return [Path(ref.rpartition(":")[0])]
    if kind == "c":
        return [Path(ref)]
    if kind == "python-module":
        spec = importlib.util.find_spec(ref.rpartition(":")[0].split(".")[0])
        if spec is not None and spec.origin:
            return [Path(spec.origin)]
    return []


def file_hash(paths: list[Path]) -> str | None:
    """sha256 of the files' bytes in order (None without files, "missing" for a file that is
    not there)."""
    if not paths:
        return None
    h = hashlib.sha256()
    for p in paths:
        if not p.is_file():
            return "missing"
        h.update(p.read_bytes())
    return h.hexdigest()
