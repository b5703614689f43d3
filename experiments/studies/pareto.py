"""Peak torque against path deviation: method "optimal" beside "consistent" and "paper"
(docs/methods.md, issue 16.1).

    python -m experiments.studies.pareto [--out out/pareto] [--workers N]
        [--figure docs/figures/pareto.png]

Every point is a MuJoCo run of the paper scenario (whole motion, ideal world), its peak |τ|
over every law call and its peak |P - P*| over every step:

* "optimal": the allowed deviation d = ``control.optimal_deviation`` in DEVIATIONS, the
  orientation bound scaled with it (``optimal_orientation_deviation`` = 2.5 rad/m x d, the
  default 0.05 rad at 20 mm); it minimises ∫ τᵀτ dt, not the peak;
* "consistent": ``control.consistent_deviation`` = d (the planned peak deviation);
* "paper": ``control.F0_max`` in F0_MAX (its deviation is what eq. 56 makes of the bound).

Also the planned passage of each "optimal" point (solve time, IPOPT iterations, objective,
planned peak torque). Writes DIR/pareto.csv, DIR/pareto.png (and --figure) and prints the table.
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil
from pathlib import Path

from controller.params import Scenario
from controller.scenario import load_scenario, scenario_to_toml
from experiments.commands.study import execute, study_folder
from experiments.commands.sweep_spec import RunSpec

__all__ = ["DEVIATIONS", "F0_MAX", "main"]

DEVIATIONS = (0.005, 0.0075, 0.01, 0.015, 0.02, 0.03, 0.04)
"""Allowed (planned) path deviations of "optimal" and "consistent", m."""
F0_MAX = (10.0, 20.0, 30.0, 50.0, 100.0, 200.0)
"""Bounds F0* of "paper", N."""
ORIENTATION_PER_M = 2.5
"""optimal_orientation_deviation / optimal_deviation, rad/m."""


def _specs(text: str) -> list[RunSpec]:
    out = []
    for d in DEVIATIONS:
        o = ['control.method="optimal"', f"control.optimal_deviation={d!r}",
             f"control.optimal_orientation_deviation={ORIENTATION_PER_M * d!r}"]  # fmt: skip
        c = ['control.method="consistent"', f"control.consistent_deviation={d!r}"]
        for m, sets in (("optimal", o), ("consistent", c)):
            name = f"{m}__d{d * 1e3:g}mm".replace(".", "p")
            out.append(RunSpec(name, tuple(sets), {"method": m, "setting": d},
                               load_scenario(text, f"pareto {name}", sets)))  # fmt: skip
    for f in F0_MAX:
        sets = ['control.method="paper"', f"control.F0_max={f!r}"]
        name = f"paper__F{f:g}N"
        out.append(RunSpec(name, tuple(sets), {"method": "paper", "setting": f},
                           load_scenario(text, f"pareto {name}", sets)))  # fmt: skip
    return out


def _figure(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from experiments.output.compare_figure import COLOURS

    fig, ax = plt.subplots(figsize=(7.5, 4.8), constrained_layout=True)
    for m, label in (("optimal", "optimal (min ∫τᵀτ dt), d = 5-40 mm"),
                     ("consistent", "consistent, d = 5-40 mm"),
                     ("paper", "paper, F0* = 10-200 N")):  # fmt: skip
        rs = sorted((r for r in rows if r["method"] == m and r["completed"]),
                    key=lambda r: r["max_path_deviation_m"])  # fmt: skip
        if rs:
            ax.plot([r["max_path_deviation_m"] * 1e3 for r in rs],
                    [r["max_abs_torque_Nm"] for r in rs], "o-", color=COLOURS[m], label=label)
    ax.set_yscale("log")
    ax.set_xlabel("peak path deviation |P − P*| in MuJoCo (mm)")
    ax.set_ylabel("peak |τ| over every law call (N m)")
    ax.set_title("Paper scenario, ideal world: torque against deviation at the ASC")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/pareto"))
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--figure", type=Path, default=None, help="also copy the figure here")
    args = ap.parse_args(argv)
    specs = _specs(scenario_to_toml(Scenario()))
    root = args.out / "runs"
    with study_folder(args.out, root):
        ex = execute(specs, root, workers=args.workers, record=False, desc="pareto")
    rows = []
    for spec, res in zip(specs, ex.results, strict=True):
        s = res["summary"] or {}
        tau = [v for v in (s.get("max_abs_torque_Nm") or {}).values() if v is not None]
        opt = (s.get("optimal_passages") or [{}])[0]
        rows.append({**spec.params, "completed": bool(s.get("completed")),
                     "max_abs_torque_Nm": max(tau) if tau else None,
                     "max_path_deviation_m": s.get("max_path_deviation_m"),
                     "max_abs_F0_N": s.get("max_abs_F0_N"), "energy_J": s.get("energy_J"),
                     "solve_s": opt.get("solve_s"), "iterations": opt.get("iterations"),
                     "objective_Nm2s": opt.get("objective_Nm2s"),
                     "planned_max_abs_torque_Nm": opt.get("planned_max_abs_torque_Nm"),
                     "error": res["error"] or s.get("error")})  # fmt: skip
    with (args.out / "pareto.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    _figure(rows, args.out / "pareto.png")
    if args.figure:
        shutil.copyfile(args.out / "pareto.png", args.figure)

    def f(v, fmt=".3g"):
        return "–" if v is None else format(v, fmt)

    print("| method | setting | completed | peak \\|τ\\| N m | peak dev mm | peak \\|F0\\| N | "
          "energy J | solve s | iterations | objective (N m)² s | planned peak \\|τ\\| N m |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        unit = "N" if r["method"] == "paper" else "mm"
        setting = r["setting"] if unit == "N" else r["setting"] * 1e3
        dev = None if r["max_path_deviation_m"] is None else r["max_path_deviation_m"] * 1e3
        print(f"| {r['method']} | {setting:g} {unit} | {'yes' if r['completed'] else 'no'} | "
              f"{f(r['max_abs_torque_Nm'])} | {f(dev)} | {f(r['max_abs_F0_N'])} | "
              f"{f(r['energy_J'])} | {f(r['solve_s'], '.2f')} | {f(r['iterations'], 'd')} | "
              f"{f(r['objective_Nm2s'])} | {f(r['planned_max_abs_torque_Nm'])} |")
    print(json.dumps({"wall_s": round(ex.wall_s, 1)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
