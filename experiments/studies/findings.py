"""Every ASC method on the paper scenario beyond the ideal (docs/robustness.md, issue 14.5).

    python -m experiments.studies.findings [--out out/findings] [--workers N] [--samples 20]

Conditions, each for every method of ``asc-testbed compare`` (paper, none, redundant, switch,
consistent):

* (a) ideal: continuous law, the plant is the model, exact sensors, unlimited motors;
* (b) the law at 1 kHz, and at 250 Hz (zero-order hold);
* (c) 1 kHz with encoders of 2^16 counts per revolution and difference velocities;
* (d) ±10 % masses (m1, m2, m3 of the plant uniform in ±10 %; the same 20 plants for every
  method; the law keeps the model's);
* (e) a torque limit just under the method's own ideal peak (0.95 of its largest |τ|).

Phase 1 runs (a) to learn each method's peak; phase 2 everything else, on the study engine
(resumable: a second start skips what is complete). Writes ``DIR/findings.csv`` (one row per
run: method, condition, sample, completed, error, energy, peak torque, peak deviation,
saturation) and ``DIR/findings.md`` (the table of docs/robustness.md: per method and
condition the runs completed, and the medians over the completed runs).
"""

from __future__ import annotations

import argparse
import csv
import statistics
from pathlib import Path

from controller.params import Scenario
from controller.scenario import load_scenario, scenario_to_toml
from experiments.commands.compare import METHODS, method_overrides
from experiments.commands.robustness import draw_plants
from experiments.commands.study import execute, study_folder
from experiments.commands.sweep_spec import RunSpec

__all__ = ["CONDITIONS", "main"]

CONDITIONS = {
    "a ideal": [],
    "b 1 kHz": ["control.rate_hz=1000"],
    "b 250 Hz": ["control.rate_hz=250"],
    "c 1 kHz, 2^16 counts, difference": [
        "control.rate_hz=1000", "sensors.encoder_counts=65536", 'sensors.velocity="difference"'
    ],
}
"""The conditions without random plants or per-method limits ((d) and (e) are built)."""


def _specs(base: Scenario, methods, conds: dict[str, list[str]], samples: int, seed: int,
           peaks: dict[str, float] | None) -> list[RunSpec]:  # fmt: skip
    text = scenario_to_toml(base)
    by_method, _ = method_overrides(base, methods)
    out = []
    for m, msets in by_method.items():
        cases: list[tuple[str, int, list[str]]] = [(c, 0, s) for c, s in conds.items()]
        if peaks is not None:
            for s, plant in enumerate(draw_plants(base.system, ["m1", "m2", "m3"], 0.1,
                                                  samples, seed)):  # fmt: skip
                cases.append(("d ±10 % masses", s, [f"plant.{k}={v!r}" for k, v in plant.items()]))
            if peaks.get(m):
                cases.append(("e limit 0.95 peak", 0, [f"plant.torque_limit={0.95 * peaks[m]!r}"]))
        for cond, s, sets in cases:
            name = f"{m}__{cond.split()[0]}{cond.split()[1] if cond[0] == 'b' else ''}__s{s}"
            name = name.replace(" ", "")
            scn = load_scenario(text, f"findings {name}", [*msets, *sets])
            out.append(RunSpec(name, tuple(msets + sets), {"method": m, "condition": cond,
                                                            "sample": s}, scn))  # fmt: skip
    return out


def _row(spec: RunSpec, res: dict) -> dict:
    s = res["summary"] or {}
    tau = [v for v in (s.get("max_abs_torque_Nm") or {}).values() if v is not None]
    sat = [v for v in (s.get("saturated_fraction") or {}).values() if v is not None]
    return {**spec.params, "name": spec.name,
            "completed": bool(s.get("completed")) and res["error"] is None,
            "error": res["error"] or s.get("error"), "energy_J": s.get("energy_J"),
            "max_abs_torque_Nm": max(tau) if tau else None,
            "max_path_deviation_m": s.get("max_path_deviation_m"),
            "saturated_fraction": max(sat) if sat else None}  # fmt: skip


def _table(rows: list[dict], methods) -> str:
    conds = list(dict.fromkeys(r["condition"] for r in rows))

    def med(rs, k, scale=1.0, fmt=".3g"):
        v = [float(r[k]) * scale for r in rs if r["completed"] and r[k] is not None]
        return format(statistics.median(v), fmt) if v else "–"

    lines = ["| method | condition | completed | energy J | peak \\|τ\\| N m | peak dev mm | "
             "saturated | first failure |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for m in methods:
        for c in conds:
            rs = [r for r in rows if r["method"] == m and r["condition"] == c]
            if not rs:
                continue
            ok = sum(r["completed"] for r in rs)
            fail = next((r["error"] for r in rs if not r["completed"]), None)
            fail = (fail[:110] + "…") if fail and len(fail) > 110 else (fail or "")
            lines.append(f"| {m} | {c} | {ok}/{len(rs)} | {med(rs, 'energy_J')} | "
                         f"{med(rs, 'max_abs_torque_Nm')} | "
                         f"{med(rs, 'max_path_deviation_m', 1e3)} | "
                         f"{med(rs, 'saturated_fraction', 100, '.2g')} % | {fail} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/findings"))
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--samples", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--methods", default=",".join(METHODS))
    args = ap.parse_args(argv)
    base = Scenario()
    methods = tuple(m for m in args.methods.split(",") if m)
    with study_folder(args.out, args.out / "runs"):
        first = _specs(base, methods, {"a ideal": []}, args.samples, args.seed, None)
        ex1 = execute(first, args.out / "runs", workers=args.workers, record=False,
                      desc="ideal")  # fmt: skip
        peaks = {}
        for spec, res in zip(first, ex1.results, strict=True):
            tau = [v for v in ((res["summary"] or {}).get("max_abs_torque_Nm") or {}).values()
                   if v is not None]  # fmt: skip
            if res["summary"] and res["summary"]["completed"] and tau:
                peaks[spec.params["method"]] = max(tau)
        rest = [s for s in _specs(base, methods, CONDITIONS, args.samples, args.seed, peaks)
                if s.params["condition"] != "a ideal"]  # fmt: skip
        ex2 = execute(rest, args.out / "runs", workers=args.workers, record=False,
                      desc="conditions")  # fmt: skip
    specs = first + rest
    rows = [_row(s, r) for s, r in zip(specs, ex1.results + ex2.results, strict=True)]
    cols = ["method", "condition", "sample", "name", "completed", "error", "energy_J",
            "max_abs_torque_Nm", "max_path_deviation_m", "saturated_fraction"]  # fmt: skip
    with (args.out / "findings.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    table = _table(rows, methods)
    (args.out / "findings.md").write_text(table)
    print(table)
    print(f"peaks of the ideal runs (N m): {peaks}; wall {ex1.wall_s + ex2.wall_s:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
