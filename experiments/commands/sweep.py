"""Sweeps: one MuJoCo run per neighbourhood width, in parallel, resumable.

Each run is written to ``DIR/.NAME.tmp-PID`` and renamed to ``DIR/NAME`` only when all its
files (summary.json, timeseries.csv, scenario.toml, provenance.json, recording.rrd) are
complete, so an interrupted sweep never leaves a folder that looks like a result; at the end
``DIR/sweep.csv`` and ``DIR/sweep.rrd`` (every run overlaid) are written. Started
again with the same command, a sweep skips every run whose folder is complete and whose
scenario.toml is the run's resolved scenario, and redoes the rest (``force=True`` redoes all).

The runs, the executors (in-process, process pool, Dask) and resuming are the study engine's,
experiments/commands/study.py: the files are identical whichever executor ran them.

A run that fails (diverges, NaN, MuJoCo warning, an ASC met with method "none", arm out of
reach) is written with ``completed = false`` and its reason and time; the sweep goes on.

A mechanism of system.mjcf (docs/mechanisms.md): the same engine (study.run_one hands such a
member to experiments.output.mechanism.write_study_member), rows of :data:`MECH_COLUMNS`,
``sweep.rrd`` from experiments/output/mech_overlay.py and ``figures/mechanism_sweep.png``.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from controller.errors import TestbedError
from controller.grasp import TABLE_KEYS
from experiments.commands.study import check_scheduler, execute, study_folder
from experiments.commands.sweep_spec import RunSpec, SweepSpec

__all__ = [
    "run_sweep", "SweepOutcome", "ROW_COLUMNS", "format_table", "add_sweep_parser", "cmd_sweep",
]

ROW_COLUMNS: tuple[str, ...] = (
    "name",
    "neighbourhood",
    "width_s",
    "F0_max_N",
    "window_s",
    "energy_J",
    "max_abs_torque_Nm",
    "max_path_deviation_m",
    "max_abs_F0_N",
    "completed",
    "error",
    "checks_passed",
)
"""Columns of sweep.csv (energy_abs_net_power_J, ∫|Στω|dt in J, and the grid keys
follow). width_s is the total length of the neighbourhood(s), s; window_s "t0-t1" in s;
max_abs_torque_Nm over all actuated joints."""

GRASP_COLUMNS: tuple[str, ...] = TABLE_KEYS
"""Columns added to sweep.csv and the table when a run holds the object by friction
(controller.grasp.TABLE_KEYS, docs/grasp.md)."""

OVERLAY = "sweep.rrd"
"""The overlay of every run (experiments/output/overlay.py), opened first by view."""


@dataclass
class SweepOutcome:
    """What a sweep did."""

    folder: Path
    rows: list[dict[str, Any]]
    """One row per run, in the sweep's order (ROW_COLUMNS plus the grid keys)."""
    ran: list[str]
    """Names of the runs executed now (the others were complete already)."""
    wall_s: float
    figures: list[Path]

    @property
    def all_completed(self) -> bool:
        return all(r["completed"] for r in self.rows)

    @property
    def all_passed(self) -> bool:
        """Every run completed and passed the checks of its [checks]."""
        return all(r["completed"] and r["checks_passed"] for r in self.rows)


MECH_COLUMNS: tuple[str, ...] = (
    "name", "F0_max_N", "max_abs_torque", "max_abs_F0_N", "max_task_deviation_m",
    "max_closure_residual", "asc_crossings_s", "n_crossings", "completed", "error",
)
"""Columns of sweep.csv for a mechanism of system.mjcf (docs/mechanisms.md), followed by
max_abs_torque_<motor joint> (over the samples of timeseries.csv) and the grid keys:
max_abs_torque over every step (N m, N for a slide), max_abs_F0_N (N), max_task_deviation_m
(|x − x*| of the position, m), asc_crossings_s the run's own crossings ("t1 t2", s)."""


def _mech_row(spec: RunSpec, summary: dict[str, Any] | None, error: str | None = None) -> dict:
    """One row of a mechanism sweep (MECH_COLUMNS) from its run's summary."""
    s = summary or {}
    done = bool(s.get("completed", False)) and error is None
    cross = s.get("asc_crossings_s") or []
    row: dict[str, Any] = {
        "name": spec.name,
        "F0_max_N": float(spec.scenario.control.F0_max),
        "max_abs_torque": s.get("max_abs_torque"),
        "max_abs_F0_N": s.get("max_abs_F0"),
        "max_task_deviation_m": s.get("max_task_deviation_m"),
        "max_closure_residual": s.get("max_closure_residual"),
        "asc_crossings_s": cross,
        "n_crossings": len(cross) if summary is not None else None,
        "completed": done,
        "error": error if error is not None else s.get("error"),
        "checks_passed": done and bool(s.get("checks_passed", True)),  # its [checks]
        "_checks": s.get("checks") or [],
    }
    for j, v in (s.get("max_abs_torque_per_motor") or {}).items():
        row[f"max_abs_torque_{j}"] = v
    for k, v in spec.params.items():
        if k not in ("F0_max_N", "window_s"):
            row[k] = v
    return row


def _row(spec: RunSpec, summary: dict[str, Any] | None, error: str | None = None) -> dict:
    s = summary or {}
    wins = s.get("windows_s") or []
    tau = s.get("max_abs_torque_Nm") or {}
    tau_vals = [v for v in tau.values() if v is not None]
    row: dict[str, Any] = {
        "name": spec.name,
        "neighbourhood": "threshold" if spec.scenario.control.window == "threshold" else "explicit",
        "width_s": sum(b - a for a, b in wins) if wins else 0.0,
        "F0_max_N": spec.scenario.control.F0_max,
        "window_s": ";".join(f"{a:.4f}-{b:.4f}" for a, b in wins),
        "energy_J": s.get("energy_J"),
        "max_abs_torque_Nm": max(tau_vals) if tau_vals else None,
        "max_path_deviation_m": s.get("max_path_deviation_m"),
        "max_abs_F0_N": s.get("max_abs_F0_N"),
        "completed": bool(s.get("completed", False)) and error is None,
        "error": error if error is not None else s.get("error"),
        "checks_passed": bool(s.get("checks_passed", False)) and error is None,
        "energy_abs_net_power_J": s.get("energy_abs_net_power_J"),
        "_checks": s.get("checks") or [],
    }
    if "max_slip_m" in s or spec.scenario.grasp.model == "friction":  # docs/grasp.md
        row.update({k: s.get(k) for k in GRASP_COLUMNS})
    for k, v in spec.params.items():
        if k not in ("F0_max_N", "window_s"):
            row[k] = v
    return row


def run_sweep(
    sweep: SweepSpec,
    out: Path,
    workers: int | None = None,
    scheduler: str | None = None,
    force: bool = False,
    record: bool = True,
    figures: bool = True,
    progress: bool = True,
    video: bool = False,
    retry_failed: bool = False,
    timeseries: bool = True,
) -> SweepOutcome:
    """Run every member of the sweep that is not complete in out; write out/sweep.csv.

    Args:
        sweep: validated sweep (experiments.commands.sweep_spec.load_sweep).
        out: sweep folder; one subfolder per run.
        workers: processes (default: one per core; 1 runs in this process).
        scheduler: address of a Dask distributed scheduler (overrides workers).
        force: redo complete runs too.
        record: write a rerun recording per run.
        figures: write the sweep's figures into out/figures.
        progress: a progress bar over runs on stderr.
        video: render each run to video.mp4 (experiments/output/video.py).
        timeseries: write each run's timeseries.csv (the figures and the overlay recording
            read them: without, figures and record must be False).
    """
    if not timeseries and (figures or record):
        raise TestbedError("--no-timeseries: the sweep's figures and its overlay recording "
                           "are drawn from the runs' timeseries.csv; add --no-figures and "
                           "--no-record")  # fmt: skip
    out = Path(out)
    with study_folder(out, specs=sweep.runs):
        ex = execute(sweep.runs, out, workers=workers, scheduler=scheduler, force=force,
                     record=record, progress=progress, video=video, desc="sweep",
                     retry_failed=retry_failed, timeseries=timeseries)  # fmt: skip
        mech = sweep.base.system.mjcf is not None
        make = _mech_row if mech else _row
        rows = [make(spec, r["summary"], r["error"]) for spec, r in
                zip(sweep.runs, ex.results, strict=True)]  # fmt: skip
        _write_csv(out / "sweep.csv", rows)
        if mech:
            return _finish_mechanism(sweep, out, rows, ex, record, figures)
        if record:
            from experiments.output.overlay import write_overlay

            write_overlay(
                [(s.name, out / s.name) for s in sweep.runs], out / OVERLAY,
                title=f"sweep {sweep.source}", F0_ref=sweep.base.control.F0_max,
            )  # fmt: skip
        figs = _figures(sweep, out, rows) if figures else []
    return SweepOutcome(out, rows, ex.ran, ex.wall_s, figs)


def _finish_mechanism(sweep: SweepSpec, out: Path, rows: list[dict], ex, record: bool,
                      figures: bool) -> SweepOutcome:  # fmt: skip
    """A mechanism sweep's overlay (experiments/output/mech_overlay.py) and figure
    (experiments/output/mech_figures.py: figures/mechanism_sweep.png)."""
    if record:
        from experiments.output.mech_overlay import write_mechanism_overlay

        write_mechanism_overlay([(s.name, out / s.name) for s in sweep.runs], out / OVERLAY,
                                f"sweep {sweep.source}",
                                F0_ref=float(sweep.base.control.F0_max))  # fmt: skip
    figs = []
    if figures:
        from experiments.output.mech_figures import sweep_figure

        (out / "figures").mkdir(exist_ok=True)
        figs = [sweep_figure(rows, out / "figures" / "mechanism_sweep.png",
                             title=f"sweep of {Path(sweep.base.system.mjcf).name}",
                             grid_keys=mechanism_grid_keys(rows))]  # fmt: skip
    return SweepOutcome(out, rows, ex.ran, ex.wall_s, figs)


def _write_csv(path: Path, rows: list[dict]) -> None:
    from experiments.output.folders import write_rows_csv

    if rows and "max_task_deviation_m" in rows[0]:  # a mechanism (MECH_COLUMNS)
        cols = list(MECH_COLUMNS) + sorted(
            {k for r in rows for k in r if not k.startswith("_")} - set(MECH_COLUMNS)
            - {"checks_passed"})  # fmt: skip
        write_rows_csv(path, rows, cols)
        return
    extra = ["energy_abs_net_power_J"]
    cols = list(ROW_COLUMNS) + extra + sorted(
        {k for r in rows for k in r if not k.startswith("_")} - set(ROW_COLUMNS) - set(extra)
    )
    write_rows_csv(path, rows, cols)


def format_table(rows: Iterable[dict]) -> str:
    """The sweep table as fixed-width text (what `asc-testbed sweep` prints)."""
    from experiments.output.figures import grid_keys

    rows = list(rows)
    if rows and "max_task_deviation_m" in rows[0]:
        return format_mechanism_table(rows)
    nw = max([24] + [len(r["name"]) for r in rows])
    grid = grid_keys(rows)  # the swept values beside the widths (kp with its kd, ...)
    grasp = any("max_slip_m" in r for r in rows)
    gw = {k: max(len(k.rsplit(".", 1)[-1]), *(len(_cell(r.get(k))) for r in rows)) for k in grid}
    ghead = "".join(f" {k.rsplit('.', 1)[-1]:>{gw[k]}s}" for k in grid)
    head = (
        f"{'run':{nw}s} {'width s':>8s} {'F0* N':>6s}{ghead} {'window s':>15s} {'energy J':>9s} "
        f"{'max|τ| N m':>10s} {'max dev mm':>10s} {'max|F0| N':>9s}"
        + (f" {'slip mm':>8s} {'margin':>7s}" if grasp else "") + "  completed"
    )
    lines = [head, "-" * len(head)]

    def f(v, fmt):
        return format(v, fmt) if isinstance(v, (int, float)) and v is not None else "-"

    for r in rows:
        dev = r["max_path_deviation_m"]
        lines.append(
            f"{r['name']:{nw}s} {f(r['width_s'], '8.4f')} {f(r['F0_max_N'], '6.0f')}"
            + "".join(f" {_cell(r.get(k)):>{gw[k]}s}" for k in grid)
            + f" {(r['window_s'] or '-')[:15]:>15s} {f(r['energy_J'], '9.3f')} "
            f"{f(r['max_abs_torque_Nm'], '10.3f')} "
            f"{f(dev * 1e3 if dev is not None else None, '10.2f')} "
            f"{f(r['max_abs_F0_N'], '9.2f')}"
            + (f" {f(None if r.get('max_slip_m') is None else 1e3 * r['max_slip_m'], '8.3f')}"
               f" {f(r.get('min_grasp_margin'), '7.3f')}" if grasp else "")
            + "  " + ("yes" if r["completed"] else f"NO: {r['error']}")
        )
    return "\n".join(lines)


def mechanism_grid_keys(rows: list[dict]) -> list[str]:
    """The swept keys of a mechanism sweep's rows ([sweep.grid], [sweep.zip])."""
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in MECH_COLUMNS and k != "checks_passed" and k not in keys
                 and not k.startswith(("_", "max_abs_torque_"))]  # fmt: skip
    return keys


def format_mechanism_table(rows: list[dict]) -> str:
    """A mechanism sweep's table: F0*, the grid keys, peak |τ| (over every step; per motor
    over the samples), peak |F0|, the largest task deviation, the crossings, completed."""
    nw = max([16] + [len(r["name"]) for r in rows])
    grid = mechanism_grid_keys(rows)
    motors = [k for k in rows[0] if k.startswith("max_abs_torque_")] if rows else []
    gw = {k: max(len(k.rsplit(".", 1)[-1]), *(len(_cell(r.get(k))) for r in rows)) for k in grid}
    tw = {k: max(10, len(k[15:]) + 8) for k in motors}

    def f(v, fmt):
        return format(v, fmt) if isinstance(v, (int, float)) and v is not None else "-"

    head = (f"{'run':{nw}s} {'F0* N':>6s}" + "".join(f" {k.rsplit('.', 1)[-1]:>{gw[k]}s}"
            for k in grid) + f" {'max|τ|':>10s}"
            + "".join(f" {'|τ| ' + k[15:]:>{tw[k]}s}" for k in motors)
            + f" {'max|F0| N':>9s} {'max dev mm':>10s} {'crossings s':>16s}  completed")
    lines = [head, "-" * len(head)]
    for r in rows:
        dev = r["max_task_deviation_m"]
        cross = " ".join(f"{x:.3f}" for x in r["asc_crossings_s"] or []) or "none"
        lines.append(
            f"{r['name']:{nw}s} {f(r['F0_max_N'], '6.3g')}"
            + "".join(f" {_cell(r.get(k)):>{gw[k]}s}" for k in grid)
            + f" {f(r['max_abs_torque'], '10.4g')}"
            + "".join(f" {f(r.get(k), f'{tw[k]}.4g')}" for k in motors)
            + f" {f(r['max_abs_F0_N'], '9.4g')} {f(None if dev is None else 1e3 * dev, '10.3g')}"
            f" {cross[:16]:>16s}  " + ("yes" if r["completed"] else f"NO: {r['error']}")
        )
    return "\n".join(lines)


def _cell(v: object) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return "-" if v is None else str(v)


def _pick_pair(sweep: SweepSpec, rows: list[dict]) -> tuple[RunSpec, RunSpec] | None:
    """The two runs shown in the paper-style figures: the threshold run at the base F0*
    (else the first threshold run) and the first explicit window (else the next run)."""
    runs = list(sweep.runs)
    thr = [s for s in runs if s.scenario.control.window == "threshold"]
    exp = [s for s in runs if s.scenario.control.window != "threshold"]
    a = next((s for s in thr if s.scenario.control.F0_max == sweep.base.control.F0_max), None)
    a = a or (thr[0] if thr else None)
    b = exp[0] if exp else next((s for s in runs if s is not a), None)
    if a is None or b is None:
        return None
    return a, b


def _figures(sweep: SweepSpec, out: Path, rows: list[dict]) -> list[Path]:
    try:
        from experiments.output import figures
    except ImportError:
        return []
    fig_dir = out / "figures"
    fig_dir.mkdir(exist_ok=True)
    paths = [figures.tradeoff_figure(rows, fig_dir / "energy_vs_deviation.png")]
    if sweep.base.control.controller is not None or sweep.base.control.method == "pd":
        return paths  # the paper's figures (F0 of eq. 57/58, α̂) are those of its law
    pair = _pick_pair(sweep, rows)
    if pair and all((out / s.name / "summary.json").is_file() for s in pair):
        paths += figures.paper_figures(sweep.base, out / pair[0].name, out / pair[1].name, fig_dir)
    return paths


# --- command line -------------------------------------------------------------------------


def add_sweep_parser(sub) -> None:
    """Register ``sweep``."""
    from experiments.commands.common import (
        add_exec_args,
        add_record_args,
        add_timeseries_args,
        add_video_args,
    )

    sw = sub.add_parser(
        "sweep",
        help="MuJoCo runs over neighbourhood widths (resumable, parallel)",
        description="Runs already complete in --out are skipped; an interrupted sweep is "
        "resumed by the same command. --force redoes every run. A base scenario with "
        "system.mjcf (a mechanism, docs/mechanisms.md) sweeps F0_max and [sweep.grid] / "
        "[sweep.zip] keys (no windows; the default sweep: F0* alone), one MuJoCo run of the "
        "numerical law per member; its table and sweep.csv have the mechanism's columns.",
    )
    sw.add_argument("sweep", nargs="?", help="sweep TOML (default: F0* 20-100 N + 2.64-3.44 s)")
    sw.add_argument(
        "--set", action="append", metavar="SECTION.KEY=VALUE",
        help="override one key of the base scenario (repeatable)",
    )
    sw.add_argument("--out", required=True, help="sweep folder")
    add_exec_args(sw)
    sw.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler, e.g. tcp://host:8786")
    add_record_args(sw)
    add_timeseries_args(sw)
    add_video_args(sw)
    sw.add_argument("--no-figures", action="store_true", help="no PNG figures")
    sw.set_defaults(func=cmd_sweep)


def cmd_sweep(args) -> int:
    """One MuJoCo run per neighbourhood width; sweep.csv, the printed table, figures."""
    from experiments.commands.common import check_workers, prepare_video
    from experiments.commands.sweep_spec import load_sweep
    from experiments.output.folders import check_out_dir

    check_workers(args)
    if args.scheduler is not None:
        check_scheduler(args.scheduler)
    spec = load_sweep(Path(args.sweep) if args.sweep else None, args.set or [],
                      max_runs=args.max_runs, progress=not args.quiet)  # fmt: skip
    check_out_dir(args.out)
    video = prepare_video(args)
    res = run_sweep(
        spec,
        Path(args.out),
        workers=args.workers,
        scheduler=args.scheduler,
        force=args.force,
        record=not args.no_record,
        figures=not args.no_figures,
        progress=not args.quiet,
        video=video,
        retry_failed=args.retry_failed,
        timeseries=not args.no_timeseries,
    )
    print(format_table(res.rows))
    skipped = len(res.rows) - len(res.ran)
    print(
        f"{res.folder / 'sweep.csv'}: {len(res.rows)} runs ({len(res.ran)} run now, {skipped} "
        f"complete already), {sum(not r['completed'] for r in res.rows)} not completed; "
        f"wall {res.wall_s:.1f} s"
    )
    died = [r for r in res.rows if str(r.get("error") or "").startswith(
        ("worker died", "controller crashed"))]  # fmt: skip
    if died:  # the runs that cost a worker its life, by name
        print("  lost with their worker: " + "; ".join(f"{r['name']} ({r['error']})"
                                                     for r in died))  # fmt: skip
    if res.figures:
        print(f"figures: {res.figures[0].parent}")
    from controller.checks import failure_lines

    for r in res.rows:
        for line in failure_lines(r["_checks"], prefix=f"{r['name']}: "):
            if "require_completed" not in line:
                print(line, file=sys.stderr)
    return 0 if res.all_passed else 1
