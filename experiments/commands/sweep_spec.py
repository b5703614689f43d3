"""Sweep files: which runs a sweep consists of, validated before anything runs.

A sweep is a base scenario and a list of neighbourhood widths, each given as an F0* value
(threshold neighbourhood, ``control.window = "threshold"``) or as an explicit window [t0, t1],
optionally crossed with a grid of other keys (gains, weights, masses ...)::

    [sweep]
    scenario = "my_scenario.toml"        # optional, relative to this file; default: paper
    set = ["control.kd=15"]               # optional overrides applied to the base
    F0_max = [20, 30, 40, 50, 60, 70, 80, 100]   # N, threshold neighbourhoods
    windows = [[2.64, 3.44]]              # s, explicit neighbourhoods (at the base F0*)

    [sweep.grid]                          # optional: every run for every combination
    "control.kp" = [50.0, 100.0]

    [sweep.zip]                           # optional: values paired key by key (equal lengths)
    "control.kp" = [25.0, 100.0, 400.0]   # kp with its own critically damped kd = 2 √kp
    "control.kd" = [10.0, 20.0, 40.0]

The runs are every width × every combination of the grid × every row of the zip (a key in
both the grid and the zip is refused).

Every run's scenario is resolved and validated when the sweep file is read, so a typo in the
100th run fails at once with one line naming the sweep file, the run and the key.
"""

from __future__ import annotations

import itertools
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from controller.errors import ScenarioError
from controller.params import Scenario
from controller.scenario import _toml_value, load_scenario

__all__ = ["RunSpec", "SweepSpec", "load_sweep", "default_sweep", "DEFAULT_F0_MAX", "PAPER_WINDOW",
           "MAX_RUNS", "check_max_runs"]  # fmt: skip

MAX_RUNS = 10_000
"""Default of --max-runs: a study above it is refused before anything is resolved."""


def check_max_runs(n: int, max_runs: int | None, what: str) -> None:
    """ScenarioError (one line, exit 2) if the study's n runs exceed max_runs."""
    if max_runs is not None and n > max_runs:
        raise ScenarioError(
            f"{what} has {n} runs, more than --max-runs {max_runs}; pass --max-runs {n} to "
            "allow it"
        )


DEFAULT_F0_MAX: tuple[float, ...] = (20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 100.0)
"""F0* values of the default sweep, N (the paper's 50 N among them)."""

PAPER_WINDOW: tuple[float, float] = (2.64, 3.44)
"""The paper's wider neighbourhood, s (section 8)."""

_SWEEP_KEYS = {"scenario", "set", "F0_max", "windows", "grid", "zip"}


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: its folder name, the swept values and the resolved scenario."""

    name: str
    """Folder name, made of the swept parameters (e.g. ``F0star_50__control.kp_100``)."""
    overrides: tuple[str, ...]
    """The ``section.key=value`` strings applied to the base scenario for this run."""
    params: dict[str, Any]
    """Swept values of this run: F0_max_N or window_s, plus the grid keys."""
    scenario: Scenario
    """Fully resolved scenario."""


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: base scenario text and the runs."""

    base_text: str | None
    base_source: str
    base_sets: tuple[str, ...]
    runs: tuple[RunSpec, ...]
    source: str = "<default sweep>"
    base: Scenario = field(default_factory=Scenario)


def _num_list(where: str, v: Any) -> list[float]:
    if not isinstance(v, list):
        raise ScenarioError(f"{where} must be a list of numbers, got {v!r}")
    out = []
    for i, x in enumerate(v):
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            raise ScenarioError(f"{where}[{i}] must be a finite number, got {x!r}")
        out.append(float(x))
    return out


def _fmt_num(x: float) -> str:
    return f"{x:g}"


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._+-]+", "_", text).strip("_")


def _grid_label(key: str, value: Any) -> str:
    if isinstance(value, float):
        v = _fmt_num(value)
    elif isinstance(value, list):
        v = "-".join(_fmt_num(x) if isinstance(x, float) else str(x) for x in value)
    else:
        v = str(value)
    return _slug(f"{key}_{v}")


def _widths(
    where: str, F0s: list[float], windows: list[list[float]], keep_window: bool = False
) -> list[tuple[str, list[str], dict[str, Any]]]:
    """The sweep's neighbourhoods: each F0* with its threshold window (keep_window: the base
    scenario's window instead, a mechanism's, whose law's default is "force"), then each
    explicit window."""
    out = []
    for F in F0s:
        window = [] if keep_window else ['control.window="threshold"']
        out.append(
            (
                _slug(f"F0star_{_fmt_num(F)}"),
                [f"control.F0_max={F!r}", *window],
                {"F0_max_N": F, "window_s": None},
            )
        )
    for i, w in enumerate(windows):
        if not isinstance(w, list) or len(w) != 2:
            raise ScenarioError(f"{where}: windows[{i}] must be [t0, t1] in s, got {w!r}")
        t0, t1 = _num_list(f"{where}: windows[{i}]", w)
        out.append(
            (
                _slug(f"window_{_fmt_num(t0)}-{_fmt_num(t1)}"),
                [f"control.window=[{t0!r}, {t1!r}]"],
                {"F0_max_N": None, "window_s": (t0, t1)},
            )
        )
    return out


def build_sweep(
    base_text: str | None,
    base_source: str,
    base_sets: list[str],
    F0s: list[float],
    windows: list[list[float]],
    grid: dict[str, list[Any]],
    source: str,
    max_runs: int | None = None,
    progress: bool = False,
    zipped: dict[str, list[Any]] | None = None,
) -> SweepSpec:
    """Resolve every run of a sweep (raises ScenarioError naming the source and the run):
    every width × every combination of grid × every row of zipped (values paired key by
    key: the i-th run of the zip takes the i-th value of every key).

    A sweep of more than max_runs runs is refused before anything is resolved; progress
    shows the resolution (experiments/output/progress.py, silent when it is quick).
    """
    from experiments.output.progress import Progress

    try:
        base = load_scenario(base_text, base_source, base_sets)
    except ScenarioError as exc:
        raise ScenarioError(f"{source}: base scenario: {exc}") from None
    if base.system.mjcf is not None:  # a mechanism of the user's (docs/mechanisms.md)
        _check_mechanism_sweep(base, source, windows)
    widths = _widths(source, F0s, windows, keep_window=base.system.mjcf is not None)
    if not widths and not (grid or zipped):
        raise ScenarioError(f"{source}: [sweep] needs an F0_max value, a window, a [sweep.grid] "
                            "or a [sweep.zip]")  # fmt: skip
    if not widths:  # a grid or zip alone (e.g. a controller of your own): the base's width
        widths = [("", [], {"F0_max_N": None, "window_s": None})]
    keys = list(grid)
    for k in keys:
        if not isinstance(grid[k], list) or not grid[k]:
            raise ScenarioError(f"{source}: [sweep.grid] {k!r} must be a non-empty list")
    zipped = dict(zipped or {})
    zkeys = list(zipped)
    for k in zkeys:
        if not isinstance(zipped[k], list) or not zipped[k]:
            raise ScenarioError(f"{source}: [sweep.zip] {k!r} must be a non-empty list")
        if k in grid:
            raise ScenarioError(f"{source}: {k!r} is in both [sweep.grid] and [sweep.zip]")
    lengths = {len(zipped[k]) for k in zkeys}
    if len(lengths) > 1:
        raise ScenarioError(
            f"{source}: [sweep.zip] lists must have one length (they are paired value by "
            "value), got " + ", ".join(f"{k} {len(zipped[k])}" for k in zkeys)
        )
    zrows = [list(zip(zkeys, row, strict=True)) for row in zip(*(zipped[k] for k in zkeys),
                                                                strict=True)] or [[]]  # fmt: skip
    n = len(widths) * math.prod(len(grid[k]) for k in keys) * len(zrows)
    check_max_runs(n, max_runs, f"{source}: the sweep")
    bar = Progress(n, "resolving", enabled=progress, unit="runs resolved", final_line=False)
    runs: list[RunSpec] = []
    names: set[str] = set()
    combos = [list(zip(keys, combo, strict=True)) + z
              for combo in (itertools.product(*(grid[k] for k in keys)) if keys else [()])
              for z in zrows]  # fmt: skip
    for wname, wsets, wparams in widths:
        for pairs in combos:
            gsets = [f"{k}={_toml_value(v)}" for k, v in pairs]
            name = "__".join(x for x in [wname] + [_grid_label(k, v) for k, v in pairs] if x)
            if name in names:
                raise ScenarioError(f"{source}: run {name!r} appears twice")
            names.add(name)
            overrides = tuple(base_sets) + tuple(wsets) + tuple(gsets)
            try:
                scn = load_scenario(base_text, base_source, overrides)
            except ScenarioError as exc:
                raise ScenarioError(f"{source}: run {name}: {exc}") from None
            params = dict(wparams)
            params.update(dict(pairs))
            runs.append(RunSpec(name, overrides, params, scn))
            bar.update(1)
    bar.close()
    return SweepSpec(base_text, base_source, tuple(base_sets), tuple(runs), source, base)


def _check_mechanism_sweep(base: Scenario, source: str, windows: list) -> None:
    """A sweep of a mechanism (system.mjcf): its file and plan checked once
    (experiments.mechanism.model.check_scenario); explicit windows refused in one line (the
    numerical law's neighbourhood is where |F0| > F0*: a mechanism's sweep is over F0* and
    the grid's keys)."""
    from experiments.mechanism.model import check_scenario

    if windows:
        raise ScenarioError(
            f"{source}: windows: a mechanism of system.mjcf has no explicit neighbourhood "
            "(the numerical law bounds F0 wherever |F0| > F0*); sweep F0_max and [sweep.grid] "
            "keys instead (docs/mechanisms.md)"
        )
    try:
        check_scenario(base)
    except ScenarioError as exc:
        raise ScenarioError(f"{source}: base scenario: {exc}") from None


def default_sweep(base_text: str | None = None, base_source: str = "<paper scenario>",
                  base_sets: list[str] | None = None,
                  max_runs: int | None = None) -> SweepSpec:  # fmt: skip
    """The default sweep: F0* over DEFAULT_F0_MAX plus the paper's window 2.64-3.44 s (for a
    mechanism of system.mjcf F0* alone: it has no explicit window)."""
    sets = list(base_sets or [])
    try:
        mech = load_scenario(base_text, base_source, sets).system.mjcf is not None
    except ScenarioError:
        mech = False  # build_sweep reports it, naming the base
    return build_sweep(
        base_text, base_source, sets, list(DEFAULT_F0_MAX),
        [] if mech else [list(PAPER_WINDOW)], {}, "<default sweep>", max_runs,
    )


def load_sweep(path: Path | None, extra_sets: list[str] | None = None,
               max_runs: int | None = None, progress: bool = False) -> SweepSpec:  # fmt: skip
    """Read a sweep file (None: the default sweep) and apply --set overrides to its base;
    max_runs and progress as in :func:`build_sweep`."""
    extra = list(extra_sets or [])
    if path is None:
        return default_sweep(base_sets=extra, max_runs=max_runs)
    from experiments.output.folders import read_text

    path = Path(path)
    text = read_text(path, "sweep file")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: malformed TOML: {exc}") from None
    unknown = set(data) - {"sweep"}
    if unknown or "sweep" not in data or not isinstance(data["sweep"], dict):
        raise ScenarioError(
            f"{path}: a sweep file has one table [sweep] (got {', '.join(sorted(data)) or 'none'})"
        )
    body = data["sweep"]
    bad = set(body) - _SWEEP_KEYS
    if bad:
        raise ScenarioError(
            f"{path}: unknown key(s) {', '.join(sorted(bad))} in [sweep]; keys are "
            + ", ".join(sorted(_SWEEP_KEYS))
        )
    base_text, base_source = None, "<paper scenario>"
    if "scenario" in body:
        if not isinstance(body["scenario"], str):
            raise ScenarioError(f"{path}: [sweep] scenario must be a file name")
        bpath = (path.parent / body["scenario"]).resolve()
        try:
            base_text = bpath.read_text()
        except OSError as exc:
            raise ScenarioError(f"{path}: [sweep] scenario {bpath}: {exc.strerror}") from None
        base_source = str(bpath)
    sets = body.get("set", [])
    if not isinstance(sets, list) or not all(isinstance(s, str) for s in sets):
        raise ScenarioError(f"{path}: [sweep] set must be a list of 'section.key=value' strings")
    F0s = _num_list(f"{path}: [sweep] F0_max", body.get("F0_max", []))
    windows = body.get("windows", [])
    if not isinstance(windows, list):
        raise ScenarioError(f"{path}: [sweep] windows must be a list of [t0, t1]")
    grid = body.get("grid", {})
    if not isinstance(grid, dict):
        raise ScenarioError(f"{path}: [sweep.grid] must be a table of key = [values]")
    zipped = body.get("zip", {})
    if not isinstance(zipped, dict):
        raise ScenarioError(f"{path}: [sweep.zip] must be a table of key = [values]")
    return build_sweep(base_text, base_source, sets + extra, F0s, windows, grid, str(path),
                       max_runs, progress, zipped)  # fmt: skip
