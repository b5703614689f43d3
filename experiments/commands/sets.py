"""``asc-testbed sets``: which three joints to motorise for a motion, set by set, in MuJoCo.

    asc-testbed sets [SCENARIO.toml] [--set ...] --out DIR [--methods paper] [--sets A,B]
                     [--redundant] [--workers N] [--scheduler ADDR] [--force] [--no-record]
                     [--no-figures] [--quiet]

For the scenario's planned motion and every non-redundant set (or the ``--sets`` given; with
``--redundant`` also the 22 sets of 4-6 joints) it finds

* the set's ASC crossings on the plan (controller.planner.planned_asc_times);
* the minimum along the plan of its conditioning c_S = σ_min / σ_max of the scaled 9x9 matrix
  (controller/conditioning.py; 0 at an ASC), and when it occurs;
* a MuJoCo run of each ``--methods`` entry on the set: ``paper`` (the bounded internal force
  of controller/internal_force.py) where the set crosses an ASC, ``none`` where it does not
  (the two are the same law there); ``none`` and ``switch`` as asked; a redundant set runs
  ``redundant``.

Writes ``DIR/runs/<set>__<method>/`` (a run folder each, as a sweep's), ``DIR/sets.csv``
(:data:`COLUMNS`, ranked), prints the table ranked by completed, then ``--rank-by`` (peak
torque, energy or path deviation), and draws ``DIR/sets.png`` (c_S along the motion per
set with its crossings; the peak torques). The runs are on the study engine
(experiments/commands/study.py): parallel, resumable, Dask.
Exit status 0 when the table is written (a failed run is a result), 2 for bad input.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from itertools import combinations
from pathlib import Path
from typing import Any

import numpy as np

from controller.actuation import NONREDUNDANT_SETS, ActuationSet
from controller.errors import ActuationError, ScenarioError
from controller.params import JOINTS, Scenario
from controller.scenario import load_scenario, scenario_to_toml
from experiments.commands.sweep_spec import RunSpec

__all__ = ["COLUMNS", "SET_METHODS", "REDUNDANT_SETS", "survey", "plan_runs", "run_sets",
           "format_table", "add_sets_parser", "cmd_sets"]  # fmt: skip

COLUMNS = ("set", "asc_times_s", "min_conditioning", "min_conditioning_t_s", "method",
           "completed", "energy_J", "max_abs_torque_Nm", "max_path_deviation_m",
           "max_abs_F0_N", "error", "name")  # fmt: skip
"""Columns of sets.csv: asc_times_s space-separated (s); min_conditioning of c_S
(dimensionless) at min_conditioning_t_s; max_abs_torque_Nm over the set's joints (N m);
max_abs_F0_N the internal force of the set (F0 for L1-L2-R1, controller/internal_force.py;
for a redundant set F0 along link 2R)."""

SET_METHODS = ("paper", "none", "switch")
"""--methods for the 3-joint sets (a redundant set always runs "redundant")."""

REDUNDANT_SETS = tuple(ActuationSet(c) for n in (4, 5, 6) for c in combinations(JOINTS, n))
"""The 22 sets of 4-6 joints, in lexicographic order of L1..R3."""


def survey(scenario: Scenario, sets: tuple[ActuationSet, ...], dt: float = 0.005):
    """Per set on the planned motion: {"asc_times_s", "min_conditioning", "min_conditioning_t_s"}
    (crossings refined by bisection; c_S on a grid of dt, s)."""
    from controller.conditioning import inverse_condition
    from controller.planner import planned_asc_times
    from controller.trajectory import PlannedMotion

    plan = PlannedMotion(scenario.system, scenario.trajectory)
    t = plan.times(dt)
    q = plan.joints(t)[0]
    three = tuple(S for S in sets if not S.redundant)
    times = planned_asc_times(scenario, three) if three else {}
    out = {}
    for S in sets:
        c = inverse_condition(scenario.system, S, q)
        i = int(np.argmin(c))
        out[S.name] = {"asc_times_s": times.get(S.name, []), "min_conditioning": float(c[i]),
                       "min_conditioning_t_s": float(t[i]), "c": c, "t": t}  # fmt: skip
    return out


def _parse_sets(spec: str | None, redundant: bool) -> tuple[ActuationSet, ...]:
    if spec is None:
        sets = list(NONREDUNDANT_SETS) + (list(REDUNDANT_SETS) if redundant else [])
        return tuple(sets)
    out = []
    for item in [s for s in spec.split(",") if s.strip()]:
        try:
            out.append(ActuationSet.parse(item.strip()))
        except ActuationError as exc:
            raise ScenarioError(f"--sets {item.strip()!r}: {exc}") from None
    if not out:
        raise ScenarioError("--sets: give at least one set, e.g. L1-L2-R1,L1-R1-R2")
    return tuple(dict.fromkeys(out))


def _act(S: ActuationSet) -> str:
    return "control.actuated=[" + ",".join(f'"{j}"' for j in S.joints) + "]"


def check_methods(methods: tuple[str, ...]) -> None:
    """ScenarioError unless methods is a non-empty selection of SET_METHODS."""
    bad = [m for m in methods if m not in SET_METHODS]
    if bad or not methods:
        raise ScenarioError(f"--methods: unknown {', '.join(bad) or '(none given)'}; the sets "
                            f"run {', '.join(SET_METHODS)}")  # fmt: skip


def plan_runs(base: Scenario, sets: tuple[ActuationSet, ...], methods: tuple[str, ...],
              info: dict) -> list[RunSpec]:  # fmt: skip
    """The runs: (set, method) pairs, with "paper" as "none" where the set has no crossing."""
    check_methods(methods)
    text = scenario_to_toml(base)
    runs, seen = [], set()
    for S in sets:
        if S.redundant:
            todo = ["redundant"]
        else:
            crosses = bool(info[S.name]["asc_times_s"])
            todo = [("none" if m == "paper" and not crosses else m) for m in methods]
        for m in dict.fromkeys(todo):
            name = f"{S.name}__{m}"
            if name in seen:
                continue
            seen.add(name)
            sets_ = [_act(S), f'control.method="{m}"']
            if m == "switch":
                sets_.append('control.switch_sets="all"')
            scn = load_scenario(text, f"sets: {name}", sets_)
            runs.append(RunSpec(name, tuple(sets_), {"set": S.name, "method": m}, scn))
    return runs


RANK_BY = {"torque": "max_abs_torque_Nm", "energy": "energy_J",
           "deviation": "max_path_deviation_m"}
"""--rank-by: the summary key of each ranking (completed runs first, then this key, then the
set's name)."""


def _rank_key(r: dict, by: str = "torque") -> tuple:
    v = r[RANK_BY[by]]
    return (not r["completed"], v if v is not None else np.inf, r["set"])


def run_sets(base: Scenario, out: Path, *, sets: tuple[ActuationSet, ...] = NONREDUNDANT_SETS,
             methods: tuple[str, ...] = ("paper",), workers: int | None = None,
             scheduler: str | None = None, force: bool = False, record: bool = True,
             figures: bool = True, progress: bool = True,
             rank_by: str = "torque") -> dict[str, Any]:  # fmt: skip
    """Survey and run; write sets.csv (ranked by rank_by: "torque", "energy" or
    "deviation", completed runs first) and sets.png. Returns {"rows", "ran", "wall_s",
    "figure", "info"}."""
    from experiments.commands.study import execute, study_folder
    from experiments.output.folders import write_rows_csv

    info = survey(base, sets)
    specs = plan_runs(base, sets, methods, info)
    out = Path(out)
    root = out / "runs"
    with study_folder(out, root, specs):
        ex = execute(specs, root, workers=workers, scheduler=scheduler, force=force,
                     record=record, progress=progress, desc="sets")  # fmt: skip
        rows = []
        for spec, res in zip(specs, ex.results, strict=True):
            s = res["summary"] or {}
            tau = [v for v in (s.get("max_abs_torque_Nm") or {}).values() if v is not None]
            i = info[spec.params["set"]]
            rows.append({
                "set": spec.params["set"], "asc_times_s": [round(t, 6) for t in i["asc_times_s"]],
                "min_conditioning": i["min_conditioning"],
                "min_conditioning_t_s": i["min_conditioning_t_s"],
                "method": spec.params["method"],
                "completed": bool(s.get("completed")) and res["error"] is None,
                "energy_J": s.get("energy_J"), "max_abs_torque_Nm": max(tau) if tau else None,
                "max_path_deviation_m": s.get("max_path_deviation_m"),
                "max_abs_F0_N": s.get("max_abs_F0_N"),
                "error": res["error"] or s.get("error"), "name": spec.name,
            })  # fmt: skip
        rows.sort(key=lambda r: _rank_key(r, rank_by))
        write_rows_csv(out / "sets.csv", rows, list(COLUMNS))
        fig = _figure(rows, info, base, out / "sets.png") if figures else None
    return {"rows": rows, "ran": ex.ran, "wall_s": ex.wall_s, "figure": fig, "info": info}


def _figure(rows: list[dict], info: dict, base: Scenario, path: Path) -> Path:
    """Left: log10 c_S along the motion per set (ranked), crossings as ticks, the run's stop
    as a cross; right: the peak |τ| of each run (log), green completed, red not."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    order = list(dict.fromkeys(r["set"] for r in rows))
    n = len(order)
    fig, (a, b) = plt.subplots(1, 2, figsize=(13, 0.32 * n + 2.2), dpi=120,
                               gridspec_kw={"width_ratios": [2.2, 1]})  # fmt: skip
    t = info[order[0]]["t"]
    img = np.array([np.log10(np.maximum(info[s]["c"], 1e-6)) for s in order])
    im = a.imshow(img, aspect="auto", cmap="viridis", vmin=-4, vmax=0, interpolation="nearest",
                  extent=(t[0], t[-1], n - 0.5, -0.5))  # fmt: skip
    for k, s in enumerate(order):
        for tc in info[s]["asc_times_s"]:
            a.plot([tc, tc], [k - 0.45, k + 0.45], color="white", lw=2.0)
        stop = [r for r in rows if r["set"] == s and not r["completed"]]
        for r in stop:
            tstop = _stop_time(r["error"])
            if tstop is not None:
                a.plot(tstop, k, "x", color="red", ms=8, mew=2)
    a.set_yticks(range(n), order, fontsize=8)
    a.set(xlabel="t (s)", title="conditioning c_S along the planned motion (white: ASC "
          "crossings, red x: where the run stopped)")  # fmt: skip
    a.title.set_fontsize(9)
    fig.colorbar(im, ax=a, label="log10 c_S", pad=0.01)
    for k, s in enumerate(order):
        rs = [r for r in rows if r["set"] == s]
        for j, r in enumerate(rs):
            y = k + (j - 0.5 * (len(rs) - 1)) * 0.3
            v = r["max_abs_torque_Nm"]
            if v is None:
                continue
            b.barh(y, v, height=0.28 if len(rs) > 1 else 0.7,
                   color="tab:green" if r["completed"] else "tab:red")  # fmt: skip
            b.text(v * 1.1, y, f"{r['method']} {v:.3g}", va="center", fontsize=7)
    b.set_xscale("log")
    b.set_ylim(n - 0.5, -0.5)
    b.set_yticks(range(n), [""] * n)
    b.set(xlabel="peak |τ| N m (green: completed; red: stopped, peak so far)",
          title="MuJoCo run per set, ranked")  # fmt: skip
    b.title.set_fontsize(9)
    b.grid(True, axis="x", alpha=0.3)
    tr = base.trajectory
    fig.suptitle(f"actuation sets on the motion from {tr.start} at {tr.velocity} for "
                 f"{tr.duration:g} s", fontsize=9)  # fmt: skip
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _stop_time(error: str | None) -> float | None:
    import re

    m = re.search(r"stopped at t = ([0-9.]+) s", error or "")
    return float(m.group(1)) if m else None


def format_table(rows: list[dict]) -> str:
    """The ranked rows as an aligned text table."""
    head = ["rank", "set", "method", "ASC on plan (s)", "min c", "completed", "peak |τ| N m",
            "peak dev mm", "peak |f| N", "energy J"]  # fmt: skip

    def f(v, fmt, scale=1.0):
        return "-" if v is None else format(v * scale, fmt)

    body = [[str(i + 1), r["set"], r["method"],
             " ".join(f"{t:.3f}" for t in r["asc_times_s"]) or "-",
             f(r["min_conditioning"], ".2e"), "yes" if r["completed"] else "no",
             f(r["max_abs_torque_Nm"], ".3g"), f(r["max_path_deviation_m"], ".3g", 1e3),
             f(r["max_abs_F0_N"], ".3g"), f(r["energy_J"], ".3g")]
            for i, r in enumerate(rows)]  # fmt: skip
    w = [max(len(x[i]) for x in [head, *body]) for i in range(len(head))]
    return "\n".join("  ".join(c.rjust(w[i]) for i, c in enumerate(x)) for x in [head, *body])


def add_sets_parser(sub) -> None:
    """Register ``sets``."""
    from experiments.commands.common import add_exec_args, add_record_args, add_scenario_args

    p = sub.add_parser("sets", help="every actuation set on the motion: ASCs, conditioning, "
                       "a MuJoCo run each, ranked")  # fmt: skip
    add_scenario_args(p)
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--methods", default="paper",
                   help=f"comma-separated, of {', '.join(SET_METHODS)} (default: paper, which "
                   "is none where a set crosses no ASC)")  # fmt: skip
    p.add_argument("--sets", help="comma-separated sets, e.g. L1-L2-R1,L1-R1-R2 (default: all "
                   "20 of three joints)")  # fmt: skip
    p.add_argument("--redundant", action="store_true",
                   help="also the 22 sets of 4-6 joints (method redundant)")  # fmt: skip
    add_exec_args(p)
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler, e.g. tcp://host:8786")
    add_record_args(p)
    p.add_argument("--no-figures", action="store_true", help="no sets.png")
    p.add_argument("--rank-by", choices=tuple(RANK_BY), default="torque",
                   help="rank the completed runs by peak |τ| (default), energy or peak path "
                   "deviation")  # fmt: skip
    p.set_defaults(func=cmd_sets)


def cmd_sets(args: argparse.Namespace) -> int:
    """Run the survey; print the ranked table and where the files are."""
    from experiments.commands.common import check_workers, scenario_from_args
    from experiments.commands.study import check_scheduler
    from experiments.output.folders import check_out_dir

    check_workers(args)
    if args.scheduler is not None:
        check_scheduler(args.scheduler)
    base = scenario_from_args(args)
    sets = _parse_sets(args.sets, args.redundant)
    methods = tuple(m.strip() for m in args.methods.split(",") if m.strip())
    check_methods(methods)
    from experiments.commands.common import check_max_runs

    check_max_runs(len(sets) * len(methods), args.max_runs, "sets: the survey")
    # the base's own set and method are replaced per run; keep it valid for every set
    base = replace(base, control=replace(base.control, method="none"))
    check_out_dir(args.out)
    res = run_sets(base, Path(args.out), sets=sets, methods=methods, workers=args.workers,
                   scheduler=args.scheduler, force=args.force, record=not args.no_record,
                   figures=not args.no_figures, progress=not args.quiet,
                   rank_by=args.rank_by)  # fmt: skip
    print(f"ranked by {args.rank_by} ({RANK_BY[args.rank_by]}), completed runs first")
    print(format_table(res["rows"]))
    out = Path(args.out)
    done = len(res["rows"]) - len(res["ran"])
    print(f"{out / 'sets.csv'}: {len(res['rows'])} runs ({len(res['ran'])} run now, {done} "
          f"complete already); wall {res['wall_s']:.1f} s")  # fmt: skip
    if res["figure"]:
        print(f"figure: {res['figure']}")
    return 0
