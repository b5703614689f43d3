"""``asc-testbed asc``: the ASC crossing times of all 20 non-redundant sets on the plan.

    asc-testbed asc [SCENARIO.toml] [--set ...] [--json]
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace

from experiments.commands.common import add_scenario_args, scenario_from_args

__all__ = ["add_asc_parser", "cmd_asc"]


def add_asc_parser(sub) -> None:
    """Register ``asc``."""
    p = sub.add_parser("asc", help="ASC crossing times of every actuation set")
    add_scenario_args(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_asc)


def cmd_asc(args: argparse.Namespace) -> int:
    """ASC crossing times of all 20 non-redundant sets on the planned motion."""
    from controller.planner import planned_asc_times

    scn = scenario_from_args(args, mechanism=True)
    if scn.system.mjcf is not None:  # a mechanism of the user's: the numerical route
        from experiments.mechanism.model import load_mechanism
        from experiments.mechanism.route import crossings, mechanism_plan

        mech = load_mechanism(scn.system.mjcf, scn.system.task_site)
        name = "-".join(mech.actuated)
        times = {name: crossings(mech, mechanism_plan(mech, scn.trajectory),
                                 dt=float(scn.sim.plan_timestep) * 10)}  # fmt: skip
        scn = replace(scn, control=replace(scn.control, actuated=mech.actuated))
    else:
        times = planned_asc_times(scn)
    if args.json:
        print(json.dumps({k: [round(t, 9) for t in v] for k, v in times.items()}, indent=2))
        return 0
    active = "-".join(scn.control.actuated)
    what = f" of {scn.system.mjcf} (numerical route)" if scn.system.mjcf else ""
    print(f"ASC crossings on the planned motion{what} (0-{scn.trajectory.duration:g} s)")
    print(f"{'set':10s}  times (s)")
    for k, v in times.items():
        mark = "  <- active" if k == active else ""
        print(f"{k:10s}  {', '.join(f'{t:.4f}' for t in v) or '-'}{mark}")
    return 0
