"""The three kinds of neighbourhood of the paper's method, ideal and perturbed
(docs/robustness.md, issue 14.3).

    python -m experiments.studies.windows [--out out/windows] [--workers N]

Windows: "threshold" (|F0| of eq. 57 on the plan above F0*), the explicit [2.64, 3.44] s of the
paper, and "state" (|s_S| of the measured state below epsilon, hysteresis to 1.1 epsilon).
Worlds: the ideal; the plant's object inertia I3 = 0.05 kg m² (6x the model's, the sag moves
the actual crossing to ~3.34 s); the plant's object mass +10 %; the law at 1 kHz on 2^16-count
encoders with difference velocities. Writes DIR/windows.csv and prints the table: completed,
when the method was active (the monitor's crossings, the samples' neighbourhood flag), the
actual crossing, energy and peaks.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np

from controller.params import Scenario
from controller.scenario import load_scenario, scenario_to_toml
from experiments.commands.study import execute, study_folder
from experiments.commands.sweep_spec import RunSpec

__all__ = ["WINDOWS", "WORLDS", "main"]

WINDOWS = {
    "threshold": ['control.window="threshold"'],
    "explicit 2.64-3.44": ["control.window=[2.64, 3.44]"],
    "state": ['control.window="state"'],
}
WORLDS = {
    "ideal": [],
    "plant I3 = 0.05": ["plant.I3=0.05"],
    "plant m3 +10 %": ["plant.m3=0.66"],
    "1 kHz, 2^16 counts, difference": [
        "control.rate_hz=1000", "sensors.encoder_counts=65536", 'sensors.velocity="difference"'
    ],
}


def _active(folder: Path) -> str:
    """The intervals where the samples' neighbourhood flag was on, s."""
    import pyarrow.csv as pacsv

    tab = pacsv.read_csv(folder / "timeseries.csv", convert_options=pacsv.ConvertOptions(
        include_columns=["t", "in_window"]))  # fmt: skip
    t, w = tab.column("t").to_numpy(), tab.column("in_window").to_numpy().astype(bool)
    k = np.flatnonzero(np.diff(np.r_[False, w, False].astype(int)))
    return "; ".join(f"{t[a]:.3f}-{t[min(b, len(t)) - 1]:.3f}" for a, b in zip(k[::2], k[1::2],
                     strict=True)) or "never"  # fmt: skip


def _mm(v: float | None) -> float | None:
    return None if v is None else 1e3 * v


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/windows"))
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args(argv)
    text = scenario_to_toml(Scenario())
    specs = []
    for wname, wsets in WINDOWS.items():
        for world, sets in WORLDS.items():
            slug = world.replace(" ", "_").replace("^", "").replace("%", "pc")
            name = f"{wname.split()[0]}__{slug}".replace(",", "").replace("=", "").replace("+", "p")
            scn = load_scenario(text, f"windows {name}", [*wsets, *sets])
            specs.append(RunSpec(name, tuple(wsets + sets), {"window": wname, "world": world}, scn))
    root = args.out / "runs"
    with study_folder(args.out, root):
        ex = execute(specs, root, workers=args.workers, record=False, desc="windows")
    rows = []
    for spec, res in zip(specs, ex.results, strict=True):
        s = res["summary"] or {}
        cross = "; ".join(f"{c['t_s']:.3f}{'' if c['covered'] else ' (uncovered)'}"
                          for c in s.get("asc_crossings", [])) or "none"  # fmt: skip
        tau = [v for v in (s.get("max_abs_torque_Nm") or {}).values() if v is not None]
        rows.append({
            **spec.params, "completed": bool(s.get("completed")),
            "active_s": _active(root / spec.name) if s else "",
            "crossings_s": cross, "energy_J": s.get("energy_J"),
            "max_abs_torque_Nm": max(tau) if tau else None,
            "max_abs_F0_N": s.get("max_abs_F0_N"),
            "max_path_deviation_m": s.get("max_path_deviation_m"),
            "error": res["error"] or s.get("error"),
        })  # fmt: skip
    with (args.out / "windows.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    print("| window | world | completed | active (s) | actual crossing (s) | energy J | "
          "peak \\|τ\\| N m | peak \\|F0\\| N | peak dev mm |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        def f(v, fmt=".3g"):
            return "–" if v is None else format(v, fmt)

        done = "yes" if r["completed"] else f"no: {(r['error'] or '')[:70]}"
        print(f"| {r['window']} | {r['world']} | {done} | {r['active_s']} | "
              f"{r['crossings_s']} | {f(r['energy_J'])} | {f(r['max_abs_torque_Nm'])} | "
              f"{f(r['max_abs_F0_N'])} | {f(_mm(r['max_path_deviation_m']))} |")
    print(json.dumps({"wall_s": round(ex.wall_s, 1)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
