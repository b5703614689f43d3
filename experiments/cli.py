"""asc-testbed: MuJoCo validation testbed for two planar 3R arms near their ASCs.

    asc-testbed plan [SCENARIO.toml] [--set section.key=value ...] --out DIR
    asc-testbed run  [SCENARIO.toml] [--set ...] --out DIR
    asc-testbed asc  [SCENARIO.toml] [--set ...] [--json]
    asc-testbed sweep [SWEEP.toml] [--set ...] --out DIR [--workers N] [--scheduler ADDR] [--force]
    asc-testbed reproduce --out DIR
    asc-testbed view DIR [DIR ...] [--print]
    asc-testbed bench [--json] [--repeat N] [--scaling]
    asc-testbed compare [SCENARIO.toml] [--set ...] --out DIR

Bad input exits with status 2 and one line ``error: ...``; a run that does not complete
writes its summary with completed = false and exits with status 1.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from controller.errors import TestbedError
from controller.params import Scenario
from controller.scenario import load_scenario

__all__ = ["main", "scenario_from_args"]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, status 2, as for every bad input
        print(f"error: {message}", file=sys.stderr)
        raise SystemExit(2)


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """Load SCENARIO (or the embedded paper scenario) with the --set overrides
    (load_scenario also checks that the planned motion stays in both arms' workspaces)."""
    text, source = None, "<paper scenario>"
    if args.scenario is not None:
        from experiments.output.folders import read_text

        text = read_text(args.scenario, "scenario")
        source = str(Path(args.scenario))
    return load_scenario(text, source, args.set or [])


def _add_scenario_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", nargs="?", help="scenario TOML (default: the paper scenario)")
    p.add_argument(
        "--set",
        action="append",
        metavar="SECTION.KEY=VALUE",
        help="override one key (TOML value syntax; repeatable)",
    )


def cmd_plan(args: argparse.Namespace) -> int:
    """Analytic run of the law (no MuJoCo): summary.json + timeseries.csv in --out."""
    from controller.planner import simulate
    from experiments.output.folders import check_out_dir, write_run

    scn = scenario_from_args(args)
    check_out_dir(args.out)
    result = simulate(scn)
    out = write_run(result, Path(args.out))
    s = result.summary()
    print(_summary_line(s, out))
    if not result.completed:
        print(f"run not completed: {result.error}", file=sys.stderr)
        return 1
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    """Closed-loop MuJoCo run: the same outputs as plan, from MuJoCo's state, plus MuJoCo's
    wrist forces and the weld violation."""
    from experiments.output.folders import check_out_dir, write_run
    from experiments.sim.simulate import run_mujoco

    scn = scenario_from_args(args)
    check_out_dir(args.out)
    result = run_mujoco(scn, progress=not args.quiet)
    out = write_run(result, Path(args.out))
    s = result.summary()
    print(_summary_line(s, out))
    print(
        f"  weld violation max {s['max_weld_violation_m']:.3g} m, "
        f"{s['max_weld_violation_rad']:.3g} rad; wrist force rel. error (outside the "
        f"neighbourhood) {_num(s['wrist_force_max_rel_error']):.3g}"
    )
    if not result.completed:
        print(f"run not completed: {result.error}", file=sys.stderr)
        return 1
    return 0


def _num(v: float | None) -> float:
    return float("nan") if v is None else float(v)


def _summary_line(s: dict, out: Path) -> str:
    tau = ", ".join(f"{j} {v:.3f}" for j, v in s["max_abs_torque_Nm"].items() if v is not None)
    win = s["window_s"]
    win_txt = f"[{win[0]:.3f}, {win[1]:.3f}] s" if win else "none"
    asc = ", ".join(f"{t:.3f}" for t in s["t_asc_s"]) or "none"
    return (
        f"{out}: completed={s['completed']} ASC t={asc} s window={win_txt} "
        f"energy={s['energy_J']:.3f} J max|tau| N m: {tau}; "
        f"max|F0|={s['max_abs_F0_N']:.3f} N max dev P={s['max_path_deviation_m'] * 1e3:.3f} mm"
    )


def cmd_asc(args: argparse.Namespace) -> int:
    """ASC crossing times of all 20 non-redundant sets on the planned motion."""
    from controller.planner import planned_asc_times

    scn = scenario_from_args(args)
    times = planned_asc_times(scn)
    if args.json:
        print(json.dumps({k: [round(t, 9) for t in v] for k, v in times.items()}, indent=2))
        return 0
    active = "-".join(scn.control.actuated)
    print(f"ASC crossings on the planned motion (0-{scn.trajectory.duration:g} s)")
    print(f"{'set':10s}  times (s)")
    for k, v in times.items():
        mark = "  <- active" if k == active else ""
        print(f"{k:10s}  {', '.join(f'{t:.4f}' for t in v) or '-'}{mark}")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    """One MuJoCo run per neighbourhood width; sweep.csv, the printed table, figures."""
    from experiments.commands.sweep import format_table, run_sweep
    from experiments.commands.sweep_spec import load_sweep

    _check_workers(args)
    if args.scheduler is not None:
        from experiments.commands.sweep import check_scheduler

        check_scheduler(args.scheduler)
    spec = load_sweep(Path(args.sweep) if args.sweep else None, args.set or [])
    from experiments.output.folders import check_out_dir

    check_out_dir(args.out)
    res = run_sweep(
        spec,
        Path(args.out),
        workers=args.workers,
        scheduler=args.scheduler,
        force=args.force,
        record=not args.no_record,
        figures=not args.no_figures,
        progress=not args.quiet,
    )
    print(format_table(res.rows))
    skipped = len(res.rows) - len(res.ran)
    print(
        f"{res.folder / 'sweep.csv'}: {len(res.rows)} runs ({len(res.ran)} run now, {skipped} "
        f"complete already), {sum(not r['completed'] for r in res.rows)} not completed; "
        f"wall {res.wall_s:.1f} s"
    )
    if res.figures:
        print(f"figures: {res.figures[0].parent}")
    return 0 if res.all_completed else 1


def cmd_reproduce(args: argparse.Namespace) -> int:
    """The paper's table beside the testbed's (MuJoCo runs of the two neighbourhoods)."""
    from experiments.commands.reproduce import reproduce

    _check_workers(args)
    from experiments.output.folders import check_out_dir

    check_out_dir(args.out)
    return reproduce(
        Path(args.out), workers=args.workers, force=args.force, progress=not args.quiet
    )


def _check_workers(args: argparse.Namespace) -> None:
    if args.workers is not None and args.workers < 1:
        raise TestbedError(f"--workers must be >= 1, got {args.workers}")


def cmd_view(args: argparse.Namespace) -> int:
    """Open the rerun viewer on run or sweep folders (experiments/record.py)."""
    from experiments.output.record import cmd_view as view

    return view(args)


def cmd_bench(args: argparse.Namespace) -> int:
    """Steps/s, callback cost, logging overhead, sweep time (experiments/bench.py)."""
    from experiments.commands.bench import cmd_bench as bench

    return bench(args)


def cmd_compare(args: argparse.Namespace) -> int:
    """All ASC remedies on the same motion in MuJoCo, one table (experiments/compare.py)."""
    from experiments.commands.compare import cmd_compare as compare

    return compare(args)


COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "plan": cmd_plan,
    "asc": cmd_asc,
    "run": cmd_run,
    "sweep": cmd_sweep,
    "reproduce": cmd_reproduce,
    "view": cmd_view,
    "bench": cmd_bench,
    "compare": cmd_compare,
}


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="asc-testbed", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    sp = sub.add_parser("plan", help="analytic run of the paper's law (no MuJoCo)")
    _add_scenario_args(sp)
    sp.add_argument("--out", required=True, help="output folder")
    sr = sub.add_parser("run", help="closed-loop MuJoCo run with the law in the callback")
    _add_scenario_args(sr)
    sr.add_argument("--out", required=True, help="output folder")
    sr.add_argument("--quiet", action="store_true", help="no progress line")
    sa = sub.add_parser("asc", help="ASC crossing times of every actuation set")
    _add_scenario_args(sa)
    sa.add_argument("--json", action="store_true", help="print JSON")
    sw = sub.add_parser(
        "sweep",
        help="MuJoCo runs over neighbourhood widths (resumable, parallel)",
        description="Runs already complete in --out are skipped; an interrupted sweep is "
        "resumed by the same command. --force redoes every run.",
    )
    sw.add_argument("sweep", nargs="?", help="sweep TOML (default: F0* 20-100 N + 2.64-3.44 s)")
    sw.add_argument(
        "--set", action="append", metavar="SECTION.KEY=VALUE",
        help="override one key of the base scenario (repeatable)",
    )
    sw.add_argument("--out", required=True, help="sweep folder")
    _add_exec_args(sw)
    sw.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler, e.g. tcp://host:8786")
    sw.add_argument("--no-record", action="store_true", help="no rerun recordings")
    sw.add_argument("--no-figures", action="store_true", help="no PNG figures")
    rp = sub.add_parser("reproduce", help="the paper's numbers beside the testbed's")
    rp.add_argument("--out", required=True, help="output folder")
    _add_exec_args(rp)
    from experiments.output.record import add_view_parser

    add_view_parser(sub)
    from experiments.commands.bench import add_bench_parser

    add_bench_parser(sub)
    from experiments.commands.compare import add_compare_parser

    add_compare_parser(sub)
    return p


def _add_exec_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", type=int, help="processes (default: one per core)")
    p.add_argument("--force", action="store_true", help="redo runs that are complete")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    np.seterr(all="ignore")
    try:
        return COMMANDS[args.command](args)
    except TestbedError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # e.g. an output folder that cannot be written
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
