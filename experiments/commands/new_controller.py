"""``asc-testbed new-controller``: a starter project for your own controller.

    asc-testbed new-controller DIR [--lang python|c]

Writes a controller of the contract (a PD on the plan), a scenario.toml that runs it with
[checks], a pytest test that asserts them and a CI workflow into DIR, a new or empty folder
(asc_testbed/scaffold.py). A folder that is not empty is refused with one ``error:`` line
(exit 2).
"""

from __future__ import annotations

import argparse

__all__ = ["add_new_controller_parser", "cmd_new_controller"]


def add_new_controller_parser(sub) -> None:
    """Register ``new-controller``."""
    from asc_testbed.scaffold import LANGUAGES

    p = sub.add_parser("new-controller",
                       help="write a starter project for your own controller (a PD, a "
                            "scenario with [checks], a test, CI)")  # fmt: skip
    p.add_argument("dir", help="the project folder (new or empty)")
    p.add_argument("--lang", choices=LANGUAGES, default="python",
                   help="python (controller_impl.py) or c (controller.c against "
                        "asc_controller.h); default python")  # fmt: skip
    p.set_defaults(func=cmd_new_controller)


def cmd_new_controller(args: argparse.Namespace) -> int:
    """Write the project; print its files and the next steps."""
    from asc_testbed.scaffold import new_controller

    files = new_controller(args.dir, lang=args.lang)
    print(f"{args.dir}: wrote " + ", ".join(str(f) for f in files))
    if args.lang == "c":
        print(f"  next: cd {args.dir} && pytest -q   (builds libcontroller.so, runs it in "
              "MuJoCo, asserts the [checks] of scenario.toml)")  # fmt: skip
    else:
        print(f"  next: cd {args.dir} && pytest -q   (runs controller_impl.py in MuJoCo, "
              "asserts the [checks] of scenario.toml)")  # fmt: skip
    print("        asc-testbed run scenario.toml --out runs/first")
    return 0
