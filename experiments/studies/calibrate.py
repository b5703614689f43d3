"""Calibration of the paper's unstated choices against its energies 15.579 J and 13.296 J.

The paper (section 8) reports the "total energy consumption over the motion" for two ASC
neighbourhoods: 15.579 J for the F0* = 50 N neighbourhood 2.84-3.24 s and 13.296 J for the
wider 2.64-3.44 s one (less energy, larger deviation). It gives neither the PD gains, nor b1/b2,
nor the energy definition, nor how the wider neighbourhood was applied. This experiment
searches those choices with the analytic planner (``controller.planner.simulate``, RK4 at
``DT`` = 2 ms, 0.02 % from the 1 ms result in energy) and reports how close any gets.

Searched (physically reasonable ranges):

* PD gains kp in [1, 1000] 1/s² (10 log-spaced values), kd = 2 ζ √kp with damping ratio
  ζ in {0.5, 1, 2};
* b1/a1 and b2/a2 (point-mass positions on links 1 and 2) in {0.25, 0.375, 0.5, 0.625, 0.75};
  for each, the start pose (x_p0, y_p0) is refitted (θb0 fixed) so that the planned motion
  still has its ASC at 3.04 s and the F0* = 50 N neighbourhood at 2.84-3.24 s (the paper's
  data; F0 depends on b1, b2 of arm R), rounded to 0.1 mm;
* the start-pose family (θb0 in {-0.05, 0, 0.35} rad, all matching the paper's times,
  README "The paper scenario") and the left elbow σL = ±1 (neither changes F0, both
  change the torques of arm L);
* three neighbourhood schemes (narrow, wide):
  ``explicit``: F0* = 50 N threshold window / the explicit window [2.64, 3.44] s at F0* = 50 N;
  ``threshold``: F0* = 50 N / the F0*_w whose threshold window on the planned motion is
  nearest [2.64, 3.44] s (least squares on the two edges);
  ``eps_state``: the paper's |sin θ3R| < ε (eq. 58's condition) on the actual state, with ε
  = mean |sin θ3R*| of the planned motion at the window edges (2.84/3.24 s, 2.64/3.44 s);
* every energy definition of :mod:`experiments.studies.energy_definitions` (whole motion and
  neighbourhood only), plus the excess over the unmodified motion (planned torques of L12-R1
  outside the neighbourhood, where they are finite) and the range of K + U.

The search is staged (a full factorial would take hours): stage ``gains`` (b at the
midpoints, θb0 = 0, σL = +1), stage ``links`` (all b1/b2 with the two best gain pairs of
``gains`` and the default kp = 100, ζ = 1), stage ``pose`` (θb0 and σL with the same gains).
"Best" = smallest max(|rel. error narrow|, |rel. error wide|) over the schemes and the
definitions in joules, both runs completed.

    python -m experiments.studies.calibrate [--out DIR] [--quick]

writes ``DIR/calibration.csv`` (one row per candidate x scheme x energy definition) and
``DIR/closest.json``, and prints the closest combinations. ``--quick`` runs two gain pairs
only (about 15 s).
"""

from __future__ import annotations

import argparse
import csv
import functools
import itertools
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controller.errors import TestbedError
from controller.law import threshold_windows
from controller.params import PAPER_START, SystemParams
from controller.planner import simulate
from controller.result import RunResult
from controller.scenario import load_scenario
from experiments.studies.calibration_setup import (
    PAPER_NARROW_WINDOW,
    PAPER_WIDE_WINDOW,
    StateWindowLaw,
    eps_setup,
    fit_start,
    plan_reference,
    wide_threshold_F0,
)
from experiments.studies.energy_definitions import INTEGRANDS, definition_names, integrate, units_of
from experiments.studies.find_start_pose import features

__all__ = [
    "PAPER_ENERGY_J",
    "PAPER_NARROW_WINDOW",
    "PAPER_WIDE_WINDOW",
    "TOLERANCE",
    "Candidate",
    "StateWindowLaw",
    "fit_start",
    "wide_threshold_F0",
    "evaluate_candidate",
    "run_search",
    "COLUMNS",
    "CALIBRATED",
    "CLOSEST",
    "main",
]

PAPER_ENERGY_J = {"narrow": 15.579, "wide": 13.296}
"""The paper's energies (section 8): F0* = 50 N neighbourhood, wider neighbourhood, J."""
TOLERANCE = 0.10
"""Relative error allowed on each energy (issue 4)."""
DT = 0.002
"""Planner RK4 step of the search, s."""
SCHEMES = ("explicit", "threshold", "eps_state")

KP_FULL = tuple(float(f"{v:.3g}") for v in np.logspace(0.0, 3.0, 10))
ZETA_FULL = (0.5, 1.0, 2.0)
B_FRACS = (0.25, 0.375, 0.5, 0.625, 0.75)
THETA_B0 = (-0.05, 0.0, 0.35)
"""Start orientations of the family members in the README; between 0 and 0.35 rad no pose
within ±20 mm of the family's line is feasible (arm L's wrist comes within |a1 - a2| of its
base)."""
DEFAULT_GAINS = (100.0, 1.0)



@dataclass(frozen=True)
class Candidate:
    """One combination of the unstated choices (everything but the scheme and definition)."""

    kp: float
    """PD position gain, 1/s²."""
    zeta: float
    """Damping ratio; kd = 2 ζ √kp, 1/s."""
    b1_frac: float = 0.5
    """b1 / a1."""
    b2_frac: float = 0.5
    """b2 / a2."""
    theta_b0: float = 0.0
    """Start orientation of the object, rad (member of the start-pose family)."""
    sigma_L: int = 1
    """Left elbow sign."""

    @property
    def kd(self) -> float:
        return 2.0 * self.zeta * math.sqrt(self.kp)


def _system(c: Candidate) -> SystemParams:
    s = SystemParams()
    return SystemParams(b1=c.b1_frac * s.a1, b2=c.b2_frac * s.a2)


@dataclass
class _Setup:
    """Per (b1, b2, θb0, σL): start pose and the neighbourhood parameters derived from it."""

    overrides: list[str]
    start: tuple[float, float, float] | None
    t_asc: float = float("nan")
    F0_wide: float = float("nan")
    eps_narrow: float = float("nan")
    eps_wide: float = float("nan")
    eps_windows: tuple = ((), ())
    reference: dict | None = None
    times_match: bool = True
    note: str = ""


def _setup(c: Candidate, dt: float) -> _Setup:
    """The setup of c's system and start (independent of the gains; cached)."""
    return _setup_cached(c.b1_frac, c.b2_frac, c.theta_b0, c.sigma_L, dt)


@functools.lru_cache(maxsize=256)
def _setup_cached(b1_frac: float, b2_frac: float, theta_b0: float, sigma_L: int, dt: float):
    c = Candidate(0.0, 0.0, b1_frac, b2_frac, theta_b0, sigma_L)
    sys_ = _system(c)
    ov = [f"system.b1={sys_.b1:.6g}", f"system.b2={sys_.b2:.6g}"]
    ok, note = True, ""
    if (c.b2_frac, c.theta_b0) == (0.5, 0.0):
        # the embedded default (stage-A rows equal the README's runs); F0 and hence the
        # planned times do not depend on b1 (F2R and F3 involve link 2R and the object only)
        start = PAPER_START
    else:
        start, f, ok = fit_start(sys_, c.theta_b0)
        if f is None:
            return _Setup(ov, None, note="no start pose with one ASC and an F0* = 50 N window")
        if not ok:
            note = "closest start pose misses the paper's times: t_ASC, t0, t1 = " + ", ".join(
                f"{x:.4f}" for x in f
            )
        ov.append(f"trajectory.start=[{start[0]},{start[1]},{start[2]}]")
    ov.append(f"trajectory.elbows=[{c.sigma_L},1]")
    try:
        scn = load_scenario(None, "<calibration>", ov + [f"sim.plan_timestep={dt}"])
    except TestbedError as exc:
        return _Setup(ov, None, note=str(exc))
    s = _Setup(ov, start, times_match=ok, note=note)
    (narrow,) = threshold_windows(scn)
    s.t_asc = features(sys_, start, scn.trajectory.elbows, scn.trajectory, dt=0.0005)[0]
    s.F0_wide = wide_threshold_F0(scn, s.t_asc)
    s.eps_narrow, wn = eps_setup(scn, narrow, s.t_asc)
    s.eps_wide, ww = eps_setup(scn, PAPER_WIDE_WINDOW, s.t_asc)
    s.eps_windows = (wn, ww)
    s.reference = {}
    for name, wins in (("narrow", [narrow]), ("wide", [PAPER_WIDE_WINDOW])):
        s.reference[name] = plan_reference(scn, wins)
    return s


def _run(overrides: list[str], dt: float, eps=None) -> RunResult | str:
    try:
        scn = load_scenario(None, "<calibration>", overrides + [f"sim.plan_timestep={dt}"])
        law = None if eps is None else StateWindowLaw(scn, eps[0], eps[1])
        return simulate(scn, law)
    except TestbedError as exc:
        return str(exc)


def _energies(r: RunResult, ref) -> dict[str, float]:
    """Every candidate definition's value for one run (NaN if it did not complete)."""
    names = definition_names()
    if not r.completed:
        return dict.fromkeys(names, float("nan"))
    om = r.omega()
    out = {}
    for i in INTEGRANDS:
        out[i.name] = integrate(r.t, r.tau, om, i)
        out[f"{i.name}_in_window"] = integrate(r.t, r.tau, om, i, r.in_window)
    t_ref, tau_ref, om_ref, mask = ref
    for name in ("abs_work", "positive_work"):
        (i,) = [x for x in INTEGRANDS if x.name == name]
        out[f"{name}_excess"] = out[name] - integrate(t_ref, tau_ref, om_ref, i, mask)
    from controller.dynamics import kinetic_energy, potential_energy

    sys_ = r.scenario.system
    e = kinetic_energy(sys_, r.q, r.dq) + potential_energy(sys_, r.q)
    out["mech_energy_range"] = float(np.max(e) - np.min(e))
    return out


COLUMNS = (
    "stage", "kp", "kd", "zeta", "b1", "b2", "b1_frac", "b2_frac", "start_x", "start_y",
    "theta_b0", "sigma_L", "plan_times_match", "scheme", "narrow_window", "wide_window",
    "wide_F0_max",
    "narrow_completed", "wide_completed", "energy_definition", "units", "E_narrow", "E_wide",
    "rel_err_narrow", "rel_err_wide", "max_rel_error", "trend_ok", "both_within_tol",
    "narrow_max_dev_P_m", "wide_max_dev_P_m", "narrow_max_abs_F0_N", "wide_max_abs_F0_N",
    "overrides_narrow", "overrides_wide", "note",
)
"""Columns of calibration.csv."""


def _wstr(r: RunResult | str, eps: float | None = None) -> str:
    if isinstance(r, str):
        return ""
    if eps is not None:
        iw = r.in_window.astype(int)
        edges = r.t[np.flatnonzero(np.diff(iw)) + 1]
        return f"|sin th3R|<{eps:.4f}: " + " ".join(f"{x:.3f}" for x in edges)
    return " ".join(f"[{a:.4f},{b:.4f}]" for a, b in r.windows)


def _stats(r: RunResult | str) -> tuple:
    if isinstance(r, str) or r.t.size == 0:
        return False, float("nan"), float("nan"), r if isinstance(r, str) else ""
    f0 = r.F0[np.isfinite(r.F0)]
    return (
        bool(r.completed),
        float(np.max(r.path_deviation())),
        float(np.max(np.abs(f0))) if f0.size else float("nan"),
        r.error or "",
    )


def evaluate_candidate(c: Candidate, stage: str, dt: float = DT) -> list[dict]:
    """All rows (schemes x definitions) of one candidate: five planner runs."""
    s = _setup(c, dt)
    base = {
        "stage": stage, "kp": c.kp, "kd": round(c.kd, 6), "zeta": c.zeta,
        "b1": c.b1_frac * SystemParams().a1, "b2": c.b2_frac * SystemParams().a2,
        "b1_frac": c.b1_frac, "b2_frac": c.b2_frac,
        "start_x": s.start[0] if s.start else "", "start_y": s.start[1] if s.start else "",
        "theta_b0": c.theta_b0, "sigma_L": c.sigma_L, "plan_times_match": s.times_match,
    }
    if s.start is None:
        return [dict(base, scheme="", note=s.note)]
    gains = [f"control.kp={c.kp:.6g}", f"control.kd={c.kd:.6g}"]
    ov = s.overrides + gains
    ov_w = {
        "explicit": ov + [f"control.window=[{PAPER_WIDE_WINDOW[0]},{PAPER_WIDE_WINDOW[1]}]"],
        "threshold": ov + [f"control.F0_max={s.F0_wide}"],
    }
    narrow = _run(ov, dt)
    runs = {
        "explicit": (narrow, _run(ov_w["explicit"], dt)),
        "threshold": (narrow, _run(ov_w["threshold"], dt)),
        "eps_state": (
            _run(ov, dt, (s.eps_narrow, s.eps_windows[0])),
            _run(ov, dt, (s.eps_wide, s.eps_windows[1])),
        ),
    }
    rows = []
    for scheme, (rn, rw) in runs.items():
        eps = (s.eps_narrow, s.eps_wide) if scheme == "eps_state" else (None, None)
        sn, sw = _stats(rn), _stats(rw)
        nan = dict.fromkeys(definition_names(), float("nan"))
        en = _energies(rn, s.reference["narrow"]) if sn[0] else nan
        ew = _energies(rw, s.reference["wide"]) if sw[0] else nan
        meta = dict(
            base, scheme=scheme, narrow_window=_wstr(rn, eps[0]), wide_window=_wstr(rw, eps[1]),
            wide_F0_max=s.F0_wide if scheme == "threshold" else 50.0,
            narrow_completed=sn[0], wide_completed=sw[0],
            narrow_max_dev_P_m=sn[1], wide_max_dev_P_m=sw[1],
            narrow_max_abs_F0_N=sn[2], wide_max_abs_F0_N=sw[2],
            overrides_narrow=" ".join(ov) + (f" (eps {eps[0]:.4f}, state)" if eps[0] else ""),
            overrides_wide=" ".join(ov_w.get(scheme, ov))
            + (f" (eps {eps[1]:.4f}, state)" if eps[1] else ""),
            note="; ".join(x for x in (s.note, sn[3], sw[3]) if x),
        )
        for name in definition_names():
            a, b = en[name], ew[name]
            e1 = (a - PAPER_ENERGY_J["narrow"]) / PAPER_ENERGY_J["narrow"]
            e2 = (b - PAPER_ENERGY_J["wide"]) / PAPER_ENERGY_J["wide"]
            m = max(abs(e1), abs(e2)) if np.isfinite(e1) and np.isfinite(e2) else float("nan")
            rows.append(dict(
                meta, energy_definition=name, units=units_of(name), E_narrow=a, E_wide=b,
                rel_err_narrow=e1, rel_err_wide=e2, max_rel_error=m,
                trend_ok=bool(b < a) if np.isfinite(m) else "",
                both_within_tol=bool(m <= TOLERANCE) if np.isfinite(m) else False,
            ))
    return rows


def _valid(rows: list[dict]) -> list[dict]:
    """Rows in joules with both runs completed whose plan matches the paper's times."""
    return [
        r for r in rows
        if r.get("units") == "J" and r.get("plan_times_match") is True
        and np.isfinite(r.get("max_rel_error", float("nan")))
    ]


def _best_gains(rows: list[dict], n: int) -> list[tuple[float, float]]:
    score: dict[tuple[float, float], float] = {}
    for r in _valid(rows):
        k = (r["kp"], r["zeta"])
        score[k] = min(score.get(k, float("inf")), r["max_rel_error"])
    best = sorted(score, key=score.get)[:n]
    return list(dict.fromkeys(best + [DEFAULT_GAINS]))


def stages(quick: bool):
    """Yield (stage name, candidates) lazily: later stages use the earlier rows."""
    if quick:
        yield "gains", [Candidate(kp, 1.0) for kp in (30.0, 100.0)]
        return
    rows = yield "gains", [Candidate(kp, z) for kp in KP_FULL for z in ZETA_FULL]
    gains = _best_gains(rows, 2)
    rows = yield "links", [
        Candidate(kp, z, b1, b2)
        for kp, z in gains
        for b1, b2 in itertools.product(B_FRACS, B_FRACS)
        if (b1, b2) != (0.5, 0.5)
    ]
    poses = [(th, s) for th in THETA_B0 for s in (1, -1) if (th, s) != (0.0, 1)]
    yield "pose", [Candidate(kp, z, 0.5, 0.5, th, s) for kp, z in gains for th, s in poses]


def run_search(quick: bool = False, dt: float = DT, out=sys.stdout) -> list[dict]:
    """Run all stages; returns every row (see :data:`COLUMNS`)."""
    rows: list[dict] = []
    gen = stages(quick)
    stage, cands = next(gen)
    t_start = time.monotonic()
    while True:
        stage_rows: list[dict] = []
        for k, c in enumerate(cands, 1):
            stage_rows += evaluate_candidate(c, stage, dt)
            print(
                f"\r[{stage}] {k}/{len(cands)} candidates, {time.monotonic() - t_start:.0f} s",
                end="", file=out, flush=True,
            )
        print(file=out)
        rows += stage_rows
        try:
            stage, cands = gen.send(rows)
        except StopIteration:
            return rows


def write_csv(path: Path, rows: list[dict]) -> None:
    """calibration.csv: every row, the columns of :data:`COLUMNS`."""
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(COLUMNS), restval="")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


def _table(rows: list[dict]) -> str:
    head = (
        f"{'kp':>7} {'zeta':>4} {'b1/a1':>5} {'b2/a2':>5} {'thb0':>5} {'sL':>2} "
        f"{'scheme':<9} {'definition':<28} {'E_narrow':>9} {'E_wide':>9} {'err_n':>7} "
        f"{'err_w':>7} trend"
    )
    lines = [head]
    for r in rows:
        lines.append(
            f"{r['kp']:>7.3g} {r['zeta']:>4.2g} {r['b1_frac']:>5.3g} {r['b2_frac']:>5.3g} "
            f"{r['theta_b0']:>5.2f} {r['sigma_L']:>2} {r['scheme']:<9} "
            f"{r['energy_definition']:<28} {r['E_narrow']:>9.3f} {r['E_wide']:>9.3f} "
            f"{r['rel_err_narrow']:>+7.1%} {r['rel_err_wide']:>+7.1%} "
            f"{'yes' if r['trend_ok'] else 'no'}"
        )
    return "\n".join(lines)


def report(rows: list[dict]) -> dict:
    """The closest rows overall, with the trend, and the verdict (JSON-ready)."""
    valid = sorted(_valid(rows), key=lambda r: r["max_rel_error"])
    trend = [r for r in valid if r["trend_ok"] is True]
    hits = [r for r in trend if r["both_within_tol"]]
    return {
        "n_rows": len(rows),
        "n_candidates": len({(r["stage"], r["kp"], r["zeta"], r["b1_frac"], r["b2_frac"],
                              r["theta_b0"], r["sigma_L"]) for r in rows}),
        "closest": valid[:10],
        "closest_with_trend": trend[:10],
        "reproducing": hits[:10],
        "n_reproducing": len(hits),
        "n_both_within_tol_any_trend": sum(1 for r in valid if r["both_within_tol"]),
    }


from experiments.commands.reproduce import CALIBRATED  # noqa: E402 - the study's result

CLOSEST: dict | None = {
    "overrides": CALIBRATED["overrides"] if CALIBRATED else [],
    "energy_definition": "abs_net_power",
    "scheme": "explicit",
    "E_narrow_J": 15.681,
    "E_wide_J": 13.255,
    "rel_err": [0.0065, -0.0031],
    "reason": "reproduces both within 10 % with the trend (it is CALIBRATED)",
}
"""The closest result of the full search (planner, 2 ms) and why it does or does not count."""


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="out/calibrate", help="output folder")
    p.add_argument("--quick", action="store_true", help="two gain pairs only (~15 s)")
    p.add_argument("--dt", type=float, default=DT, help="planner RK4 step, s")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    rows = run_search(args.quick, args.dt, out=sys.stderr)
    write_csv(out / "calibration.csv", rows)
    rep = report(rows)
    (out / "closest.json").write_text(json.dumps(rep, indent=1, default=str) + "\n")
    print(f"{rep['n_candidates']} candidates, {rep['n_rows']} rows, "
          f"{time.monotonic() - t0:.0f} s; paper: {PAPER_ENERGY_J['narrow']} J / "
          f"{PAPER_ENERGY_J['wide']} J (tolerance {TOLERANCE:.0%})")
    print("\nclosest (definitions in J, both runs completed):")
    print(_table(rep["closest"]))
    print("\nclosest with the paper's trend (wide < narrow):")
    print(_table(rep["closest_with_trend"]))
    print(f"\nboth within {TOLERANCE:.0%} with the trend: {rep['n_reproducing']} rows "
          f"({rep['n_both_within_tol_any_trend']} without requiring the trend)")
    print(f"wrote {out / 'calibration.csv'} and {out / 'closest.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

