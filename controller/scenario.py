"""Scenario files: TOML text + ``section.key=value`` overrides → a validated :class:`Scenario`.

Every key is checked once here (unknown names, types, finiteness, ranges), so the physics code
can trust its inputs. Errors are :class:`ScenarioError` with one line naming the source, the
key and the problem.
"""

from __future__ import annotations

import functools
import math
import tomllib
from collections.abc import Callable, Iterable
from dataclasses import asdict, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from controller.actuation import ActuationSet
from controller.errors import ActuationError, KinematicsError, ScenarioError
from controller.kinematics import arm_inverse, wrist_motion
from controller.params import (
    JOINTS,
    ChecksParams,
    ControlParams,
    GraspParams,
    PlantParams,
    Scenario,
    SensorParams,
    SimParams,
    SystemParams,
    TrajectoryParams,
)

__all__ = [
    "load_scenario", "parse_override", "scenario_to_dict", "scenario_to_toml", "METHODS",
    "SECTIONS", "key_rule",
]

METHODS = ("paper", "none", "redundant", "switch", "consistent", "optimal", "lqr", "pd")
"""Values of control.method (the last three: controller/methods.py)."""

INTEGRATORS = ("RK4", "implicitfast", "implicit", "Euler", "discrete")

MAX_STEPS = 10_000_000
"""Most time steps a run may take (duration / timestep, duration / plan_timestep); more is
refused as bad input instead of failing later for lack of memory."""

_SECTIONS: dict[str, type] = {
    "system": SystemParams,
    "trajectory": TrajectoryParams,
    "control": ControlParams,
    "sim": SimParams,
    "plant": PlantParams,
    "sensors": SensorParams,
    "checks": ChecksParams,
    "grasp": GraspParams,
}


def _rule(text: str) -> Callable:
    """Attach the human-readable validation rule of a converter (docs/scenario.md)."""

    def deco(fn: Callable) -> Callable:
        fn.rule = text
        return fn

    return deco


@_rule("a finite number")
def _num(where: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ScenarioError(f"{where} must be a number, got {v!r}")
    if not math.isfinite(v):
        raise ScenarioError(f"{where} must be finite, got {v!r}")
    return float(v)


@_rule("a number > 0")
def _positive(where: str, v: Any) -> float:
    x = _num(where, v)
    if x <= 0.0:
        raise ScenarioError(f"{where} must be > 0, got {v!r}")
    return x


@_rule("a number >= 0")
def _nonneg(where: str, v: Any) -> float:
    x = _num(where, v)
    if x < 0.0:
        raise ScenarioError(f"{where} must be >= 0, got {v!r}")
    return x


def _vec(n: int, item: Callable[[str, Any], Any] = _num) -> Callable[[str, Any], tuple]:
    def conv(where: str, v: Any) -> tuple:
        if not isinstance(v, (list, tuple)) or len(v) != n:
            raise ScenarioError(f"{where} must be a list of {n} numbers, got {v!r}")
        return tuple(item(f"{where}[{i}]", x) for i, x in enumerate(v))

    conv.rule = f"a list of {n}, each {item.rule.removeprefix('a ')}"
    return conv


@_rule("+1 or -1")
def _elbow(where: str, v: Any) -> int:
    if isinstance(v, bool) or v not in (1, -1):
        raise ScenarioError(f"{where} must be +1 or -1, got {v!r}")
    return int(v)


@_rule("a number > 0, or omitted (derived)")
def _optional_positive(where: str, v: Any) -> float | None:
    return None if v is None else _positive(where, v)


@_rule("3-6 distinct joints of L1 L2 L3 R1 R2 R3")
def _actuated(where: str, v: Any) -> tuple[str, ...]:
    if not isinstance(v, (str, list, tuple)) or not all(isinstance(x, str) for x in v):
        raise ScenarioError(f"{where} must be a list of joint names, got {v!r}")
    try:
        return ActuationSet.parse(v).joints
    except ActuationError as exc:
        raise ScenarioError(f"{where}: {exc} (the paper pair's joints; a mechanism of "
                            "system.mjcf is driven by its file's motors)") from None


def _choice(options: tuple[str, ...]) -> Callable[[str, Any], str]:
    def conv(where: str, v: Any) -> str:
        if v not in options:
            raise ScenarioError(f"{where} must be one of {', '.join(options)}, got {v!r}")
        return str(v)

    conv.rule = "one of " + ", ".join(f'"{o}"' for o in options)
    return conv


@_rule("\"threshold\", \"state\", \"force\" (a mechanism), or [t0, t1] with 0 <= t0 < t1 <= "
       "duration")
def _window(where: str, v: Any) -> str | tuple[float, float]:
    if v in ("threshold", "state", "force"):
        return str(v)
    if isinstance(v, (list, tuple)) and len(v) == 2:
        return _vec(2)(where, v)
    raise ScenarioError(f'{where} must be "threshold", "state", "force" or [t0, t1] in s, '
                        f"got {v!r}")  # fmt: skip


def _joint_names(n: tuple[int, ...]) -> Callable[[str, Any], tuple[str, ...]]:
    """A list of distinct joint names (of system.mjcf) of a length in n (0: empty)."""

    def conv(where: str, v: Any) -> tuple[str, ...]:
        if not isinstance(v, (list, tuple)) or len(v) not in n or not all(
            isinstance(x, str) and x.strip() for x in v
        ):
            raise ScenarioError(f"{where} must be {_sizes(n)} joint names, got {v!r}")
        if len(set(v)) != len(v):
            raise ScenarioError(f"{where} names a joint twice: {list(v)}")
        return tuple(str(x) for x in v)

    conv.rule = f"{_sizes(n)} joint names of system.mjcf"
    return conv


def _sizes(n: tuple[int, ...]) -> str:
    """ "[] or a list of 2 or 3" for n = (0, 2, 3)."""
    rest = " or ".join(str(k) for k in n if k)
    return ("[] or " if 0 in n else "") + f"a list of {rest}"


@_rule("a number in (0, 1), or omitted (derived)")
def _unit_open(where: str, v: Any) -> float | None:
    if v is None:
        return None
    x = _num(where, v)
    if not 0.0 < x < 1.0:
        raise ScenarioError(f"{where} must be in (0, 1), got {v!r}")
    return x


@_rule("an integer >= 0")
def _int_nonneg(where: str, v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise ScenarioError(f"{where} must be an integer >= 0, got {v!r}")
    return v


@_rule("a number > 0, one number > 0 per actuated joint, or a table {joint = number > 0}")
def _motor_limit(where: str, v: Any):
    """None, a positive number, or (joint, limit) pairs in the order L1..R3; a list is kept as
    ("#i", limit) pairs and mapped onto control.actuated in the consistency check."""
    if v is None:
        return None
    if isinstance(v, (list, tuple)):
        if not v:
            raise ScenarioError(f"{where} must not be an empty list")
        return tuple((f"#{i}", _positive(f"{where}[{i}]", x)) for i, x in enumerate(v))
    return _torque_limit(where, v)


@_rule("3 numbers > 0; dmin, dmax in [0.0001, 0.9999]")
def _solimp(where: str, v: Any) -> tuple[float, float, float]:
    out = _vec(3, _positive)(where, v)
    for i in (0, 1):  # MuJoCo clamps dmin, dmax silently to [0.0001, 0.9999]
        if not 0.0001 <= out[i] <= 0.9999:
            raise ScenarioError(f"{where}[{i}] must be in [0.0001, 0.9999], got {v[i]!r}")
    return out


@_rule("a path to an MJCF file (relative to the scenario file), or absent")
def _mechanism_file(where: str, v: Any) -> str:
    if not isinstance(v, str) or not v.strip():
        raise ScenarioError(f"{where} must be a path to an MJCF file, got {v!r}")
    return v


@_rule("a non-empty name")
def _name(where: str, v: Any) -> str:
    if not isinstance(v, str) or not v.strip():
        raise ScenarioError(f"{where} must be a non-empty name, got {v!r}")
    return v


@_rule('a number > 0 (N), or "grasp" (from [grasp]: controller/grasp.py)')
def _F0_max(where: str, v: Any) -> float | str:
    if v == "grasp":
        return "grasp"
    if isinstance(v, str):
        raise ScenarioError(f'{where} must be a number > 0 (N) or "grasp", got {v!r}')
    return _positive(where, v)


@_rule("an integer >= 0")
def _int_any(where: str, v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise ScenarioError(f"{where} must be an integer, got {v!r}")
    if v < 0:
        raise ScenarioError(f"{where} must be >= 0, got {v!r}")
    return int(v)


@_rule("a number > 0 (m), or absent (half the pad separation)")
def _optional_length(where: str, v: Any) -> float | None:
    return _positive(where, v)


@_rule("\"all\", or a list of 3-joint sets")
def _set_list(where: str, v: Any) -> str | tuple[str, ...]:
    """ "all" or a list of non-redundant actuation sets ("L1-L2-R3" or lists of joints)."""
    if v == "all":
        return "all"
    if not isinstance(v, (list, tuple)) or not v:
        raise ScenarioError(
            f'{where} must be "all" or a non-empty list of actuation sets, got {v!r}'
        )
    out = []
    for i, x in enumerate(v):
        try:
            S = ActuationSet.parse(x)
        except (ActuationError, TypeError) as exc:
            raise ScenarioError(f"{where}[{i}]: {exc}") from None
        if S.redundant:
            raise ScenarioError(
                f"{where}[{i}]: {S.name} has {len(S.joints)} joints; candidates are "
                "non-redundant (3 joints)"
            )
        out.append(S.name)
    return tuple(out)


@_rule("[c_off, c_on] with 0 < c_off < c_on < 1")
def _thresholds(where: str, v: Any) -> tuple[float, float]:
    off, on = _vec(2, _positive)(where, v)
    if not off < on < 1.0:
        raise ScenarioError(f"{where} must satisfy 0 < c_off < c_on < 1, got {v!r}")
    return off, on


@_rule("a number > 0, or a table {joint = number > 0}")
def _torque_limit(where: str, v: Any) -> float | tuple[tuple[str, float], ...]:
    """A positive number, or a table joint -> positive number (kept in the order L1..R3)."""
    if isinstance(v, dict):
        if not v:
            raise ScenarioError(f"{where} must not be an empty table")
        # the pair's joints in the order L1..R3, then other names (a mechanism's motors of
        # system.mjcf) as given: checked against the run's joints after every key is read
        other = [k for k in v if k not in JOINTS]
        return tuple((j, _positive(f"{where}.{j}", v[j])) for j in (
            *(j for j in JOINTS if j in v), *other))  # fmt: skip
    return _positive(where, v)


@_rule("a table {joint = number >= 0}")
def _joint_table(where: str, v: Any) -> tuple[tuple[str, float], ...]:
    if not isinstance(v, dict) or not v:
        raise ScenarioError(f"{where} must be a non-empty table {{joint = number}}, got {v!r}")
    return tuple((str(k), _nonneg(f"{where}.{k}", x)) for k, x in v.items())


@_rule("true or false")
def _bool(where: str, v: Any) -> bool:
    if not isinstance(v, bool):
        raise ScenarioError(f"{where} must be true or false, got {v!r}")
    return v


@_rule("a number > 0, or omitted (from [system])")
def _plant_positive(where: str, v: Any) -> float | None:
    return None if v is None else _positive(where, v)


@_rule("a number >= 0, or omitted (from [system])")
def _optional_nonneg(where: str, v: Any) -> float | None:
    return None if v is None else _nonneg(where, v)


@_rule("an integer > 0")
def _int_positive(where: str, v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v <= 0:
        raise ScenarioError(f"{where} must be a positive integer, got {v!r}")
    return v


@_rule('"module:Class", "path/file.py:Class", "path/libx.so", "tcp://HOST:PORT", "ipc://PATH"')
def _controller_ref(where: str, v: Any) -> str | None:
    if v is None or v == "":
        return None
    if not isinstance(v, str):
        raise ScenarioError(f"{where} must be a string naming a controller, got {v!r}")
    from controller.contract import controller_kind

    try:
        controller_kind(v)
    except ValueError as exc:
        raise ScenarioError(f"{where}: {exc}") from None
    return v


@_rule('a list of strings: a command and its arguments, e.g. ["{python}", "client.py", '
       '"{endpoint}"]')
def _command(where: str, v: Any) -> tuple[str, ...]:
    if isinstance(v, str):
        raise ScenarioError(
            f"{where} must be a list of strings (the program, then each argument), e.g. "
            f'["{{python}}", "client.py", "{{endpoint}}"], got the string {v!r}'
        )
    if not isinstance(v, (list, tuple)) or not all(isinstance(x, str) and x for x in v):
        raise ScenarioError(f"{where} must be a list of non-empty strings, got {v!r}")
    return tuple(v)


@_rule("a folder (a string), relative to the scenario file's folder")
def _folder(where: str, v: Any) -> str | None:
    if v is None or v == "":
        return None
    if not isinstance(v, str):
        raise ScenarioError(f"{where} must be a folder (a string), got {v!r}")
    return v


_PARAM_TYPES = (int, float, str, bool)


@_rule("a table of numbers, strings, booleans or lists of them")
def _params_table(where: str, v: Any) -> tuple[tuple[str, Any], ...]:
    if isinstance(v, (list, tuple)) and all(
        isinstance(x, (list, tuple)) and len(x) == 2 and isinstance(x[0], str) for x in v
    ):
        v = dict(v)
    if not isinstance(v, dict):
        raise ScenarioError(f"{where} must be a table ([control.params]), got {v!r}")
    out = []
    for k, x in v.items():
        if isinstance(x, list):
            if not all(isinstance(y, _PARAM_TYPES) for y in x):
                raise ScenarioError(f"{where}: {k} must hold numbers, strings or booleans")
            x = tuple(x)
        elif not isinstance(x, _PARAM_TYPES):
            raise ScenarioError(
                f"{where}: {k} = {x!r} must be a number, string, boolean or a list of them"
            )
        out.append((str(k), x))
    return tuple(sorted(out))


_CONVERTERS: dict[str, dict[str, Callable[[str, Any], Any]]] = {
    "system": {
        **{k: _positive for k in ("a0", "a1", "a2", "b1", "b2", "b3", "m1", "m2", "m3")},
        "g": _nonneg,
        "I3": _optional_positive,
        "mjcf": _mechanism_file,
        "task_site": _name,
    },
    "trajectory": {
        "start": _vec(3),
        "velocity": _vec(3),
        "duration": _positive,
        "elbows": _vec(2, _elbow),
    },
    "control": {
        "actuated": _actuated,
        "kp": _nonneg,
        "kd": _nonneg,
        "method": _choice(METHODS),
        "F0_max": _F0_max,
        "pd_kp": _nonneg,
        "pd_kd": _nonneg,
        "window": _window,
        "weights": _vec(3, _positive),
        "pd_joints": _joint_names((0, 2, 3)),
        "F0_line": _joint_names((0, 2)),
        "bound": _choice(("eq58", "clip")),
        "closed_state": _bool,
        "torque_weights": _vec(6, _positive),
        "switch_sets": _set_list,
        "switch_thresholds": _thresholds,
        "consistent_deviation": _positive,
        "optimal_deviation": _positive,
        "optimal_orientation_deviation": _positive,
        "optimal_half_width": _positive,
        "optimal_nodes": _int_positive,
        "optimal_deviation_weight": _nonneg,
        "lqr_reference": _choice(("optimal", "consistent")),
        "lqr_weights": _vec(3, _positive),
        "epsilon": _unit_open,
        "epsilon_off": _unit_open,
        "rate_hz": _nonneg,
        "delay_s": _nonneg,
        "controller": _controller_ref,
        "params": _params_table,
        "privileged": _bool,
        "timeout_s": _positive,
        "launch": _command,
        "launch_dir": _folder,
        "allow_network": _bool,
    },
    "sim": {
        "timestep": _positive,
        "integrator": _choice(INTEGRATORS),
        "solref": _vec(2, _positive),
        "solimp": _solimp,
        "tolerance": _positive,
        "iterations": _int_positive,
        "plan_timestep": _positive,
    },
    "plant": {
        **{k: _plant_positive for k in ("a0", "a1", "a2", "b1", "b2", "b3", "m1", "m2", "m3")},
        "g": _optional_nonneg,
        "I3": _plant_positive,
        "damping": _vec(6, _nonneg),
        "frictionloss": _vec(6, _nonneg),
        "armature": _vec(6, _nonneg),
        "torque_limit": _motor_limit,
        "mass_scale": _positive,
        "mjcf": _mechanism_file,
        "joint_damping": _joint_table,
    },
    "sensors": {
        "encoder_counts": _int_nonneg,
        "position_noise_rad": _nonneg,
        "velocity_noise_rad_s": _nonneg,
        "velocity": _choice(("exact", "difference")),
        "velocity_filter_hz": _nonneg,
        "wrist_force_noise_N": _nonneg,
        "wrist_moment_noise_Nm": _nonneg,
        "seed": _int_nonneg,
    },
    "checks": {
        "max_abs_torque_Nm": _torque_limit,
        "max_abs_F0_N": _positive,
        "max_path_deviation_m": _positive,
        "max_weld_violation_m": _positive,
        "max_slip_m": _positive,
        "max_task_deviation_m": _positive,
        "max_closure_residual": _positive,
        "min_grasp_margin": _num,
        "require_completed": _bool,
    },
    "grasp": {
        "model": _choice(("weld", "friction")),
        "grip_force_N": _positive,
        "friction": _positive,
        "pad_separation_m": _positive,
        "pad_radius_m": _positive,
        "finger_mass_kg": _positive,
        "cone": _choice(("elliptic", "pyramidal")),
        "impratio": _positive,
        "pad_solref": _vec(2, _positive),
        "pad_solimp": _solimp,
        "priority": _int_any,
        "noslip_iterations": _int_any,
        "slip_tolerance_m": _positive,
        "drop_slip_m": _optional_length,
        "safety_factor": _positive,
    },
}
assert all(
    set(_CONVERTERS[s]) == {f.name for f in fields(c)} for s, c in _SECTIONS.items()
), "every dataclass field needs a converter"
assert all(hasattr(c, "rule") for conv in _CONVERTERS.values() for c in conv.values()), (
    "every converter needs a rule (docs/scenario.md)"
)


def key_rule(section: str, key: str) -> str:
    """The validation rule of one scenario key, in words (docs/scenario.md)."""
    return _CONVERTERS[section][key].rule


SECTIONS = tuple(_SECTIONS)
"""The scenario file's sections, in order."""


def did_you_mean(word: str, options, section: str | None = None) -> str:
    """' (did you mean X?)' for the closest of options, or '' (difflib, cutoff 0.6); with
    section, the keys of other sections are searched too ('... [plant] m3?')."""
    import difflib

    hit = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    if hit:
        return f" (did you mean {hit[0]!r}?)"
    if section is not None:
        for other, keys in _CONVERTERS.items():
            if other != section and word in keys:
                return f" (it is a key of [{other}])"
    return ""


_TOML_CACHE: dict[str, Any] = {}
_TOML_CACHE_SIZE = 512
"""Parsed TOML texts kept (a study resolves the same base text and the same --set values for
every run: parsing them once takes a study's resolution from ~5 ms a run to ~2 ms)."""


def _toml_loads(text: str) -> dict[str, Any]:
    """tomllib.loads(text), a fresh copy of a cached parse (raises TOMLDecodeError alike)."""
    hit = _TOML_CACHE.get(text)
    if hit is None:
        hit = tomllib.loads(text)
        if len(_TOML_CACHE) >= _TOML_CACHE_SIZE:
            _TOML_CACHE.pop(next(iter(_TOML_CACHE)))
        _TOML_CACHE[text] = hit
    return _copy_toml(hit)


def _copy_toml(v):
    """A copy of a parsed TOML value: new dicts and lists, the same immutable leaves."""
    if isinstance(v, dict):
        return {k: _copy_toml(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_copy_toml(x) for x in v]
    return v


_PARTS: dict[object, object] = {}
_PARTS_SIZE = 4096
"""Resolved sections kept so that equal sections of many scenarios are one object (a study's
runs share all but their plant and grid keys: 10^6 runs then hold one [sim], one [checks]
... instead of 10^6 of each)."""


def _shared(part):
    """An equal section resolved before (frozen dataclasses compare by value), else part."""
    try:
        hit = _PARTS.get(part)
    except TypeError:  # a section with an unhashable value
        return part
    if hit is not None:
        return hit
    if len(_PARTS) >= _PARTS_SIZE:
        _PARTS.pop(next(iter(_PARTS)))
    _PARTS[part] = part
    return part


def parse_override(text: str) -> tuple[str, str, Any]:
    """``section.key=value`` → (section, key, value); value in TOML syntax, else a bare string."""
    if "=" not in text or "." not in text.split("=", 1)[0]:
        raise ScenarioError(f"--set {text!r}: expected section.key=value")
    name, raw = text.split("=", 1)
    section, key = name.strip().split(".", 1)
    raw = raw.strip()
    if raw.startswith(("[", "{")) and raw.count("[") + raw.count("{") > raw.count("]") + \
            raw.count("}"):
        raise ScenarioError(
            f"--set {text!r}: an unfinished list; the shell split it at a space: quote the "
            f"whole option, --set '{name.strip()}=[...]'"
        )
    try:
        value = _toml_loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return section, key, value


FRICTION_SIM: dict[str, Any] = {"timestep": 0.0001, "solref": (0.0002, 1.0)}
"""The [sim] keys that [grasp] model = "friction" changes when the scenario does not set them
(measured by experiments/studies/grasp_study.py, docs/grasp.md): RK4 at 0.1 ms, so that the
pads' solref timeconst can be 0.2 ms (its floor of 2 timesteps), which sets the drift of
MuJoCo's velocity-level friction on a moving grasp (slip ∝ timeconst: 8 mm in the paper run's
passage at 2 ms, 2 mm at 0.5 ms, 0.8 mm at 0.2 ms). solref: the welds' (unused: no welds)."""


def friction_sim(sim: SimParams, given: Iterable[str] = ()) -> SimParams:
    """sim with the friction model's defaults (:data:`FRICTION_SIM`) for the keys not in
    given."""
    return replace(sim, **{k: v for k, v in FRICTION_SIM.items() if k not in set(given)})


def load_scenario(
    text: str | None = None, source: str = "<defaults>", overrides: Iterable[str] = ()
) -> Scenario:
    """Parse and validate a scenario.

    Args:
        text: TOML text, or None for the embedded paper scenario.
        source: name of the file, used in error messages.
        overrides: ``section.key=value`` strings applied after the file.

    Raises:
        ScenarioError: one line naming the source, the key and the problem.
    """
    raw: dict[str, dict[str, Any]] = {}
    origin: dict[tuple[str, str], str] = {}
    given: dict[tuple[str, str], str] = {}  # (section, key) -> the file or --set that set it
    if text is not None:
        try:
            data = _toml_loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"{source}: malformed TOML: {exc}") from None
        for section, body in data.items():
            if section not in _SECTIONS:
                raise ScenarioError(
                    f"{source}: unknown section [{section}]{did_you_mean(section, _SECTIONS)}; "
                    "sections are "
                    + ", ".join(f"[{s}]" for s in _SECTIONS)
                )
            if not isinstance(body, dict):
                raise ScenarioError(f"{source}: [{section}] must be a table")
            for key, value in body.items():
                _check_key(source, section, key)
                raw.setdefault(section, {})[key] = value
                origin[section, key] = f"{source}: [{section}] {key}"
                given[section, key] = source
    for ov in overrides:
        section, key, value = parse_override(ov)
        if section not in _SECTIONS:
            raise ScenarioError(f"--set {ov}: unknown section [{section}]"
                                f"{did_you_mean(section, _SECTIONS)}")  # fmt: skip
        if section == "control" and key.startswith("params."):
            table = raw.setdefault(section, {}).get("params", {})
            table = dict(table) if isinstance(table, dict) else {}
            table[key.split(".", 1)[1]] = value
            key, value = "params", table
        _check_key(f"--set {ov}", section, key)
        raw.setdefault(section, {})[key] = value
        origin[section, key] = f"--set {ov.strip()}: [{section}] {key}"
        given[section, key] = f"--set {ov.strip()}"
    parts = {}
    for section, cls in _SECTIONS.items():
        values = {}
        for key, value in raw.get(section, {}).items():
            where = origin[section, key]
            values[key] = _CONVERTERS[section][key](where, value)
        parts[section] = _shared(cls(**values) if values else cls())
    scn = Scenario(**parts)
    scn = _resolve_controller_path(scn, source, given)
    scn = _resolve_launch_dir(scn, source, given)
    if scn.system.mjcf is not None:  # a mechanism of the user's: the numerical route's checks
        scn = _resolve_mechanism_plant(scn, source, given)  # [plant], [checks] of a mechanism
        return _resolve_mechanism(scn, source, given)
    _check_pair_keys(scn, source, given)
    _check_mechanism_law_keys(scn, source, given)
    _check_consistency(scn, source, given)
    scn = _normalise_torque_limit(scn, source, given)
    scn = _resolve_grasp(scn, source, given)
    _check_weld(scn, source, given)
    _check_realtime(scn, source, given)
    _check_plant(scn, source, given)
    _check_workspace(scn, source, given)
    return scn


def _resolve_grasp(scn: Scenario, source: str, given) -> Scenario:
    """The frictional grasp's [sim] defaults (:func:`friction_sim`) and control.F0_max =
    "grasp" turned into its number (controller.grasp.grasp_F0_bound, from [system] and
    [grasp]); the geometry of the pads checked against the hand."""
    g = scn.grasp
    if scn.control.F0_max == "grasp":
        if g.model != "friction":
            raise ScenarioError(
                f'{_sources(source, given, "control.F0_max")}: control.F0_max = "grasp" '
                'needs [grasp] model = "friction"'
            )
        from controller.grasp import grasp_F0_bound

        try:
            bound = grasp_F0_bound(scn.system, g)
        except ScenarioError as exc:
            raise ScenarioError(f"{source}: {exc}") from None
        scn = replace(scn, control=replace(scn.control, F0_max=bound))
    if g.model != "friction":
        return scn
    sim_given = [k for (sec, k) in given if sec == "sim"]
    scn = replace(scn, sim=friction_sim(scn.sim, sim_given))
    from controller.grasp import grasp_problem

    problem = grasp_problem(g, scn.plant_system.b3, scn.sim.timestep)
    if problem is not None:
        keys = ("grasp.pad_separation_m", "grasp.pad_solref", "sim.timestep")
        raise ScenarioError(f"{_sources(source, given, *keys)}: {problem}")
    return scn


def _resolve_mechanism(scn: Scenario, source: str, given) -> Scenario:
    """system.mjcf: the file taken from the scenario file's folder (the working directory for
    --set); the paper pair's own checks do not apply (the file and the plan are checked by
    experiments.mechanism.model.check_scenario, where the commands load it)."""
    origin = given.get(("system", "mjcf"), "")
    path = Path(scn.system.mjcf)
    if not path.is_absolute() and origin and not origin.startswith("--set") and \
            Path(origin).is_file():
        path = Path(origin).resolve().parent / path
    scn = replace(scn, system=replace(scn.system, mjcf=str(path.resolve())))
    scn = _mechanism_law_defaults(scn, source, given)
    if scn.control.method not in ("none", "paper", "redundant"):
        raise ScenarioError(
            f"{_sources(source, given, 'control.method', 'system.mjcf')}: control.method = "
            f"{scn.control.method!r}: a mechanism of system.mjcf takes method \"none\", "
            "\"paper\" or \"redundant\" so far (docs/mechanisms.md)"
        )
    return scn


MECHANISM_ONLY = ("plant.mass_scale", "plant.mjcf", "plant.joint_damping",
                  "checks.max_task_deviation_m", "checks.max_closure_residual")
"""Keys that apply to a mechanism of system.mjcf only (refused for the paper's pair)."""

PAIR_ONLY = (*(f"plant.{k}" for k in ("a0", "a1", "a2", "b1", "b2", "b3", "m1", "m2", "m3",
                                      "g", "I3", "damping", "frictionloss", "armature")),
             "checks.max_path_deviation_m", "checks.max_weld_violation_m", "checks.max_slip_m",
             "checks.min_grasp_margin", "sensors.wrist_force_noise_N",
             "sensors.wrist_moment_noise_Nm")  # fmt: skip
"""Keys of the paper's pair that a mechanism of system.mjcf refuses (docs/mechanisms.md)."""

PAIR_MODEL = (*(f"system.{k}" for k in ("a0", "a1", "a2", "b1", "b2", "b3", "m1", "m2", "m3",
                                        "g", "I3")),
              *(f"sim.{k}" for k in ("timestep", "integrator", "solref", "solimp", "tolerance",
                                     "iterations")),
              *(f"grasp.{k}" for k in ("model", "grip_force_N", "friction", "pad_separation_m",
                                       "pad_radius_m", "finger_mass_kg", "cone", "impratio",
                                       "pad_solref", "pad_solimp", "priority",
                                       "noslip_iterations", "slip_tolerance_m", "drop_slip_m",
                                       "safety_factor")),
              "control.actuated")  # fmt: skip
"""Keys of the pair's model that a mechanism of system.mjcf takes from its file instead (its
bodies, <option>, constraints and motors), refused rather than ignored (a stranger's audit
found sim.timestep recorded in scenario.toml and not used)."""


def _changed(scn: Scenario, keys) -> list[str]:
    """The keys ("section.key") whose value is not their default (a saved scenario.toml
    holds every key at its value)."""
    out = []
    for k in keys:
        section, name = k.split(".")
        if getattr(getattr(scn, section), name) != getattr(_SECTIONS[section](), name):
            out.append(k)
    return out


def _check_pair_keys(scn: Scenario, source: str, given) -> None:
    """The paper's pair: no mechanism-only key; torque tables name the pair's joints."""
    keys = _changed(scn, MECHANISM_ONLY)
    if keys:
        raise ScenarioError(
            f"{_sources(source, given, *keys)}: {', '.join(keys)}: for a mechanism of "
            "system.mjcf only (docs/mechanisms.md), not the paper's pair"
        )
    for key, lim in (("plant.torque_limit", scn.plant.torque_limit),
                     ("checks.max_abs_torque_Nm", scn.checks.max_abs_torque_Nm)):  # fmt: skip
        if isinstance(lim, tuple):
            bad = [j for j, _ in lim if j not in JOINTS and not j.startswith("#")]
            if bad:
                raise ScenarioError(
                    f"{_sources(source, given, key)}: [{key.split('.')[0]}] "
                    f"{key.split('.')[1]}: unknown joint(s) {', '.join(bad)}; joints are "
                    + " ".join(JOINTS)
                )


def _resolve_mechanism_plant(scn: Scenario, source: str, given) -> Scenario:
    """A mechanism: the pair's own [plant], [checks] and wrist-sensor keys refused in one
    line; plant.mjcf taken from the scenario file's folder (the working directory for
    --set). The names in torque tables are checked against the file's motors where it is
    loaded (experiments.mechanism.contract.check_mechanism_keys)."""
    keys = _changed(scn, PAIR_MODEL)
    if keys:
        takes = {"system": "[system] takes mjcf and task_site (the file's bodies hold the "
                 "lengths and masses)",
                 "sim": "[sim] takes plan_timestep (the file's <option> sets the timestep and "
                 "integrator, its constraints their solref and solimp)",
                 "grasp": "[grasp] is the pair's (the file's constraints hold the chain)",
                 "control": "motors are the file's actuators (no control.actuated)"}  # fmt: skip
        what = "; ".join(dict.fromkeys(takes[k.split(".")[0]] for k in keys))
        raise ScenarioError(
            f"{_sources(source, given, *keys)}: {', '.join(keys)}: not for a mechanism of "
            f"system.mjcf, whose file sets {'them' if len(keys) > 1 else 'it'}: {what} "
            "(docs/mechanisms.md)"
        )
    keys = _changed(scn, PAIR_ONLY)
    if keys:
        alt = (" (the task point's: checks.max_task_deviation_m)"
               if "checks.max_path_deviation_m" in keys else "")  # fmt: skip
        takes = {"plant": "[plant] takes torque_limit, mass_scale, mjcf, joint_damping",
                 "checks": "[checks] take max_abs_torque_Nm, max_abs_F0_N, "
                 "max_task_deviation_m, max_closure_residual, require_completed",
                 "sensors": "[sensors] take the joints' keys (no wrist sensors)"}  # fmt: skip
        what = "; its ".join(dict.fromkeys(takes[k.split(".")[0]] for k in keys))
        raise ScenarioError(
            f"{_sources(source, given, *keys)}: {', '.join(keys)}: the paper pair's key"
            f"{'s' if len(keys) > 1 else ''}, not for a mechanism of system.mjcf{alt}; its "
            f"{what} (docs/mechanisms.md)"
        )
    if scn.plant.mjcf is None:
        return scn
    origin = given.get(("plant", "mjcf"), "")
    path = Path(scn.plant.mjcf)
    if not path.is_absolute() and origin and not origin.startswith("--set") and \
            Path(origin).is_file():
        path = Path(origin).resolve().parent / path
    return replace(scn, plant=replace(scn.plant, mjcf=str(path.resolve())))


MECHANISM_LAW_KEYS = {"pd_joints": (), "F0_line": (), "closed_state": False}
"""[control] keys of a mechanism's numerical law (docs/mechanisms.md) and their defaults:
the paper pair's analytic law has its PD on θR, F0 along link 2R and rebuilds its state."""


def _check_mechanism_law_keys(scn: Scenario, source: str, given) -> None:
    """The analytic route refuses the numerical law's options (one line each)."""
    c = scn.control
    for key, default in MECHANISM_LAW_KEYS.items():
        if getattr(c, key) != default:
            raise ScenarioError(
                f"{_sources(source, given, 'control.' + key)}: control.{key} is an option of a "
                "mechanism's numerical law (system.mjcf, docs/mechanisms.md); the paper pair's "
                "analytic law has its PD on θR, F0 along link 2R and rebuilds its state from θR"
            )
    for key, value in (("bound", "clip"), ("window", "force")):
        if getattr(c, key) == value:
            raise ScenarioError(
                f'{_sources(source, given, "control." + key)}: control.{key} = "{value}" is a '
                "rule of a mechanism's numerical law (system.mjcf, docs/mechanisms.md)"
            )


def _mechanism_law_defaults(scn: Scenario, source: str, given) -> Scenario:
    """A mechanism's law: control.window "force" and control.bound "clip" unless given (the
    numerical route's rules before these keys); window "state" refused; closed_state needs
    pd_joints."""
    c = scn.control
    if ("control", "window") not in given:
        c = replace(c, window="force")
    if ("control", "bound") not in given:
        c = replace(c, bound="clip")
    if c.window == "state":
        raise ScenarioError(
            f'{_sources(source, given, "control.window")}: control.window = "state" is not '
            'taken by a mechanism (system.mjcf): "force", "threshold" or [t0, t1]'
        )
    if isinstance(c.window, tuple):
        t0, t1 = c.window
        if not 0.0 <= t0 < t1 <= scn.trajectory.duration:
            src = _sources(source, given, "control.window", "trajectory.duration")
            raise ScenarioError(f"{src}: [control] window = [{t0}, {t1}] must satisfy 0 <= t0 "
                                f"< t1 <= duration = {scn.trajectory.duration}")  # fmt: skip
    if c.closed_state and not c.pd_joints:
        raise ScenarioError(
            f"{_sources(source, given, 'control.closed_state', 'control.pd_joints')}: "
            "control.closed_state rebuilds the state from control.pd_joints, which is empty"
        )
    return replace(scn, control=c)


def _resolve_controller_path(scn: Scenario, source: str, given) -> Scenario:
    """A relative file in control.controller given by a scenario file is taken from that
    file's folder (from the working directory when given with --set)."""
    ref = scn.control.controller
    origin = given.get(("control", "controller"))
    if ref is None or origin is None or origin.startswith("--set"):
        return scn
    from controller.contract import controller_kind, with_base_dir

    if controller_kind(ref) in ("python-file", "c") and Path(origin).is_file():
        ref = with_base_dir(ref, Path(origin).resolve().parent)
        return replace(scn, control=replace(scn.control, controller=ref))
    return scn


def _resolve_launch_dir(scn: Scenario, source: str, given) -> Scenario:
    """control.launch_dir as an absolute folder: default the folder of the scenario file that
    set control.launch, a relative one from the file that set it (from the working directory
    when given with --set)."""
    c = scn.control
    if not c.launch:
        return scn
    key = ("control", "launch_dir") if c.launch_dir is not None else ("control", "launch")
    origin = given.get(key, "")
    base = Path.cwd()
    if origin and not origin.startswith("--set") and Path(origin).is_file():
        base = Path(origin).resolve().parent
    folder = Path(c.launch_dir) if c.launch_dir is not None else Path(".")
    folder = folder if folder.is_absolute() else (base / folder).resolve()
    return replace(scn, control=replace(c, launch_dir=str(folder)))


def _check_key(source: str, section: str, key: str) -> None:
    if key not in _CONVERTERS[section]:
        raise ScenarioError(
            f"{source}: unknown key {key!r} in [{section}]"
            f"{did_you_mean(key, _CONVERTERS[section], section)}; keys are "
            + ", ".join(_CONVERTERS[section])
        )


def _sources(source: str, given: dict[tuple[str, str], str], *keys: str) -> str:
    """The files/--set options that gave any of keys ("section.key"), else source."""
    found = [given[tuple(k.split("."))] for k in keys if tuple(k.split(".")) in given]
    return ", ".join(dict.fromkeys(found)) or source


def _check_consistency(scn: Scenario, source: str, given: dict[tuple[str, str], str]) -> None:
    """Checks across keys, after all of them are read; errors name where the keys came from."""
    c = scn.control
    if c.launch or c.launch_dir is not None or c.allow_network:
        from controller.contract import controller_kind

        if c.controller is None or controller_kind(c.controller) != "zmq":
            keys = [k for k in ("launch", "launch_dir", "allow_network") if (
                "control", k) in given]  # fmt: skip
            src = _sources(source, given, "control.controller",
                           *(f"control.{k}" for k in keys))  # fmt: skip
            raise ScenarioError(
                f"{src}: [control] {', '.join(keys)} {'applies' if len(keys) == 1 else 'apply'} "
                "to a controller over ZeroMQ: "
                f"control.controller must be tcp://... or ipc://..., got {c.controller!r}"
            )
        if c.launch_dir is not None and not c.launch:
            src = _sources(source, given, "control.launch_dir")
            raise ScenarioError(f"{src}: [control] launch_dir without control.launch")
    T = scn.trajectory.duration
    for key in ("timestep", "plan_timestep"):
        dt = getattr(scn.sim, key)
        src = _sources(source, given, f"sim.{key}", "trajectory.duration")
        if dt > T:
            raise ScenarioError(
                f"{src}: [sim] {key} = {dt} s is larger than [trajectory] duration = {T} s"
            )
        if T / dt > MAX_STEPS:
            raise ScenarioError(
                f"{src}: [sim] {key} = {dt} s over [trajectory] duration = {T} s is "
                f"{T / dt:.3g} steps, more than the limit of {MAX_STEPS}"
            )
    w = scn.control.window
    if w == "state" and scn.control.method != "paper":
        src = _sources(source, given, "control.window", "control.method")
        raise ScenarioError(
            f"{src}: [control] window = 'state' is a neighbourhood of method 'paper', not of "
            f"{scn.control.method!r}"
        )
    eps, eps_off = scn.control.epsilon, scn.control.epsilon_off
    if eps is not None and eps_off is not None and not eps_off >= eps:
        src = _sources(source, given, "control.epsilon", "control.epsilon_off")
        raise ScenarioError(
            f"{src}: [control] epsilon_off = {eps_off} must be >= epsilon = {eps} (hysteresis)"
        )
    if w not in ("threshold", "state"):
        t0, t1 = w
        if not (0.0 <= t0 < t1 <= T):
            src = _sources(source, given, "control.window", "trajectory.duration")
            raise ScenarioError(
                f"{src}: [control] window = [{t0}, {t1}] must satisfy 0 <= t0 < t1 <= "
                f"duration = {T} s"
            )
    # with a controller of its own the built-in law's keys (method, kp, window ...) are unused
    builtin = scn.control.controller is None
    if builtin and scn.control.method == "paper" and len(scn.control.actuated) != 3:
        src = _sources(source, given, "control.method", "control.actuated")
        raise ScenarioError(
            f"{src}: [control] method = 'paper' bounds the internal force of a non-redundant "
            f"set (3 joints), got {'-'.join(scn.control.actuated)}; use method = 'redundant'"
        )
    if builtin:
        _check_method(scn, source, given)
    _check_checks(scn, source, given)
    if scn.system.b1 > scn.system.a1 or scn.system.b2 > scn.system.a2:
        src = _sources(source, given, "system.b1", "system.b2", "system.a1", "system.a2")
        raise ScenarioError(f"{src}: [system] b1 <= a1 and b2 <= a2 are required")


def _whole(x: float, dt: float) -> bool:
    n = x / dt
    return abs(n - round(n)) <= 1e-9 * max(1.0, abs(n))


def _check_realtime(scn: Scenario, source: str, given: dict[tuple[str, str], str]) -> None:
    """A controller rate the simulator can hold (a whole number of timesteps per tick), a
    delay of whole timesteps, and a clock for everything that needs one."""
    c, dt = scn.control, scn.sim.timestep
    if c.rate_hz > 0.0:
        src = _sources(source, given, "control.rate_hz", "sim.timestep")
        if c.rate_hz * dt > 1.0 + 1e-12:
            raise ScenarioError(
                f"{src}: [control] rate_hz = {c.rate_hz:g} is above 1/timestep = "
                f"{1.0 / dt:g} Hz"
            )
        if not _whole(1.0 / c.rate_hz, dt):
            raise ScenarioError(
                f"{src}: [control] rate_hz = {c.rate_hz:g}: a tick of {1.0 / c.rate_hz:.6g} s is "
                f"{1.0 / (c.rate_hz * dt):.6g} timesteps of {dt:g} s, not a whole number"
            )
    if c.delay_s > 0.0:
        src = _sources(source, given, "control.delay_s", "sim.timestep", "control.rate_hz")
        if not _whole(c.delay_s, dt):
            raise ScenarioError(
                f"{src}: [control] delay_s = {c.delay_s:g} s is not a multiple of the timestep "
                f"{dt:g} s"
            )
        if c.rate_hz == 0.0 and c.controller is None:
            raise ScenarioError(
                f"{src}: [control] delay_s = {c.delay_s:g} s needs a control rate "
                "(control.rate_hz > 0): a continuous law has no tick to delay"
            )
    if (scn.sensors != SensorParams(seed=scn.sensors.seed) and c.rate_hz == 0.0
            and c.controller is None):  # a user controller ticks every step at rate 0
        keys = [f"sensors.{k}" for k in ("encoder_counts", "position_noise_rad",
                "velocity_noise_rad_s", "velocity", "velocity_filter_hz",
                "wrist_force_noise_N", "wrist_moment_noise_Nm", "seed")]  # fmt: skip
        src = _sources(source, given, *keys, "control.rate_hz")
        raise ScenarioError(
            f"{src}: [sensors] need a control rate (control.rate_hz > 0): the sensors are "
            "read at the controller's ticks"
        )


def _normalise_torque_limit(scn: Scenario, source: str, given) -> Scenario:
    """plant.torque_limit as a number or (joint, limit) pairs of motors of the run."""
    lim = scn.plant.torque_limit
    if not isinstance(lim, tuple):
        return scn
    src = _sources(source, given, "plant.torque_limit", "control.actuated")
    act = tuple(scn.control.actuated)
    if lim and lim[0][0].startswith("#"):  # a list, one per actuated joint
        if len(lim) != len(act):
            raise ScenarioError(
                f"{src}: [plant] torque_limit has {len(lim)} numbers for the {len(act)} "
                f"actuated joints {'-'.join(act)}"
            )
        lim = tuple(zip(act, (v for _, v in lim), strict=True))
    motors = set(act)
    if scn.control.method == "switch":
        from controller.methods.switching import candidate_sets

        motors = motors.union(*(S.joints for S in candidate_sets(scn)))
    bad = [j for j, _ in lim if j not in motors]
    if bad:
        raise ScenarioError(
            f"{src}: [plant] torque_limit names {', '.join(bad)}, which has no motor (motors: "
            f"{' '.join(j for j in JOINTS if j in motors)})"
        )
    return replace(scn, plant=replace(scn.plant, torque_limit=lim))


def _check_weld(scn: Scenario, source: str, given: dict[tuple[str, str], str]) -> None:
    """The welds' solref timeconst at least 2 timesteps: below it MuJoCo raises it silently
    to 2 timesteps (refsafe), and the run would not be the scenario it records (the pads'
    solref has the same rule, controller.grasp.grasp_problem)."""
    if scn.grasp.model != "weld":
        return
    tc, dt = scn.sim.solref[0], scn.sim.timestep
    if tc < 2.0 * dt:
        raise ScenarioError(
            f"{_sources(source, given, 'sim.solref', 'sim.timestep')}: [sim] solref's "
            f"timeconst {tc:g} s is below 2 timesteps ({2.0 * dt:g} s), where MuJoCo would "
            f"silently raise it (refsafe): set sim.solref = [{2.0 * dt!r}, "
            f"{scn.sim.solref[1]!r}] or more"
        )


def _check_plant(scn: Scenario, source: str, given: dict[tuple[str, str], str]) -> None:
    """The plant's own geometry: b1 <= a1, b2 <= a2, and its start at the planned pose."""
    p = scn.plant_system
    if p.b1 > p.a1 or p.b2 > p.a2:
        src = _sources(source, given, "plant.b1", "plant.b2", "plant.a1", "plant.a2",
                       "system.b1", "system.b2", "system.a1", "system.a2")  # fmt: skip
        raise ScenarioError(f"{src}: [plant] b1 <= a1 and b2 <= a2 are required")
    if scn.plant == PlantParams():
        return
    tr = scn.trajectory
    wm = wrist_motion(p, np.asarray(tr.start, float), np.asarray(tr.velocity, float),
                      np.zeros(3))  # fmt: skip
    for arm, sigma in zip("LR", tr.elbows, strict=True):
        try:
            arm_inverse(p, *wm[arm], sigma=sigma, arm=arm, t=np.asarray(0.0))
        except KinematicsError as exc:
            keys = [f"plant.{k}" for k in ("a0", "a1", "a2", "b3")] + list(_MOTION_KEYS)
            raise ScenarioError(
                f"{_sources(source, given, *keys)}: the plant cannot start at the planned "
                f"pose: {exc}"
            ) from None


def _check_method(scn: Scenario, source: str, given: dict[tuple[str, str], str]) -> None:
    """The actuation set each method of controller/methods.py needs."""
    c = scn.control
    act = "-".join(c.actuated)
    src = _sources(source, given, "control.method", "control.actuated")
    if c.method == "consistent" and c.actuated != ("L1", "L2", "R1"):
        raise ScenarioError(
            f"{src}: [control] method = 'consistent' uses eq. 49, derived for L1-L2-R1 only, "
            f"not for {act}"
        )
    if c.method in ("optimal", "lqr") and len(c.actuated) != 3:
        raise ScenarioError(
            f"{src}: [control] method = {c.method!r} needs a non-redundant (3-joint) set, got "
            f"{act}"
        )
    if c.method == "lqr" and c.lqr_reference == "consistent" and c.actuated != ("L1", "L2", "R1"):
        src = _sources(source, given, "control.lqr_reference", "control.actuated")
        raise ScenarioError(
            f"{src}: [control] lqr_reference = 'consistent' needs the set L1-L2-R1 (method "
            f"'consistent'), not {act}; use lqr_reference = 'optimal'"
        )
    if c.method == "redundant" and len(c.actuated) < 4:
        raise ScenarioError(
            f"{src}: [control] method = 'redundant' needs 4-6 actuated joints, got {act}"
        )
    if c.method == "switch":
        if len(c.actuated) != 3:
            raise ScenarioError(
                f"{src}: [control] method = 'switch' needs a non-redundant (3-joint) nominal "
                f"set, got {act}"
            )
        if c.switch_sets != "all" and all(x == act for x in c.switch_sets):
            src = _sources(source, given, "control.switch_sets", "control.actuated")
            raise ScenarioError(
                f"{src}: [control] switch_sets has no set other than the nominal {act}"
            )


def _check_checks(scn: Scenario, source: str, given: dict[tuple[str, str], str]) -> None:
    """A per-joint torque limit must name motors of the run (for "switch": the union of the
    nominal and candidate sets)."""
    lim = scn.checks.max_abs_torque_Nm
    if not isinstance(lim, tuple):
        return
    motors = set(scn.control.actuated)
    if scn.control.method == "switch":
        from controller.methods.switching import candidate_sets

        motors = motors.union(*(S.joints for S in candidate_sets(scn)))
    bad = [j for j, _ in lim if j not in motors]
    if bad:
        src = _sources(source, given, "checks.max_abs_torque_Nm", "control.actuated")
        raise ScenarioError(
            f"{src}: [checks] max_abs_torque_Nm names {', '.join(bad)}, which "
            f"{'is' if len(bad) == 1 else 'are'} not actuated (motors: "
            f"{' '.join(j for j in JOINTS if j in motors)})"
        )


_MOTION_KEYS = (
    "trajectory.start", "trajectory.velocity", "trajectory.duration", "trajectory.elbows",
    "system.a0", "system.a1", "system.a2", "system.b3",
)


@functools.lru_cache(maxsize=256)
def workspace_failure(system: SystemParams, trajectory: TrajectoryParams,
                      plan_timestep: float) -> KinematicsError | None:  # fmt: skip
    """The first failure of either arm on the planned motion (None: feasible).

    Sampled every min(plan_timestep, 10 ms) (at most 10^6 samples). It depends on the motion
    only, so it is computed once per distinct motion and reused (a study of 10^5 runs of one
    motion resolves in seconds, docs/sweeps.md).
    """
    tr = trajectory
    T = tr.duration
    n = max(1, min(math.ceil(T / min(plan_timestep, 0.01)), 1_000_000))
    t = np.linspace(0.0, T, n + 1)
    v = np.asarray(tr.velocity, dtype=float)
    pose = np.asarray(tr.start, dtype=float) + v * t[:, None]
    wm = wrist_motion(system, pose, np.broadcast_to(v, pose.shape), np.zeros_like(pose))
    first: KinematicsError | None = None
    for arm, sigma in zip("LR", tr.elbows, strict=True):
        m = len(t)
        while m > 0:  # arm_inverse reports reach before singularity: look again before it
            try:
                arm_inverse(system, *(a[:m] for a in wm[arm]), sigma=sigma, arm=arm, t=t[:m])
                break
            except KinematicsError as exc:
                if first is None or exc.t < first.t:
                    first = exc
                m = int(np.searchsorted(t, exc.t))
    return first


def _check_workspace(scn: Scenario, source: str, given: dict[tuple[str, str], str]) -> None:
    """The planned motion must stay in both arms' workspaces, away from their singularities
    (:func:`workspace_failure`); the error names the arm and the first sample time at which
    either arm fails."""
    first = workspace_failure(scn.system, scn.trajectory, float(scn.sim.plan_timestep))
    if first is not None:
        src = _sources(source, given, *_MOTION_KEYS)
        raise ScenarioError(f"{src}: the planned motion is not feasible: {first}")


def scenario_to_dict(scn: Scenario) -> dict[str, dict[str, Any]]:
    """The resolved scenario as plain data (tuples as lists), in section order."""

    def plain(v: Any) -> Any:
        if isinstance(v, (tuple, list)) and v and all(
            isinstance(x, (tuple, list)) and len(x) == 2 and isinstance(x[0], str) for x in v
        ):
            return {str(k): x for k, x in v}  # a per-joint table
        return list(v) if isinstance(v, (tuple, list)) else v

    return {s: {k: plain(v) for k, v in asdict(getattr(scn, s)).items()} for s in _SECTIONS}


def scenario_to_toml(scn: Scenario) -> str:
    """The resolved scenario as TOML that :func:`load_scenario` reads back to the same object."""
    lines = []
    for section, body in scenario_to_dict(scn).items():
        lines.append(f"[{section}]")
        for k, v in body.items():
            if v is None:
                continue
            lines.append(f"{k} = {_toml_value(v)}")
        lines.append("")
    return "\n".join(lines)


def _toml_value(v: Any) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    return repr(v)


def with_overrides(scn: Scenario, **sections: dict[str, Any]) -> Scenario:
    """A copy of scn with fields replaced, e.g. with_overrides(s, control={"kp": 10.0})."""
    parts = {s: replace(getattr(scn, s), **vals) for s, vals in sections.items()}
    return replace(scn, **parts)
