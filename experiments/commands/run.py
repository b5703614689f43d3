"""``asc-testbed plan`` and ``asc-testbed run``: one run of a scenario into a run folder.

    asc-testbed plan [SCENARIO.toml] [--set ...] --out DIR [--no-record] [--video]
    asc-testbed run  [SCENARIO.toml] [--set ...] --out DIR [--no-record] [--video] [--quiet]

``plan`` integrates the law analytically (controller.planner, no MuJoCo); ``run`` simulates
the closed chain in MuJoCo with the law in the control callback (experiments.sim.simulate).
For a mechanism of system.mjcf (docs/mechanisms.md) ``plan`` integrates the numerical law on
its model (experiments/mechanism/plan.py) and ``run`` steps MuJoCo with it
(experiments/mechanism/run.py); both write the folder of experiments/output/mechanism.py.
Both write the same run folder (experiments.output.folders.write_outputs): summary.json,
timeseries.csv, scenario.toml, provenance.json, recording.rrd and, with --video, video.mp4.
Exit status 1 when the run does not complete or fails a check of its [checks].
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from experiments.commands.common import (
    add_record_args,
    add_scenario_args,
    add_video_args,
    early_video_backend,
    prepare_video,
    scenario_from_args,
)

__all__ = ["add_plan_parser", "add_run_parser", "cmd_plan", "cmd_run", "summary_line"]


def add_plan_parser(sub) -> None:
    """Register ``plan``."""
    p = sub.add_parser(
        "plan", help="analytic run of the law (no MuJoCo)",
        description="The law integrated on its own model, no MuJoCo stepping: the paper's "
        "pair by its analytic route; a mechanism of system.mjcf (docs/mechanisms.md) by the "
        "numerical route (MuJoCo's functions as the model, RK4 at sim.plan_timestep). The "
        "run folder is run's.",
    )  # fmt: skip
    add_scenario_args(p)
    p.add_argument("--out", required=True, help="output folder")
    add_record_args(p)
    add_video_args(p)
    p.set_defaults(func=cmd_plan)


def add_run_parser(sub) -> None:
    """Register ``run``."""
    p = sub.add_parser("run", help="closed-loop MuJoCo run with the law in the callback")
    add_scenario_args(p)
    p.add_argument("--out", required=True, help="output folder")
    add_record_args(p)
    add_video_args(p)
    p.add_argument("-q", "--quiet", action="store_true", help="no progress line")
    p.set_defaults(func=cmd_run)


def cmd_plan(args: argparse.Namespace) -> int:
    """Analytic run of the law (no MuJoCo): the run folder in --out."""
    from experiments.output.folders import check_out_dir, write_outputs
    from experiments.sim.dispatch import run_scenario, uses_contract

    early_video_backend(args)
    scn = scenario_from_args(args, mechanism=True)
    if scn.system.mjcf is not None and scn.control.controller is not None:
        from controller.errors import ScenarioError

        raise ScenarioError(
            f"{args.scenario or '<paper scenario>'}: control.controller: plan of a mechanism "
            "integrates the built-in numerical law on its model; run takes your controller "
            "(asc-testbed run)"
        )
    check_out_dir(args.out)
    video = prepare_video(args)
    if scn.system.mjcf is not None:
        return _plan_mechanism(scn, args, video)
    if not scn.ideal and not uses_contract(scn) and not args.quiet:
        print("note: plan integrates the law's own model ([system]), continuous and with the "
              "exact state; [plant], control.rate_hz, control.delay_s and [sensors] apply to "
              "MuJoCo runs (asc-testbed run)", file=sys.stderr)  # fmt: skip
    result = run_scenario(scn, "analytic")
    out = write_outputs(result, Path(args.out), record=not args.no_record, video=video)
    print(summary_line(result.summary(), out))
    _print_passages(result.summary())
    return _status(result)


def _print_passages(s: dict) -> None:
    """Method "optimal" (and "lqr" on it): one line per solved passage."""
    for p in s.get("optimal_passages") or []:
        w = p["window_s"]
        print(f"  optimal passage [{w[0]:.3f}, {w[1]:.3f}] s: {p['status']}, "
              f"{p['iterations']} IPOPT iterations, {p['solve_s']:.2f} s (cached after the "
              f"first run), ∫τᵀτ dt = {p['objective_Nm2s']:.4g} (N m)² s, planned peak "
              f"|τ| {p['planned_max_abs_torque_Nm']:.3f} N m")  # fmt: skip


def cmd_run(args: argparse.Namespace) -> int:
    """Closed-loop MuJoCo run: the same outputs as plan, from MuJoCo's state, plus MuJoCo's
    wrist forces and the weld violation."""
    from experiments.output.folders import check_out_dir, write_outputs

    early_video_backend(args)
    scn = scenario_from_args(args, mechanism=True)
    check_out_dir(args.out)
    if scn.system.mjcf is not None:
        return _run_mechanism(scn, args)
    video = prepare_video(args)  # before mujoco is imported: it picks its GL backend then
    from experiments.sim.dispatch import run_scenario, uses_contract

    result = run_scenario(scn, "mujoco", progress=not args.quiet)
    out = write_outputs(result, Path(args.out), record=not args.no_record, video=video)
    s = result.summary()
    print(summary_line(s, out))
    from experiments.output.record import grasp_line

    hold = grasp_line(s) or (f"weld violation max {_num(s['max_weld_violation_m']):.3g} m, "
                             f"{_num(s['max_weld_violation_rad']):.3g} rad")  # fmt: skip
    if uses_contract(scn):
        print(f"  controller {s['controller']}: {s['controller_ticks']} ticks of "
              f"{s['control_period_s'] * 1e3:g} ms; {hold}")  # fmt: skip
        return _status(result)
    # with a plant unlike the law's model the difference is the model error, by design
    against = ("MuJoCo vs the law's model, which differs from [plant]"
               if scn.plant != type(scn.plant)() else "MuJoCo vs the analytic model")  # fmt: skip
    print(
        f"  {hold}; wrist forces, {against}: max rel. "
        f"difference {_num(s['wrist_force_max_rel_error']):.3g} (outside the neighbourhood)"
    )
    _print_passages(s)
    return _status(result)


def _plan_mechanism(scn, args, video: bool) -> int:
    """plan for a mechanism of system.mjcf: the law integrated on its own model, no mj_step
    (experiments/mechanism/plan.py); the run folder as run's."""
    from experiments.output.mechanism import (
        mechanism_result,
        summary_line,
        write_mechanism_outputs,
    )

    mech, run, planned = mechanism_result(scn, kind="model")
    s = write_mechanism_outputs(run, mech, scn, args.out, record=not args.no_record,
                                video=video, planned=planned, kind="model")  # fmt: skip
    print(summary_line(args.out, mech, run, s, f"method {scn.control.method}"))
    if run.error:
        print(f"  not completed: {run.error}", file=sys.stderr)
        return 1
    return 0


def _run_mechanism(scn, args) -> int:
    """run for a mechanism of system.mjcf (docs/mechanisms.md): the numerical law, or
    control.controller (a controller of the contract: Python, C, ZeroMQ), in MuJoCo on the
    plant of [plant]; the run folder (experiments/output/mechanism.py: recording.rrd, with
    --video video.mp4, scenario.toml, provenance.json, timeseries.csv, summary.json); [checks]
    as for the pair. Exit 1 when the run does not complete or a check fails."""
    from controller.checks import failure_lines
    from controller.errors import ScenarioError
    from experiments.mechanism.contract import check_mechanism_keys
    from experiments.mechanism.model import load_mechanism
    from experiments.output.mechanism import (
        mechanism_result,
        summary_line,
        write_mechanism_outputs,
    )

    mech = load_mechanism(scn.system.mjcf, scn.system.task_site)
    try:  # one error line before anything is written
        scn = check_mechanism_keys(scn, mech)
    except ScenarioError as exc:
        raise ScenarioError(f"{args.scenario or '<paper scenario>'}: {exc}") from None
    c = scn.control
    video = prepare_video(args)
    mech, run, planned = mechanism_result(scn)
    s = write_mechanism_outputs(run, mech, scn, args.out, record=not args.no_record,
                                video=video, planned=planned)  # fmt: skip
    what = "method " + c.method if c.controller is None else f"controller {c.controller}"
    print(summary_line(args.out, mech, run, s, what))
    if c.controller is not None and not args.quiet:
        print(f"  controller {run.controller}: {run.controller_ticks} ticks of "
              f"{run.control_period_s * 1e3:g} ms; judge's max|F0| "
              f"{run.max_abs_F0_judge:.4g} N; closure residual max {run.max_closure:.3g}")
    line = checks_line(s["checks"], "motor", run.completed)
    if line:
        print(line)
    if run.error:
        print(f"  not completed: {run.error}", file=sys.stderr)
    for line in failure_lines(s["checks"]):
        if "require_completed" not in line:
            print(line, file=sys.stderr)
    return 0 if run.completed and s["checks_passed"] else 1


def checks_line(checks: list[dict], per: str, completed: bool = True) -> str | None:
    """The [checks] verdict on one line (None without limits): how many of the limits that
    apply to this run passed, and the names of those that do not apply (passed None: e.g. a
    slip limit on the weld grasp), which count neither way; for a run that stopped, that the
    peaks are those before it stopped."""
    made = [c for c in checks if c["name"] != "require_completed"]
    if not made:
        return None
    applied = [c for c in made if c["passed"] is not None]
    na = sorted({c["name"] for c in made if c["passed"] is None})
    rest = f"; not applicable to this run: {', '.join(na)}" if na else ""
    if not applied:
        return f"  checks: no limit applies to this run ({', '.join(na)})"
    n_ok = sum(c["passed"] is True for c in applied)
    stopped = "" if completed else " by the peaks before the run stopped"
    # require_completed is in checks only where it is true (false: not checked at all)
    done = ("require_completed is the run's completion" if any(
        c["name"] == "require_completed" for c in checks) else "require_completed = false")
    return (f"  checks: {n_ok} of {len(applied)} limits passed{stopped} (one per {per} for a "
            f"torque limit; {done})"
            + ("" if n_ok == len(applied) else "; the failures on stderr") + rest)


def _status(result) -> int:
    """1 if the run did not complete or failed a check of [checks] (one line each), else 0;
    the checks' verdict on one line when there are checks."""
    from controller.checks import failure_lines

    s = result.summary()
    line = checks_line(s["checks"], "joint", result.completed)
    if line:
        print(line)
    if not result.completed:
        print(f"run not completed: {result.error}", file=sys.stderr)
    lines = [x for x in failure_lines(s["checks"]) if "require_completed" not in x]
    for line in lines:
        print(line, file=sys.stderr)
    return 0 if s["checks_passed"] and result.completed else 1


def _num(v: float | None) -> float:
    return float("nan") if v is None else float(v)


def summary_line(s: dict, out: Path) -> str:
    """One line: the folder, completion, ASC, window, energy and the peaks."""
    tau = ", ".join(f"{j} {v:.3f}" for j, v in s["max_abs_torque_Nm"].items() if v is not None)
    win = s["window_s"]
    win_txt = f"[{win[0]:.3f}, {win[1]:.3f}] s" if win else "none"
    asc = ", ".join(f"{t:.3f}" for t in s["t_asc_s"])
    asc = f"{asc} s" if asc else "none"
    crossed = s.get("asc_crossings")
    if crossed is not None:  # the chain's actual crossings, from every step
        asc += " (crossed: " + (", ".join(f"{c['t_s']:.3f} s" for c in crossed) or "none") + ")"
    f0 = s["max_abs_F0_N"]
    dev = s["max_path_deviation_m"]
    return (
        f"{out}: completed={s['completed']} ASC t={asc} window={win_txt} "
        f"energy={s['energy_J']:.3f} J max|tau| N m: {tau}; "
        f"max|F0|={_num(f0):.3f} N max dev P={_num(dev) * 1e3:.3f} mm"
    )
