"""Measure the frictional grasp's honesty for contact and integrator settings (docs/grasp.md).

Three measurements per setting, each against an independent reference:

- **creep**: a static hold of the object (the paper's arms at the start pose, planned
  velocity 0, method "none" holding it, 2 s): the pads' slip over the object grows at a
  steady rate, µm/s. MuJoCo's soft friction has no stiction: in steady state the friction
  rows' reference acceleration -b v balances the regularised share of the unconstrained
  acceleration, v = R/A a₀ / b with R/A = (1 - d)/(d impratio) and b = 2/(d_max t_c)
  (MuJoCo's solref/solimp), so creep ∝ (1 - d) t_c / impratio.
- **force onset** and **moment onset**: the grasp alone on a rig (experiments.sim.gripper
  .rig_xml: the object between two free hands, gravity off) pulled apart by an internal force
  (or twisted by an internal moment) that rises at a constant rate; the load at which a
  pad's slip first exceeds ONSET_SLIP_M, against the closed forms 2 μ F_g and μ F_g s
  (controller/grasp.py).
- **paper run slip**: the peak slip of the paper's run (F_g 50 N, margin ≥ 0.37, so no
  overload): the drift of MuJoCo's velocity-level friction, ∝ the pads' solref timeconst;
- **step time** of the full model, µs per step (the static hold's closed loop).

Usage: ``python -m experiments.studies.grasp_study [--quick]`` (prints a markdown table; the
chosen defaults of [grasp] and of the friction model's [sim] are its first row).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace

import mujoco
import numpy as np

from controller.grasp import force_capacity, moment_capacity, pad_slip
from controller.params import ControlParams, GraspParams, Scenario, SimParams, TrajectoryParams
from experiments.sim import gripper

__all__ = ["ONSET_SLIP_M", "pull_onset", "spin_drift", "static_scenario", "static_creep",
           "strong_grasp_vs_weld", "SETTINGS", "main"]

ONSET_SLIP_M = 2e-5
"""The slip that marks the onset in the pull tests, m: 100 times the creep of the whole ramp
at the chosen settings, and reached within 0.1 % of the load past the capacity (past it the
hand accelerates away: slip ≈ ṙ Δt³ / 6 m)."""


def _rig_slip(model, data, a: float, start) -> float:
    """The larger slip of the rig's two grippers since start (pad_slip in world coordinates:
    G sites, the object body). start None: the pose to measure from (pass it back as start)."""
    now = _rig_pose(model, data)
    if start is None:
        return now
    out = 0.0
    for s0, s1 in zip(start, now, strict=True):
        out = max(out, pad_slip(*s0, *s1, a))
    return out


def _rig_pose(model, data) -> list[tuple[float, ...]]:
    """(G_x, G_y, φ, P_x, P_y, θ) of each gripper: its G site and the object body, world."""
    ob = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "object")
    px, py = float(data.xpos[ob, 0]), float(data.xpos[ob, 1])
    th = math.atan2(data.xmat[ob, 3], data.xmat[ob, 0])
    now = []
    for side in ("L", "R"):
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"G_{side}")
        phi = math.atan2(data.site_xmat[i, 3], data.site_xmat[i, 0])
        now.append((float(data.site_xpos[i, 0]), float(data.site_xpos[i, 1]), phi, px, py, th))
    return now


def _slip_meter(model, data, a: float):
    """slip(): the larger slip of the rig's two grippers since now, m, as
    ``_rig_slip(model, data, a, start)`` computes it (pad_slip's arithmetic, the same floats),
    with the start's pads in the object frame computed once and the ids looked up once: the
    pull tests call it at every step (~48 → ~15 µs a call here)."""
    ob = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "object")
    sites = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"G_{s}") for s in ("L", "R")]
    pads0 = []  # (site, sgn, u0, v0), as pad_slip computes them from the start
    for i, (g0x, g0y, phi0, p0x, p0y, th0) in zip(sites, _rig_pose(model, data), strict=True):
        for sgn in (1.0, -1.0):
            x0 = g0x + sgn * a * math.cos(phi0) - p0x
            y0 = g0y + sgn * a * math.sin(phi0) - p0y
            pads0.append((i, sgn, math.cos(th0) * x0 + math.sin(th0) * y0,
                          -math.sin(th0) * x0 + math.cos(th0) * y0))
    cos, sin, hypot, atan2 = math.cos, math.sin, math.hypot, math.atan2
    xpos, xmat, sxpos, sxmat = data.xpos, data.xmat, data.site_xpos, data.site_xmat

    def slip() -> float:
        px, py = float(xpos[ob, 0]), float(xpos[ob, 1])
        th = atan2(xmat[ob, 3], xmat[ob, 0])
        c, s = cos(th), sin(th)
        worst = 0.0
        for i, sgn, u0, v0 in pads0:
            phi = atan2(sxmat[i, 3], sxmat[i, 0])
            x1 = float(sxpos[i, 0]) + sgn * a * cos(phi) - px
            y1 = float(sxpos[i, 1]) + sgn * a * sin(phi) - py
            worst = max(worst, hypot((c * x1 + s * y1) - u0, (-s * x1 + c * y1) - v0))
        return worst

    return slip


def pull_onset(sc: Scenario, kind: str = "force", rate: float | None = None,
               threshold: float = ONSET_SLIP_M) -> tuple[float, float]:  # fmt: skip
    """(onset load, capacity): the internal force (N, kind "force": the hands pulled apart
    along the object's axis through G) or moment (N m, kind "moment": the hands twisted in
    opposite senses about G) at which the rig's grasp first slips by threshold, and the
    closed-form capacity. rate: load per second (default: the capacity in 4 s)."""
    g = sc.grasp
    cap = (force_capacity(g.grip_force_N, g.friction) if kind == "force"
           else moment_capacity(g.grip_force_N, g.friction, g.pad_separation_m))  # fmt: skip
    rate = cap / 4.0 if rate is None else rate
    model = mujoco.MjModel.from_xml_string(gripper.rig_xml(sc))
    data = mujoco.MjData(model)
    gripper.settle_fingers(model, data)
    slip = _slip_meter(model, data, 0.5 * g.pad_separation_m)
    hands = [model.body(f"{s}_hand").id for s in ("L", "R")]
    n = int(round(1.5 * cap / rate / model.opt.timestep))
    for _ in range(n):
        load = rate * data.time
        data.xfrc_applied[:] = 0.0
        if kind == "force":  # apart: the left hand to -x, the right one to +x (world)
            data.xfrc_applied[hands[0], 0] = -load
            data.xfrc_applied[hands[1], 0] = load
        else:
            data.xfrc_applied[hands[0], 5] = load
            data.xfrc_applied[hands[1], 5] = -load
        mujoco.mj_step(model, data)
        mujoco.mj_kinematics(model, data)
        if slip() > threshold:
            return rate * data.time, cap
    return math.inf, cap


def spin_drift(sc: Scenario, omega: float = 1.0, duration: float = 1.0) -> tuple[float, float]:
    """(measured, predicted) slip rate of the rig turning as one rigid body at omega rad/s
    about the object's centre, no load, m/s.

    Each body of the rig turns about its own joint origin, so the contact point's J̇q̇
    differs between a hand and the object by ω² ℓ (ℓ = b3, the hand's hinge to the object's);
    MuJoCo's friction rows ask J q̈ = -b J q̇ (no J̇q̇ term) with b = 2 / (d_max t_c), so the
    grasp slides at v = ω² ℓ d_max t_c / 2 (the drift of docs/grasp.md)."""
    g = sc.grasp
    model = mujoco.MjModel.from_xml_string(gripper.rig_xml(sc))
    data = mujoco.MjData(model)
    gripper.settle_fingers(model, data)
    b3 = sc.plant_system.b3
    for side, sgn, x0 in (("L", 1.0, -b3), ("R", -1.0, b3)):  # the R hand's axes are turned
        data.joint(f"{side}_x").qvel = 0.0
        data.joint(f"{side}_y").qvel = sgn * omega * x0
        data.joint(f"{side}_theta").qvel = omega
    data.joint("obj_theta").qvel = omega
    mujoco.mj_forward(model, data)
    a = 0.5 * g.pad_separation_m
    start = _rig_slip(model, data, a, None)
    for _ in range(int(round(duration / model.opt.timestep))):
        mujoco.mj_step(model, data)
    mujoco.mj_kinematics(model, data)
    measured = _rig_slip(model, data, a, start) / duration
    predicted = omega**2 * b3 * g.pad_solimp[1] * g.pad_solref[0] / 2.0
    return measured, predicted


def static_scenario(grasp: GraspParams, sim: SimParams, duration: float = 2.0) -> Scenario:
    """The static hold: the paper's start pose at rest, method "none" (its PD on the plan
    and computed torque hold the pose), the frictional grasp."""
    return Scenario(
        trajectory=TrajectoryParams(velocity=(0.0, 0.0, 0.0), duration=duration),
        control=ControlParams(method="none"),
        sim=sim,
        grasp=replace(grasp, model="friction"),
    )


def static_creep(sc: Scenario) -> tuple[float, float]:
    """(creep µm/s, µs per step): the slip rate of a static hold over its second half (the
    larger of the two grippers; the run's own per-step slip), and the step time."""
    from experiments.sim.simulate import run_mujoco

    timing: dict[str, float] = {}
    r = run_mujoco(sc, record_dt=0.01, timing=timing)
    if not r.completed:
        raise RuntimeError(f"static hold failed: {r.error}")
    slip = np.maximum(r.extra["grasp_slip_L_m"], r.extra["grasp_slip_R_m"])
    h = len(r.t) // 2
    rate = (slip[-1] - slip[h]) / (r.t[-1] - r.t[h])
    return 1e6 * float(rate), 1e6 * timing["wall_s"] / max(timing["steps"], 1.0)


SETTINGS: list[tuple[str, dict, dict]] = [
    ("chosen: RK4 0.1 ms, t_c 0.2 ms, solimp 0.9999, impratio 100", {}, {}),
    ("solimp (0.99, 0.999)", {"pad_solimp": (0.99, 0.999, 0.001)}, {}),
    ("impratio 10", {"impratio": 10.0}, {}),
    ("impratio 1", {"impratio": 1.0}, {}),
    ("pyramidal cone", {"cone": "pyramidal"}, {}),
    ("noslip 10 iterations", {"noslip_iterations": 10}, {}),
    ("implicitfast", {}, {"integrator": "implicitfast"}),
    ("t_c 0.5 ms at the weld model's 0.25 ms", {"pad_solref": (0.0005, 1.0)},
     {"timestep": 0.00025, "solref": (0.0005, 1.0)}),
    ("t_c 2 ms at 0.25 ms", {"pad_solref": (0.002, 1.0)},
     {"timestep": 0.00025, "solref": (0.0005, 1.0)}),
]
"""(label, [grasp] changes, [sim] changes) of the table (docs/grasp.md)."""


def passage_slip(grasp: GraspParams, sim: SimParams) -> float:
    """The peak slip of the paper run (paper method, F0* = 50 N) under this grasp, m: with
    the default 50 N grip its least margin is 0.37, so any slip is the model's drift."""
    from experiments.sim.simulate import run_mujoco

    r = run_mujoco(Scenario(sim=sim, grasp=grasp), record_dt=0.01)
    return float(r.summary()["max_slip_m"])


def measure(label: str, gkw: dict, skw: dict, quick: bool = False) -> dict:
    """One row: creep, the two onsets against their capacities, the paper run's slip, step
    time."""
    from controller.scenario import friction_sim

    grasp = replace(GraspParams(model="friction"), **gkw)
    sim = replace(friction_sim(SimParams()), **skw)
    sc = static_scenario(grasp, sim, 1.0 if quick else 2.0)
    creep, us = static_creep(sc)
    fo, fcap = pull_onset(sc, "force")
    mo, mcap = pull_onset(sc, "moment")
    return {"setting": label, "creep_um_s": creep, "force_onset_N": fo, "force_cap_N": fcap,
            "force_err": fo / fcap - 1.0, "moment_onset_Nm": mo, "moment_cap_Nm": mcap,
            "moment_err": mo / mcap - 1.0, "passage_slip_m": passage_slip(grasp, sim),
            "us_per_step": us}  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1 s static holds")
    args = parser.parse_args(argv)
    print("| setting | creep µm/s | force onset / 2μF_g | moment onset / μF_g s | paper run "
          "slip mm | µs/step |")
    print("|---|---|---|---|---|---|")
    for label, gkw, skw in SETTINGS:
        r = measure(label, gkw, skw, args.quick)
        print(f"| {r['setting']} | {r['creep_um_s']:.3g} | {r['force_onset_N']:.2f} / "
              f"{r['force_cap_N']:.0f} N ({100 * r['force_err']:+.2f} %) | "
              f"{r['moment_onset_Nm']:.3f} / {r['moment_cap_Nm']:.2f} N m "
              f"({100 * r['moment_err']:+.2f} %) | {1e3 * r['passage_slip_m']:.3g} | "
              f"{r['us_per_step']:.1f} |", flush=True)


if __name__ == "__main__":
    main()


def strong_grasp_vs_weld(integrator: str = "RK4", grip_force: float = 2000.0) -> dict:
    """The paper run with a very strong frictional grasp against the weld run at the same
    0.1 ms step: the largest relative difference of the peak torques, of the peak path
    deviation, the grasp's slip and least margin (docs/grasp.md)."""
    from controller.scenario import load_scenario
    from experiments.sim.simulate import run_mujoco

    w = run_mujoco(load_scenario(overrides=["sim.timestep=0.0001",
                                            "sim.solref=[0.0002, 1]"])).summary()
    f = run_mujoco(load_scenario(overrides=['grasp.model="friction"',
                                            f"grasp.grip_force_N={grip_force!r}",
                                            f'sim.integrator="{integrator}"'])).summary()
    return {
        "torque_peak_rel_diff": max(abs(f["max_abs_torque_Nm"][j] / v - 1.0)
                                    for j, v in w["max_abs_torque_Nm"].items()),
        "path_peak_rel_diff": f["max_path_deviation_m"] / w["max_path_deviation_m"] - 1.0,
        "max_slip_m": f["max_slip_m"],
        "min_grasp_margin": f["min_grasp_margin"],
    }
