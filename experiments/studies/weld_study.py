"""Measure weld violation and step time for MuJoCo integrator/weld settings (mjcf/README.md).

Four cases, each from the "home" keyframe (paper start pose and velocity):

- passive:  zero torques for 3 s (the chain falls and swings; joint rates reach ~100 rad/s);
- sine:     τ_i = 2 sin(2π f_i t + i) N m, f = (0.5, 0.7, 0.3) Hz, on the actuated joints, 3 s;
- gravcomp: from rest, each step the static torques at the current q (solve_torques with
            q̇ = q̈ = 0), so every configuration is an equilibrium: the chain barely moves, 3 s;
- paper:    the paper's closed-loop motion, controller.law.ASCLaw fed by MuJoCo's θR, 10 s.

For each setting it prints the max weld violation over the run (position m / rotation rad,
from the site frames, experiments.sim.model.weld_violation) and the mean wall time of mj_step
alone, µs. Usage: ``python -m experiments.studies.weld_study [--quick] [--jobs N] [--out FILE]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import mujoco
import numpy as np

from controller.actuation import ActuationSet, solve_torques
from controller.law import ASCLaw
from controller.params import Scenario, SimParams
from experiments.sim.model import build_spec, home_state, set_state, weld_violation

CASES: dict[str, float] = {"passive": 3.0, "sine": 3.0, "gravcomp": 3.0, "paper": 10.0}
"""Case name → duration, s."""

MAX_IMP = (0.9999, 0.9999, 0.001)
DEFAULT_IMP = (0.9, 0.95, 0.001)  # MuJoCo's default solimp


@dataclasses.dataclass(frozen=True)
class Setting:
    """One MuJoCo configuration of the study."""

    integrator: str = "RK4"
    timestep: float = 0.00025
    tc_factor: float = 2.0
    """solref timeconst as a multiple of the timestep (< 2 needs refsafe disabled)."""
    dampratio: float = 1.0
    solimp: tuple[float, float, float] = MAX_IMP
    tolerance: float = 1e-10
    iterations: int = 100
    diagexact: bool = False
    """Enable mjENBL_DIAGEXACT (exact diagonal of A in the regularizer R)."""
    tiny_izz: str = ""
    """"object" or "link3": give that body Izz = 1e-9 kg m² (the inertia trap)."""

    def sim(self) -> SimParams:
        return SimParams(
            timestep=self.timestep,
            integrator=self.integrator,
            solref=(self.tc_factor * self.timestep, self.dampratio),
            solimp=self.solimp,
            tolerance=self.tolerance,
            iterations=self.iterations,
        )

    def label(self) -> str:
        extra = " diagexact" if self.diagexact else ""
        refsafe = " (refsafe off)" if self.tc_factor < 2.0 else ""
        imp = " (MuJoCo default)" if self.solimp == DEFAULT_IMP else ""
        extra += f" tiny Izz {self.tiny_izz}" if self.tiny_izz else ""
        return (
            f"| {self.integrator} | {self.timestep * 1e3:g} | {self.tc_factor:g} dt, "
            f"{self.dampratio:g}{refsafe} | {' '.join(f'{v:g}' for v in self.solimp)}{imp} | "
            f"{self.tolerance:g}, {self.iterations}{extra} |"
        )


def make_model(setting: Setting) -> tuple[Scenario, mujoco.MjModel]:
    sc = Scenario(sim=setting.sim())
    spec = build_spec(sc)
    if setting.tiny_izz:
        names = ["object"] if setting.tiny_izz == "object" else ["L_link3", "R_link3"]
        izz = sc.system.inertia3 / 3
        for n in names:  # move the body's Izz to the others, keeping the group at I3
            spec.body(n).inertia = [izz, izz, 1e-9]
        others = [b for b in ("L_link3", "R_link3", "object") if b not in names]
        for b in others:
            spec.body(b).inertia = [izz * 3 / len(others)] * 3
    model = spec.compile()
    if setting.tc_factor < 2.0:
        model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_REFSAFE
    if setting.diagexact:
        model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_DIAGEXACT
    return sc, model


def _quiet(message: str) -> None:
    """Swallow MuJoCo's warning text (otherwise printed and appended to MUJOCO_LOG.TXT)."""


def run_case(setting: Setting, case: str, duration: float | None = None) -> dict:
    """Simulate one case (default duration: :data:`CASES`); max violations, µs per mj_step,
    max |q̇|, divergence flag."""
    mujoco.set_mju_user_warning(_quiet)  # divergence is detected from data.warning instead
    sc, model = make_model(setting)
    data = mujoco.MjData(model)
    q, qd = home_state(sc)
    S = ActuationSet(tuple(sc.control.actuated))
    law = ASCLaw(sc) if case == "paper" else None
    if case == "gravcomp":
        qd = np.zeros(9)
    set_state(model, data, q, qd)
    n = int(round((CASES[case] if duration is None else duration) / setting.timestep))
    freq, phase = 2 * np.pi * np.array([0.5, 0.7, 0.3]), np.arange(3.0)
    pos = rot = vmax = 0.0
    ns = 0
    diverged = False
    for _ in range(n):
        if case == "sine":
            data.ctrl[:] = 2.0 * np.sin(freq[: model.nu] * data.time + phase[: model.nu])
        elif case == "gravcomp":
            data.ctrl[:] = solve_torques(sc.system, S, data.qpos, np.zeros(9), np.zeros(9))[0]
        elif case == "paper":
            try:
                data.ctrl[:] = law.evaluate(data.time, data.qpos[3:6], data.qvel[3:6]).tau
            except Exception:  # noqa: BLE001 - a diverged state makes the law fail
                diverged = True
                break
        t0 = time.perf_counter_ns()
        mujoco.mj_step(model, data)
        ns += time.perf_counter_ns() - t0
        p, r = weld_violation(model, data)
        if not (np.isfinite(p) and np.isfinite(r)) or data.warning.number.any():
            diverged = True
            break
        pos, rot = max(pos, p), max(rot, r)
        vmax = max(vmax, float(np.abs(data.qvel).max()))
    return {"pos": pos, "rot": rot, "us": ns / max(n, 1) / 1e3, "vmax": vmax, "diverged": diverged}


def _job(args: tuple[Setting, str]) -> tuple[Setting, str, dict]:
    setting, case = args
    res = run_case(setting, case)
    print(f"{setting.label()} {case}: {fmt(res)}", file=sys.stderr, flush=True)
    return setting, case, res


def settings(quick: bool = False) -> list[Setting]:
    """The grid: integrators x timesteps at the chosen weld, then one factor at a time."""
    base = Setting()
    out = []
    integrators = ("RK4", "implicitfast", "implicit", "discrete", "Euler")
    for integ in integrators[:2] if quick else integrators:
        for dt in (0.00025, 0.0005) if quick else (0.00025, 0.0005, 0.001, 0.002):
            out.append(dataclasses.replace(base, integrator=integ, timestep=dt))
    if quick:
        return out
    for dt in (0.00025, 0.0005):
        b = dataclasses.replace(base, timestep=dt)
        out += [dataclasses.replace(b, tc_factor=f) for f in (1.0, 4.0, 8.0)]
        out += [dataclasses.replace(b, dampratio=z) for z in (0.5, 2.0)]
        out += [dataclasses.replace(b, solimp=s) for s in ((0.99, 0.9999, 0.001), DEFAULT_IMP)]
        out += [dataclasses.replace(b, tolerance=t) for t in (1e-6, 1e-12)]
        out += [dataclasses.replace(b, iterations=3), dataclasses.replace(b, diagexact=True)]
    out += [dataclasses.replace(base, tiny_izz=w) for w in ("object", "link3")]
    return out


def fmt(res: dict) -> str:
    if res["diverged"]:
        return "diverged"
    return f"{res['pos']:.1e} / {res['rot']:.1e}"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a small grid (smoke test)")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes (timing: use 1)")
    parser.add_argument("--cases", default=",".join(CASES), help="comma-separated cases")
    parser.add_argument("--out", type=Path, help="also write the table to this file")
    args = parser.parse_args(argv)
    cases = [c for c in args.cases.split(",") if c]
    grid = settings(args.quick)
    jobs = [(s, c) for s in grid for c in cases]
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as pool:
            results = list(pool.map(_job, jobs))
    else:
        results = [_job(j) for j in jobs]
    table = {(s, c): r for s, c, r in results}
    head = "| integrator | dt ms | timeconst, dampratio | solimp | tolerance, iterations |"
    head += "".join(f" {c} ({CASES[c]:g} s) m / rad |" for c in cases) + " µs/step |"
    lines = [head, "|" + "---|" * (5 + len(cases) + 1)]
    for s in grid:
        us = np.mean([table[s, c]["us"] for c in cases])
        lines.append(s.label() + "".join(f" {fmt(table[s, c])} |" for c in cases) + f" {us:.1f} |")
    vmax = {c: max(table[s, c]["vmax"] for s in grid if not table[s, c]["diverged"]) for c in cases}
    lines.append("")
    lines.append(
        "max |q̇| over the stable runs, rad/s: " + ", ".join(f"{c} {v:.0f}" for c, v in vmax.items())
    )
    text = "\n".join(lines)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
