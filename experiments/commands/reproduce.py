"""``asc-testbed reproduce``: the paper's reported numbers beside the testbed's.

The paper (section 8) reports: the L12-R1 ASC at t = 3.04 s; for F0* = 50 N the neighbourhood
2.84-3.24 s; energies of 15.579 J (that neighbourhood) and 13.296 J (the wider 2.64-3.44 s),
i.e. the wider neighbourhood needs less energy. The testbed runs both neighbourhoods in MuJoCo
(a two-run sweep, so the runs have folders, recordings and the sweep's figures) on the embedded
paper scenario, and, if the calibration experiment (experiments/calibrate.py) found a
physically reasonable set of the paper's unstated parameters, on that calibrated scenario too.

Each value is compared with the paper's at the paper's printed precision; a disagreement is a
finding of the testbed, not a failure of the command (exit 0 when the runs complete).
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

from controller.actuation import ActuationSet
from controller.law import threshold_windows
from controller.planner import planned_asc_times
from experiments.commands.sweep import format_table, run_sweep
from experiments.commands.sweep_spec import PAPER_WINDOW, SweepSpec, build_sweep

__all__ = [
    "PAPER", "CALIBRATED", "reproduce", "paper_table", "add_reproduce_parser", "cmd_reproduce",
]


@dataclass(frozen=True)
class PaperValues:
    """The numbers the paper reports (section 8)."""

    t_asc_s: float = 3.04
    window_s: tuple[float, float] = (2.84, 3.24)
    F0_max_N: float = 50.0
    wide_window_s: tuple[float, float] = PAPER_WINDOW
    energy_J: float = 15.579
    energy_wide_J: float = 13.296


PAPER = PaperValues()


def _spec(sets: list[str], label: str) -> SweepSpec:
    return build_sweep(
        None, "<paper scenario>", sets, [PAPER.F0_max_N], [list(PAPER.wide_window_s)], {},
        f"<reproduce: {label}>",
    )


_ENERGY_KEYS = {"abs_work": "energy_J", "abs_net_power": "energy_abs_net_power_J"}
"""Energy definitions of experiments/calibrate.py → summary keys."""


CALIBRATED: dict | None = {
    "overrides": ["system.b1=0.15625", "control.kp=100", "control.kd=20"],
    "energy_definition": "abs_net_power",
    "energy_function": "controller.energy.mechanical_energy_variation",
    "narrow_window": "threshold",
    "wide_window": [2.64, 3.44],
    "measured_J": {
        "planner_1ms": [15.683, 13.257],
        "mujoco": [15.677, 13.258],
        "paper": [15.579, 13.296],
    },
    "evidence": (
        "Full search (117 candidates x 3 schemes x 17 definitions, 8 min): with energy = "
        "∫|Σ τ_i ω_i| dt (the total variation of K + U), the explicit wider window "
        "[2.64, 3.44] s at F0* = 50 N, kp = 100 1/s², kd = 20 1/s (critical damping), "
        "b1 = 0.625 a1, b2 = a2/2 and the embedded start pose, the planner gives 15.681 J / "
        "13.255 J (+0.7 % / -0.3 %), MuJoCo 15.677 J / 13.258 J. This definition shows the "
        "paper's trend in all 60 completed explicit-window candidates (median ratio wide/narrow "
        "0.872, paper 0.853); the actuator energy ∫Σ|τ_i ω_i| dt never comes within 10 % "
        "(35.9-72.0 J) and the wider window costs more in 65 % of the candidates. The "
        "definition was chosen after the fact among 13 in joules; b1 is fitted (b1 = a1/2 "
        "gives -11.8 % / -10.9 %). The sag of P is 250 mm / 265 mm either way."
    ),
}
"""The calibrated choice of experiments/studies/calibrate.py (docs/energy.md): ``overrides``
for ``--set`` (the narrow run; the wide run adds ``control.window=[2.64,3.44]``), the energy
definition (a column of calibration.csv and the function that computes it), how the two
neighbourhoods are defined, the measured energies (narrow, wide) and the evidence."""

def _calibrated() -> tuple[list[str], str] | None:
    """(overrides, energy definition) of the calibration, or None when it found none."""
    if not CALIBRATED:
        return None
    return list(CALIBRATED["overrides"]), str(CALIBRATED.get("energy_definition", "abs_power"))


def paper_table(
    spec: SweepSpec, rows: list[dict], label: str, energy_key: str = "energy_J"
) -> list[dict[str, str]]:
    """Rows (quantity, paper, testbed, agreement) for one scenario's two runs.

    Both energy definitions are shown for every scenario; energy_key is the one the scenario
    was calibrated for (shown first)."""
    base = spec.base
    S = ActuationSet(tuple(base.control.actuated))
    t_asc = planned_asc_times(base, (S,))[S.name]
    wins = threshold_windows(base)
    by = {r["neighbourhood"]: r for r in rows}
    narrow, wide = by.get("threshold"), by.get("explicit")

    def rel(a: float | None, b: float) -> str:
        return "-" if a is None else f"{100 * (a - b) / b:+.1f} %"

    out = []
    ta = t_asc[0] if t_asc else None
    out.append(
        {
            "quantity": "ASC time, s",
            "paper": f"{PAPER.t_asc_s:.2f}",
            "testbed": "-" if ta is None else f"{ta:.4f}",
            "agreement": "-" if ta is None else
            ("yes (to the paper's 0.01 s)" if abs(ta - PAPER.t_asc_s) <= 0.005 else "no"),
        }
    )
    w = wins[0] if wins else None
    ok = w is not None and all(abs(a - b) <= 0.005 for a, b in zip(w, PAPER.window_s, strict=True))
    out.append(
        {
            "quantity": f"neighbourhood for F0* = {PAPER.F0_max_N:g} N, s",
            "paper": f"{PAPER.window_s[0]:.2f}-{PAPER.window_s[1]:.2f}",
            "testbed": "-" if w is None else f"{w[0]:.4f}-{w[1]:.4f}",
            "agreement": "yes (to 0.01 s)" if ok else "no",
        }
    )
    defs = [("energy_J", "∫Σ|τω|dt (actuator energy)")]
    defs.append(("energy_abs_net_power_J", "∫|Στω|dt (variation of K+U)"))
    if energy_key == "energy_abs_net_power_J":
        defs.reverse()  # the calibrated definition first
    for key, what in defs:
        e1 = narrow[key] if narrow and narrow["completed"] else None
        e2 = wide[key] if wide and wide["completed"] else None
        mark = " (calibrated definition)" if key == energy_key and label == "calibrated" else ""
        for name, e, ref in (
            (f"energy {what}, F0* = {PAPER.F0_max_N:g} N neighbourhood, J{mark}", e1,
             PAPER.energy_J),
            (f"energy {what}, {PAPER.wide_window_s[0]:g}-{PAPER.wide_window_s[1]:g} s, J{mark}",
             e2, PAPER.energy_wide_J),
        ):
            good = e is not None and abs(e - ref) <= 0.10 * ref
            out.append(
                {
                    "quantity": name,
                    "paper": f"{ref:.3f}",
                    "testbed": "-" if e is None else f"{e:.3f}",
                    "agreement": f"{'yes' if good else 'no'} ({rel(e, ref)}; 10 % asked)",
                }
            )
        paper_trend = (PAPER.energy_wide_J - PAPER.energy_J) / PAPER.energy_J
        trend = None if e1 is None or e2 is None else (e2 - e1) / e1
        out.append(
            {
                "quantity": f"trend of {what}: the wider neighbourhood needs",
                "paper": f"less ({100 * paper_trend:+.1f} %)",
                "testbed": "-" if trend is None else
                f"{'less' if trend < 0 else 'more'} ({100 * trend:+.1f} %)",
                "agreement": "-" if trend is None else ("yes" if trend < 0 else "no"),
            }
        )
    for r, lab in ((narrow, "F0* = 50 N"), (wide, "wider")):
        if r and r["max_path_deviation_m"] is not None:
            out.append(
                {
                    "quantity": f"peak path deviation of P, {lab}, mm",
                    "paper": "'small' (no number)",
                    "testbed": f"{1e3 * r['max_path_deviation_m']:.1f}",
                    "agreement": "-",
                }
            )
    for row in out:
        row["scenario"] = label
    return out


def _markdown(rows: list[dict[str, str]]) -> str:
    cols = ["scenario", "quantity", "paper", "testbed", "agreement"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(r[c] for c in cols) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def _write(path: Path, text: str) -> None:
    from experiments.output.atomic import atomic_write

    atomic_write(path, text.encode())


def reproduce(out: Path, workers: int | None = None, force: bool = False,
              progress: bool = True) -> int:
    """Run the paper's two neighbourhoods (default and calibrated scenario), print and write
    out/reproduce.md and out/reproduce.csv. Returns the exit status (1 if a run failed)."""
    out = Path(out)
    cases: list[tuple[str, list[str], str]] = [("paper defaults", [], "energy_J")]
    cal = _calibrated()
    if cal is not None:
        cases.append(("calibrated", cal[0], _ENERGY_KEYS.get(cal[1], "energy_J")))
    table: list[dict[str, str]] = []
    status = 0
    for label, sets, energy_key in cases:
        spec = _spec(sets, label)
        folder = out / label.replace(" ", "_")
        res = run_sweep(spec, folder, workers=workers, force=force, progress=progress)
        print(f"{label}: {folder}")
        print(format_table(res.rows))
        status |= 0 if res.all_completed else 1
        table += paper_table(spec, res.rows, label, energy_key)
    if cal is None:
        table.append(
            {
                "scenario": "calibrated",
                "quantity": "calibration of the unstated parameters",
                "paper": "15.579 J, 13.296 J",
                "testbed": "no physically reasonable choice found",
                "agreement": "see README, 'Energy calibration'",
            }
        )
    md = _markdown(table)
    _write(out / "reproduce.md", md)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=["scenario", "quantity", "paper", "testbed", "agreement"],
                       lineterminator="\n")
    w.writeheader()
    w.writerows(table)
    _write(out / "reproduce.csv", buf.getvalue())
    print()
    print(md)
    print(f"table: {out / 'reproduce.md'} and {out / 'reproduce.csv'}")
    print(f"recordings: {out}/*/*/recording.rrd (open with: asc-testbed view {out})")
    print(f"figures: {out}/*/figures/*.png")
    return status


def add_reproduce_parser(sub) -> None:
    """Register ``reproduce``."""
    from experiments.commands.common import add_exec_args

    rp = sub.add_parser("reproduce", help="the paper's numbers beside the testbed's")
    rp.add_argument("--out", required=True, help="output folder")
    add_exec_args(rp, max_runs=False)
    rp.set_defaults(func=cmd_reproduce)


def cmd_reproduce(args) -> int:
    """The paper's table beside the testbed's (MuJoCo runs of the two neighbourhoods)."""
    from experiments.commands.common import check_workers
    from experiments.output.folders import check_out_dir

    check_workers(args)
    check_out_dir(args.out)
    return reproduce(
        Path(args.out), workers=args.workers, force=args.force, progress=not args.quiet
    )
