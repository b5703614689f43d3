"""``asc-testbed robustness``: every ASC method against random plants, clocks and motors.

    asc-testbed robustness [ROBUSTNESS.toml] [--set ...] --out DIR [--workers N]
                           [--scheduler ADDR] [--force] [--no-record] [--no-figures] [--quiet]

A study file::

    [robustness]
    scenario = "my_scenario.toml"   # optional, relative to this file; default: the paper's
    set = ["trajectory.duration=5"] # optional overrides of the base
    methods = ["paper", "redundant", "switch", "consistent"]
    levels = [0.0, 0.05, 0.1, 0.2]  # relative plant parameter errors, uniform in ±level
    parameters = ["m1", "m2", "m3", "b1", "b2", "b3", "I3"]
    samples = 20                    # random plants per level, the same plants for every method
    seed = 0
    [robustness.grid]               # optional, crossed with everything else
    "control.rate_hz" = [0, 1000, 250]
    "plant.torque_limit" = [1e9, 20.0]

Random plants (:func:`draw_plants`): sample s of every level perturbs the parameters in the
same direction, ``p = p_system (1 + level u_s)`` with ``u_s ~ U(-1, 1)^P`` drawn from PCG64
seeded with ``[seed, s]``, so a plant is the same for every method and grid cell, and its
level only scales it (common random numbers: the curves over levels are smooth). Level 0 is
the model itself, run once (sample 0). The drawn values go to ``[plant]``; the law keeps
``[system]``.

A base scenario with ``system.mjcf`` (a mechanism of the user's, docs/mechanisms.md): the
methods are the numerical law's ("none", "paper"; the default both) and the
``[robustness.controllers]``; the one parameter is ``mass_scale`` (plant.mass_scale = 1 +
level u_s, nominal 1); the tables carry ``max_task_deviation_m`` for the pair's
``max_path_deviation_m``; no grid by default.

Writes ``DIR/runs/<name>/`` (a run folder each, as a sweep's), ``DIR/runs.csv`` (one row per
run), ``DIR/robustness.csv`` (per method, level and grid cell: n_runs, success_rate, p50 and
p95 of the peak torque, the peak path deviation and the energy over the completed runs) and
``DIR/robustness.png``. Resumable and on every executor of the study engine
(experiments/commands/study.py). Exit status 0 when the files are written (a failed run is a
result), 2 for bad input.
"""

from __future__ import annotations

import argparse
import itertools
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from controller.errors import ScenarioError
from controller.grasp import TABLE_KEYS
from controller.params import Scenario, SystemParams
from controller.scenario import _toml_value, load_scenario, scenario_to_toml
from experiments.commands.sweep_spec import RunSpec, _grid_label

__all__ = [
    "DEFAULT", "RobustnessSpec", "load_robustness", "draw_plants", "run_robustness",
    "RUN_COLUMNS", "SUMMARY_COLUMNS", "add_robustness_parser", "cmd_robustness",
]

DEFAULT = {
    "methods": ["paper", "redundant", "switch", "consistent", "optimal", "lqr", "pd"],
    "levels": [0.0, 0.1],
    "parameters": ["m1", "m2", "m3", "I3"],
    "samples": 4,
    "seed": 0,
    "grid": {"control.rate_hz": [0, 1000]},
}
"""The study without a file: 7 methods x (the model + 4 plants with ±10 % masses) x 2 clocks
(continuous, 1 kHz), 70 runs of the paper motion."""

MECHANISM_DEFAULT = {"methods": ["none", "paper"], "levels": [0.0, 0.1],
                     "parameters": ["mass_scale"], "samples": 4, "seed": 0, "grid": {}}
"""The study of a base scenario with system.mjcf (a mechanism): the built-in numerical law's
methods on the file (level 0) and 4 plants with ±10 % masses (plant.mass_scale)."""

MECHANISM_METHODS = ("none", "paper", "redundant")
"""The built-in methods of a mechanism (experiments/mechanism/law.py; "redundant" for a chain
with more motors than degrees of freedom, where "none" and "paper" are refused)."""

MECHANISM_PARAMETERS = ("mass_scale",)
"""What a mechanism's study perturbs: plant.mass_scale = 1 + level u (every body's mass and
inertia of the simulated file; the law keeps the nominal file)."""

SYSTEM_KEYS = ("a0", "a1", "a2", "b1", "b2", "b3", "m1", "m2", "m3", "g", "I3")
_KEYS = {"scenario", "set", "methods", "controllers", "levels", "parameters", "samples",
         "seed", "grid"}

RUN_COLUMNS = ("name", "method", "level", "sample")
"""First columns of runs.csv; then the grid keys, plant.<parameter>, completed, error,
energy_J, max_abs_torque_Nm, max_path_deviation_m, saturated_fraction, checks_passed."""
SUMMARY_COLUMNS = (
    "method", "level", "n_runs", "success_rate",
    "max_abs_torque_Nm_p50", "max_abs_torque_Nm_p95",
    "max_path_deviation_m_p50", "max_path_deviation_m_p95", "energy_J_p50", "energy_J_p95",
)  # fmt: skip
"""Columns of robustness.csv (the grid keys follow level)."""


@dataclass(frozen=True)
class RunSpecR(RunSpec):
    """A robustness run: a RunSpec with its method, level, sample, grid cell and drawn plant."""

    method: str = ""
    level: float = 0.0
    sample: int = 0
    cell: dict[str, Any] = field(default_factory=dict)
    plant: dict[str, float] = field(default_factory=dict)
    error: str | None = None
    """Set when the drawn plant cannot start (a failed run, not bad input)."""


@dataclass(frozen=True)
class RobustnessSpec:
    """A validated study: the base scenario, the runs and where they came from."""

    base: Scenario
    runs: tuple[RunSpecR, ...]
    methods: tuple[str, ...]
    levels: tuple[float, ...]
    parameters: tuple[str, ...]
    grid_keys: tuple[str, ...]
    source: str
    skipped: dict[str, str]
    deviation_key: str = "max_path_deviation_m"
    """The deviation in the tables: |P − P*| of the pair's object, or max_task_deviation_m
    (|x − x*| of the task point) for a mechanism of system.mjcf."""


def draw_plants(system: SystemParams, parameters, level: float, samples: int,
                seed: int) -> list[dict[str, float]]:  # fmt: skip
    """The plants of one level: parameter -> value, p_system (1 + level u_s), u_s from
    PCG64([seed, s]) (level 0: the model, once)."""
    # (mass_scale: a mechanism's plant.mass_scale, nominal 1)
    nominal = {p: (1.0 if p == "mass_scale" else system.inertia3 if p == "I3"
                   else float(getattr(system, p))) for p in parameters}  # fmt: skip
    n = 1 if level == 0.0 else samples
    out = []
    for s in range(n):
        u = np.random.Generator(np.random.PCG64([seed, s])).uniform(-1.0, 1.0, len(parameters))
        out.append({p: float(nominal[p] * (1.0 + level * u[i])) for i, p in enumerate(parameters)})
    return out


def _num_list(where: str, v: Any, lo: float, hi: float, closed_hi: bool) -> list[float]:
    if not isinstance(v, list) or not v:
        raise ScenarioError(f"{where} must be a non-empty list of numbers, got {v!r}")
    out = []
    for i, x in enumerate(v):
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            raise ScenarioError(f"{where}[{i}] must be a finite number, got {x!r}")
        if not (lo <= x and (x <= hi if closed_hi else x < hi)):
            raise ScenarioError(f"{where}[{i}] must be in [{lo:g}, {hi:g}), got {x!r}")
        out.append(float(x))
    return out


def build_robustness(body: dict, base_text: str | None, base_source: str,
                     extra_sets: list[str], source: str, max_runs: int | None = None,
                     progress: bool = False) -> RobustnessSpec:  # fmt: skip
    """Resolve and validate every run of a study (ScenarioError names the source); more than
    max_runs runs are refused before any is resolved; progress shows the resolution."""
    from experiments.commands.common import check_max_runs
    from experiments.commands.compare import METHODS, method_overrides
    from experiments.output.progress import Progress

    bad = set(body) - _KEYS
    if bad:
        raise ScenarioError(f"{source}: unknown key(s) {', '.join(sorted(bad))} in "
                            f"[robustness]; keys are {', '.join(sorted(_KEYS))}")  # fmt: skip
    sets = body.get("set", [])
    if not isinstance(sets, list) or not all(isinstance(s, str) for s in sets):
        raise ScenarioError(f"{source}: [robustness] set must be a list of 'section.key=value'")
    try:
        base = load_scenario(base_text, base_source, sets + extra_sets)
    except ScenarioError as exc:
        raise ScenarioError(f"{source}: base scenario: {exc}") from None
    mechanism = base.system.mjcf is not None
    if mechanism:  # a mechanism of system.mjcf (docs/mechanisms.md, "robustness")
        from experiments.mechanism.model import check_scenario

        try:
            check_scenario(base)
        except ScenarioError as exc:
            raise ScenarioError(f"{source}: base scenario: {exc}") from None
        from dataclasses import replace

        base = replace(base, control=replace(base.control, controller=None))
    defaults = MECHANISM_DEFAULT if mechanism else DEFAULT
    methods = body.get("methods", defaults["methods"])
    if not isinstance(methods, list) or not methods or not all(isinstance(m, str) for m in methods):
        raise ScenarioError(f"{source}: [robustness] methods must be a non-empty list of names")
    unknown = [m for m in methods if m not in (MECHANISM_METHODS if mechanism else METHODS)]
    if unknown:
        raise ScenarioError(f"{source}: [robustness] unknown method(s) {', '.join(unknown)}; "
                            f"methods are {', '.join(MECHANISM_METHODS if mechanism else METHODS)}"
                            + (" (a mechanism of system.mjcf)" if mechanism else ""))  # fmt: skip
    levels = _num_list(f"{source}: [robustness] levels", body.get("levels", DEFAULT["levels"]),
                       0.0, 1.0, closed_hi=False)  # fmt: skip
    params = body.get("parameters", defaults["parameters"])
    allowed = MECHANISM_PARAMETERS if mechanism else SYSTEM_KEYS
    if not isinstance(params, list) or not params or any(p not in allowed for p in params):
        what = ("[plant] keys of a mechanism of system.mjcf" if mechanism
                else "[system] keys")  # fmt: skip
        raise ScenarioError(f"{source}: [robustness] parameters must be a non-empty list of "
                            f"{what} ({' '.join(allowed)}), got {params!r}")  # fmt: skip
    samples = body.get("samples", DEFAULT["samples"])
    seed = body.get("seed", DEFAULT["seed"])
    for key, v in (("samples", samples), ("seed", seed)):
        if isinstance(v, bool) or not isinstance(v, int) or v < (1 if key == "samples" else 0):
            raise ScenarioError(f"{source}: [robustness] {key} must be an integer "
                                f"{'>= 1' if key == 'samples' else '>= 0'}, got {v!r}")  # fmt: skip
    grid = body.get("grid", defaults["grid"] if "grid" not in body and not body else {})
    if not isinstance(grid, dict):
        raise ScenarioError(f"{source}: [robustness.grid] must be a table of key = [values]")
    for k, v in grid.items():
        if not isinstance(v, list) or not v:
            raise ScenarioError(f"{source}: [robustness.grid] {k!r} must be a non-empty list")
    controllers = body.get("controllers", {})
    if not isinstance(controllers, dict) or not all(
        isinstance(v, str) for v in controllers.values()
    ):
        raise ScenarioError(f"{source}: [robustness.controllers] must be a table of "
                            "name = \"control.controller reference\"")  # fmt: skip
    from controller.contract import controller_kind, with_base_dir

    refs = {}
    for name, ref in controllers.items():
        try:
            controller_kind(ref)
        except ValueError as exc:
            raise ScenarioError(f"{source}: [robustness.controllers] {name}: {exc}") from None
        src = Path(source)
        refs[name] = with_base_dir(ref, src.resolve().parent if src.is_file() else Path.cwd())
    if mechanism:
        by_method, skipped = _mechanism_overrides(methods, refs, source)
    else:
        by_method, skipped = method_overrides(base, tuple(methods), controllers=refs)
    text = scenario_to_toml(base)
    keys = list(grid)
    n = (len(by_method) * sum(1 if lv == 0 else samples for lv in levels)
         * math.prod(len(v) for v in grid.values()))  # fmt: skip
    check_max_runs(n, max_runs, f"{source}: the study")
    bar = Progress(n, "resolving", enabled=progress, unit="runs resolved", final_line=False)
    runs: list[RunSpecR] = []
    for method, msets in by_method.items():
        for level in levels:
            for s, plant in enumerate(draw_plants(base.system, params, level, samples, seed)):
                # level 0 is the model itself: no [plant] (the ideal run, bit for bit)
                psets = [f"plant.{p}={v!r}" for p, v in plant.items()] if level else []
                for combo in itertools.product(*(grid[k] for k in keys)) if keys else [()]:
                    cell = dict(zip(keys, combo, strict=True))
                    gsets = [f"{k}={_toml_value(v)}" for k, v in cell.items()]
                    name = "__".join([method, f"L{level:g}", f"s{s}"]
                                     + [_grid_label(k, v) for k, v in cell.items()])  # fmt: skip
                    overrides = tuple(msets + psets + gsets)
                    params_ = {"method": method, "level": level, "sample": s, **cell,
                               **{f"plant.{p}": v for p, v in plant.items()}}  # fmt: skip
                    try:
                        scn = load_scenario(text, f"{source}: run {name}", overrides)
                        err = None
                    except ScenarioError as exc:
                        if "the plant cannot start" not in str(exc):
                            raise
                        scn, err = base, str(exc)
                    runs.append(RunSpecR(name, overrides, params_, scn, method, level, s,
                                         cell, plant, err))  # fmt: skip
                    bar.update(1)
    bar.close()
    dev = "max_task_deviation_m" if mechanism else "max_path_deviation_m"
    return RobustnessSpec(base, tuple(runs), tuple(by_method), tuple(levels), tuple(params),
                          tuple(keys), source, skipped, dev)  # fmt: skip


def _mechanism_overrides(methods, refs: dict[str, str], source: str):
    """A mechanism's rows: control.method for the built-in numerical law's methods, and
    control.controller for each [robustness.controllers] entry."""
    from experiments.commands.compare import _quote

    out: dict[str, list[str]] = {m: [f"control.method={m}"] for m in methods}
    for name, ref in refs.items():
        if name in out or name in MECHANISM_METHODS:
            raise ScenarioError(f"{source}: [robustness.controllers] {name}: the name of a "
                                "built-in method; choose another")  # fmt: skip
        out[name] = [f"control.controller={_quote(ref)}"]
    return out, {}


def load_robustness(path: Path | None, extra_sets: list[str] | None = None,
                    max_runs: int | None = None, progress: bool = False) -> RobustnessSpec:
    """Read a study file (None: the default study) with --set overrides of its base;
    max_runs and progress as in :func:`build_robustness`."""
    extra = list(extra_sets or [])
    if path is None:
        return build_robustness(dict(DEFAULT), None, "<paper scenario>", extra,
                                "<default robustness study>", max_runs, progress)  # fmt: skip
    from experiments.output.folders import read_text

    path = Path(path)
    text = read_text(path, "robustness file")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: malformed TOML: {exc}") from None
    if set(data) != {"robustness"} or not isinstance(data["robustness"], dict):
        raise ScenarioError(f"{path}: a robustness file has one table [robustness] (got "
                            f"{', '.join(sorted(data)) or 'none'})")  # fmt: skip
    body = data["robustness"]
    base_text, base_source = None, "<paper scenario>"
    if "scenario" in body:
        if not isinstance(body["scenario"], str):
            raise ScenarioError(f"{path}: [robustness] scenario must be a file name")
        bpath = (path.parent / body["scenario"]).resolve()
        base_text = read_text(bpath, "scenario")
        base_source = str(bpath)
    return build_robustness(body, base_text, base_source, extra, str(path), max_runs, progress)


def _p(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


def _run_row(spec: RunSpecR, grid_keys, params, res: dict,
             dev_key: str = "max_path_deviation_m") -> dict[str, Any]:  # fmt: skip
    s = res["summary"] or {}
    tau = [v for v in (s.get("max_abs_torque_Nm") or {}).values() if v is not None]
    sat = [v for v in (s.get("saturated_fraction") or {}).values() if v is not None]
    row: dict[str, Any] = {"name": spec.name, "method": spec.method, "level": spec.level,
                           "sample": spec.sample}  # fmt: skip
    row.update({k: spec.cell[k] for k in grid_keys})
    row.update({f"plant.{p}": spec.plant[p] for p in params})
    err = res["error"] or s.get("error")
    row.update(
        completed=bool(s.get("completed", False)) and res["error"] is None,
        error=err,
        energy_J=s.get("energy_J"),
        max_abs_torque_Nm=max(tau) if tau else None,
        **{dev_key: s.get(dev_key)},
        saturated_fraction=max(sat) if sat else None,
        checks_passed=bool(s.get("checks_passed", False)) and res["error"] is None,
    )
    if "max_slip_m" in s:  # the frictional grasp (docs/grasp.md)
        row.update({k: s.get(k) for k in GRASP_RUN_COLUMNS})
    return row


GRASP_RUN_COLUMNS = (*TABLE_KEYS, "slipped")
"""runs.csv's columns of the frictional grasp; robustness.csv gets held_rate (the share of
runs whose object did not slip) and max_slip_m_p95."""


def summarise(rows: list[dict], grid_keys, dev_key: str = "max_path_deviation_m") -> list[dict]:
    """robustness.csv: per method, level and grid cell over its runs."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        key = (r["method"], r["level"], *(r[k] for k in grid_keys))
        groups.setdefault(key, []).append(r)
    out = []
    for key, rs in groups.items():
        ok = [r for r in rs if r["completed"]]
        row = {"method": key[0], "level": key[1]}
        row.update(dict(zip(grid_keys, key[2:], strict=True)))
        row.update(n_runs=len(rs), success_rate=len(ok) / len(rs))
        for q in ("max_abs_torque_Nm", dev_key, "energy_J"):
            vals = [float(r[q]) for r in ok if r[q] is not None]
            row[f"{q}_p50"], row[f"{q}_p95"] = _p(vals, 50), _p(vals, 95)
        if any("max_slip_m" in r for r in rs):
            row["held_rate"] = sum(1 for r in rs if r.get("slipped") is False) / len(rs)
            row["max_slip_m_p95"] = _p([float(r["max_slip_m"]) for r in rs
                                        if r.get("max_slip_m") is not None], 95)  # fmt: skip
        out.append(row)
    return out


@dataclass
class RobustnessOutcome:
    folder: Path
    rows: list[dict]
    summary: list[dict]
    ran: list[str]
    wall_s: float
    figure: Path | None


def run_robustness(
    study: RobustnessSpec, out: Path, *, workers: int | None = None,
    scheduler: str | None = None, force: bool = False, record: bool = True,
    figures: bool = True, progress: bool = True, retry_failed: bool = False,
    timeseries: bool = True,
) -> RobustnessOutcome:  # fmt: skip
    """Run the study into out (resumable); write runs.csv, robustness.csv, robustness.png."""
    from experiments.commands.study import execute, study_folder
    from experiments.output.folders import write_rows_csv

    out = Path(out)
    root = out / "runs"
    runnable = [s for s in study.runs if s.error is None]
    with study_folder(out, root, runnable):
        ex = execute(runnable, root, workers=workers, scheduler=scheduler, force=force,
                     record=record, progress=progress, desc="robustness",
                     retry_failed=retry_failed, timeseries=timeseries)  # fmt: skip
        by_name = {r["name"]: r for r in ex.results}
        rows = []
        for spec in study.runs:
            res = by_name.get(spec.name, {"name": spec.name, "summary": None,
                                          "error": spec.error})  # fmt: skip
            rows.append(_run_row(spec, study.grid_keys, study.parameters, res,
                                 study.deviation_key))  # fmt: skip
        dev = study.deviation_key
        cols = [*RUN_COLUMNS, *study.grid_keys, *(f"plant.{p}" for p in study.parameters),
                "completed", "error", "energy_J", "max_abs_torque_Nm", dev,
                "saturated_fraction", "checks_passed"]  # fmt: skip
        grasp = any("max_slip_m" in r for r in rows)
        write_rows_csv(out / "runs.csv", rows, cols + (list(GRASP_RUN_COLUMNS) if grasp else []))
        summary = summarise(rows, study.grid_keys, dev)
        scols = [*SUMMARY_COLUMNS[:2], *study.grid_keys,
                 *(c.replace("max_path_deviation_m", dev) for c in SUMMARY_COLUMNS[2:]),
                 *(("held_rate", "max_slip_m_p95") if grasp else ())]  # fmt: skip
        write_rows_csv(out / "robustness.csv", summary, scols)
        fig = _figure(summary, study, out / "robustness.png") if figures else None
    return RobustnessOutcome(out, rows, summary, ex.ran, ex.wall_s, fig)


def _figure(summary: list[dict], study: RobustnessSpec, path: Path) -> Path:
    """Success rate and p95 peak torque against level, one line per method and grid cell."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(13.5, 4.4), dpi=130)
    lines: dict[tuple, list[dict]] = {}
    for r in summary:
        lines.setdefault((r["method"], *(r[k] for k in study.grid_keys)), []).append(r)
    styles = ["-", "--", ":", "-."]
    markers = ["o", "s", "^", "D", "v"]
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    cells = sorted({key[1:] for key in lines}, key=str)
    levels = sorted({r["level"] for r in summary})
    span = 100 * (levels[-1] - levels[0]) if len(levels) > 1 else 1.0
    for n_line, (key, rs) in enumerate(lines.items()):
        rs = sorted(rs, key=lambda r: r["level"])
        m = study.methods.index(key[0]) if key[0] in study.methods else 0
        c = cells.index(key[1:])
        ls, mk = styles[c % len(styles)], markers[c % len(markers)]
        shift = 0.012 * span * (n_line - 0.5 * (len(lines) - 1))  # lines that coincide stay visible
        cell = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                         for k, v in zip(study.grid_keys, key[1:], strict=True))  # fmt: skip
        label = key[0] + (f" ({cell})" if cell else "")
        lv = [100 * r["level"] + shift for r in rs]
        a.plot(lv, [100 * r["success_rate"] for r in rs], ls, marker=mk,
               color=colours[m % len(colours)], label=label)  # fmt: skip
        p95 = [np.nan if r["max_abs_torque_Nm_p95"] is None else r["max_abs_torque_Nm_p95"]
               for r in rs]  # fmt: skip
        b.plot(lv, p95, ls, marker=mk, color=colours[m % len(colours)], label=label)
    a.set(xlabel="plant parameter error level (± %; lines shifted apart to stay visible)",
          ylabel="runs completed (%)", ylim=(-5, 105), title="success rate")  # fmt: skip
    b.set(xlabel="plant parameter error level (± %)", ylabel="p95 of peak |τ| (N m)",
          title="peak torque of the completed runs", yscale="log")  # fmt: skip
    for ax in (a, b):
        ax.grid(True, alpha=0.3)
    b.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))  # beside, not on, the lines
    fig.suptitle(f"robustness: {', '.join(study.parameters)} perturbed; {study.source}",
                 fontsize=9)  # fmt: skip
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def format_table(summary: list[dict], grid_keys, dev_key: str = "max_path_deviation_m") -> str:
    """The summary as an aligned text table (dev_key: the deviation's column)."""
    head = ["method", "level", *grid_keys, "runs", "success", "p95|τ| N m", "p95 dev mm",
            "p50 E J"]  # fmt: skip

    def f(v, fmt):
        return "-" if v is None else format(v, fmt)

    body = [[r["method"], f"{r['level']:g}", *(f"{r[k]:g}" if isinstance(r[k], float)
             else str(r[k]) for k in grid_keys), str(r["n_runs"]),
             f"{100 * r['success_rate']:.0f} %", f(r["max_abs_torque_Nm_p95"], ".3g"),
             f(None if r[f"{dev_key}_p95"] is None else 1e3 * r[f"{dev_key}_p95"], ".3g"),
             f(r["energy_J_p50"], ".3g")] for r in summary]  # fmt: skip
    if any("held_rate" in r for r in summary):  # the frictional grasp
        head = [*head, "held", "p95 slip mm"]
        body = [[*b, f"{100 * r['held_rate']:.0f} %" if "held_rate" in r else "-",
                 f(None if r.get("max_slip_m_p95") is None else 1e3 * r["max_slip_m_p95"],
                   ".3g")] for b, r in zip(body, summary, strict=True)]  # fmt: skip
    w = [max(len(x[i]) for x in [head, *body]) for i in range(len(head))]
    return "\n".join("  ".join(c.rjust(w[i]) for i, c in enumerate(x)) for x in [head, *body])


def add_robustness_parser(sub) -> None:
    """Register ``robustness``."""
    from experiments.commands.common import add_exec_args, add_record_args, add_timeseries_args

    p = sub.add_parser(
        "robustness", help="every ASC method against random plants, clocks and motors",
        description="Runs already complete in --out are skipped; an interrupted study is "
        "resumed by the same command. --force redoes every run.",
    )
    p.add_argument("study", nargs="?", help="robustness TOML (default: a small study)")
    p.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE",
                   help="override one key of the base scenario (repeatable)")  # fmt: skip
    p.add_argument("--out", required=True, help="study folder")
    add_exec_args(p)
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler, e.g. tcp://host:8786")
    add_record_args(p)
    add_timeseries_args(p)
    p.add_argument("--no-figures", action="store_true", help="no PNG figure")
    p.set_defaults(func=cmd_robustness)


def cmd_robustness(args: argparse.Namespace) -> int:
    """Run the study; print the summary table and where the files are."""
    from experiments.commands.common import check_workers
    from experiments.commands.study import check_scheduler
    from experiments.output.folders import check_out_dir

    check_workers(args)
    if args.scheduler is not None:
        check_scheduler(args.scheduler)
    study = load_robustness(Path(args.study) if args.study else None, args.set or [],
                            max_runs=args.max_runs, progress=not args.quiet)  # fmt: skip
    check_out_dir(args.out)
    res = run_robustness(study, Path(args.out), workers=args.workers, scheduler=args.scheduler,
                         force=args.force, record=not args.no_record,
                         figures=not args.no_figures, progress=not args.quiet,
                         retry_failed=args.retry_failed,
                         timeseries=not args.no_timeseries)  # fmt: skip
    print(format_table(res.summary, study.grid_keys, study.deviation_key))
    for m, why in study.skipped.items():
        print(f"  {m}: left out: {why}")
    done = len(res.rows) - len(res.ran)
    print(f"{res.folder / 'robustness.csv'}, {res.folder / 'runs.csv'}: {len(res.rows)} runs "
          f"({len(res.ran)} run now, {done} complete already); wall {res.wall_s:.1f} s")
    if res.figure:
        print(f"figure: {res.figure}")
    return 0
