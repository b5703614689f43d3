"""The grasp rule (docs/grasp.md, "The grasp rule"): the paper method with its bound taken from
the grasp, control.F0_max = "grasp" (F0* = 2 μ F_g / safety factor: with the defaults μ = 1 and
safety factor 2, F0* = F_g), on the paper motion, one run per grip force F_g (N).

    python examples/grasp/rule.py 30 50 60 100 200
"""

from __future__ import annotations

import sys

import asc_testbed as asc


def main(argv: list[str]) -> int:
    forces = [float(x) for x in argv] or [50.0]
    print("F_g N  F0* N  completed  slip mm  least margin  peak |tau| N m  peak dev mm  error")
    for f in forces:
        scn = asc.load_scenario(overrides=['grasp.model="friction"', f"grasp.grip_force_N={f!r}",
                                           'control.F0_max="grasp"'])  # fmt: skip
        s = asc.run(scn).summary()
        tau = max(v for v in s["max_abs_torque_Nm"].values() if v is not None)
        margin = s["min_grasp_margin"]
        print(f"{f:5g}  {scn.control.F0_max:5.1f}  {str(s['completed']):9s}  "
              f"{1e3 * s['max_slip_m']:7.2f}  {'-' if margin is None else f'{margin:12.2f}'}  "
              f"{tau:14.1f}  {1e3 * s['max_path_deviation_m']:11.1f}  {s['error'] or ''}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
