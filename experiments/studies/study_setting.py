"""A cheaper integration setting for large studies, against the accurate default on the same
runs (issue 17.5; docs/performance.md#a-setting-for-large-studies).

    python -m experiments.studies.study_setting [--reference out/robustness] [--out DIR]
        [--timestep 0.001] [--workers N]

Runs the default robustness study (`asc-testbed robustness`: 6 methods x the model and 4
plants at ±10 % m1, m2, m3, I3 x continuous and 1 kHz control, 60 runs) with
``sim.timestep`` = --timestep (RK4, the weld's solref follows it: 2 timesteps), and compares
every run with the same run at the default 0.25 ms (the folder of a finished default study,
--reference; run it first with ``asc-testbed robustness --out out/robustness --no-record``):
the verdict (completed, every ASC crossing covered or not), energy, peak |τ|, peak |P - P*|
and the weld violation; and the wall time of both studies.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

from experiments.commands.robustness import load_robustness, run_robustness

__all__ = ["main"]


def _verdict(s: dict) -> tuple:
    return (bool(s.get("completed")),
            tuple(bool(c["covered"]) for c in s.get("asc_crossings") or []))  # fmt: skip


def _rel(a, b) -> float | None:
    if a is None or b is None:
        return None
    return abs(a - b) / max(abs(b), 1e-12)


def _peak(s: dict) -> float | None:
    v = [x for x in (s.get("max_abs_torque_Nm") or {}).values() if x is not None]
    return max(v) if v else None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", type=Path, default=Path("out/robustness"))
    ap.add_argument("--out", type=Path, default=Path("out/study_setting"))
    ap.add_argument("--timestep", type=float, default=0.001)
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args(argv)
    ref_rows = {r["name"]: r for r in csv.DictReader((args.reference / "runs.csv").open())}
    study = load_robustness(None, [f"sim.timestep={args.timestep!r}",
                                   f"sim.solref=[{2 * args.timestep!r}, 1.0]"])  # fmt: skip
    res = run_robustness(study, args.out, workers=args.workers, record=False, figures=False)
    rows, same = [], 0
    for spec in study.runs:
        a = json.loads((args.out / "runs" / spec.name / "summary.json").read_text())
        b = json.loads((args.reference / "runs" / spec.name / "summary.json").read_text())
        ok = _verdict(a) == _verdict(b)
        same += ok
        rows.append({"name": spec.name, "method": spec.method, "same_verdict": ok,
                     "completed": a.get("completed"), "completed_ref": b.get("completed"),
                     "energy_rel": _rel(a.get("energy_J"), b.get("energy_J")),
                     "peak_torque_rel": _rel(_peak(a), _peak(b)),
                     "peak_dev_abs_mm": None if a.get("max_path_deviation_m") is None
                     or b.get("max_path_deviation_m") is None
                     else 1e3 * abs(a["max_path_deviation_m"] - b["max_path_deviation_m"]),
                     "weld_m": a.get("max_weld_violation_m"),
                     "weld_ref_m": b.get("max_weld_violation_m")})  # fmt: skip
        assert ref_rows.get(spec.name) is not None, f"{spec.name} not in the reference study"
    with (args.out / "study_setting.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    print(f"timestep {args.timestep * 1e3:g} ms against 0.25 ms: {same}/{len(rows)} verdicts "
          f"agree; wall {res.wall_s:.1f} s")  # fmt: skip
    print("| method | runs | same verdict | max energy rel | max peak τ rel | max Δ peak dev mm "
          "| max weld m (0.25 ms) |")
    print("|---|---|---|---|---|---|---|")
    for m in dict.fromkeys(r["method"] for r in rows):
        rs = [r for r in rows if r["method"] == m]
        both = [r for r in rs if r["completed"] and r["completed_ref"]]

        def mx(k, rs=both):
            v = [r[k] for r in rs if r[k] is not None]
            return f"{max(v):.2g}" if v else "–"

        print(f"| {m} | {len(rs)} | {sum(r['same_verdict'] for r in rs)}/{len(rs)} | "
              f"{mx('energy_rel')} | {mx('peak_torque_rel')} | {mx('peak_dev_abs_mm')} | "
              f"{mx('weld_m')} ({mx('weld_ref_m')}) |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
