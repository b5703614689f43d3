"""``asc-testbed view``: the rerun viewer on recordings, run folders and sweep folders.

    asc-testbed view PATH [PATH ...] [--print]

A PATH is a ``.rrd`` file, a run folder (its ``recording.rrd``) or a study folder (every
``.rrd`` below it; the overlay ``sweep.rrd`` or ``compare.rrd`` first, so the viewer opens on
it).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

from controller.errors import TestbedError
from experiments.output.record import RECORDING_NAME

__all__ = ["find_recordings", "view_command", "view", "add_view_parser", "cmd_view"]

FIRST = ("sweep.rrd", "compare.rrd")
"""Recordings opened first in a folder (the overlays of a sweep and of a comparison)."""


def find_recordings(paths: Sequence[Path]) -> list[Path]:
    """The .rrd files given: a file itself, or every .rrd under a folder (recursively; the
    FIRST names before the rest, each group sorted), temporary files excluded.

    Raises:
        TestbedError: a path does not exist, is neither a folder nor a .rrd, or no recording
            is found.
    """
    found: list[Path] = []
    for p in map(Path, paths):
        if p.is_file() and p.suffix == ".rrd":
            found.append(p)
        elif p.is_dir():
            files = sorted(f for f in p.rglob("*.rrd") if not f.name.startswith("."))
            found.extend(sorted(files, key=lambda f: (f.name not in FIRST or f.parent != p)))
        elif not p.exists():
            raise TestbedError(f"{p}: no such file or folder")
        else:
            raise TestbedError(f"{p}: not a .rrd recording or a folder")
    if not found:
        where = ", ".join(str(p) for p in paths)
        raise TestbedError(
            f"{where}: no {RECORDING_NAME} (or other .rrd) found; run folders get one unless "
            "--no-record was given"
        )
    return list(dict.fromkeys(found))


DEFAULT_BIND = "127.0.0.1"
"""The address the viewer's server listens on: the loopback only (rerun's own default is
0.0.0.0, every interface, which would let anyone on the network read the recording)."""


def view_command(paths: Sequence[Path], bind: str = DEFAULT_BIND) -> list[str]:
    """The command that opens the rerun viewer on the recordings found in paths, its server
    bound to bind."""
    return [sys.executable, "-m", "rerun", "--bind", bind,
            *(str(f) for f in find_recordings(paths))]  # fmt: skip


def view(paths: list[Path], dry_run: bool = False, bind: str = DEFAULT_BIND) -> int:
    """Open the rerun viewer on the recordings found in paths.

    With dry_run the command is printed and not run. Returns the viewer's exit status.
    """
    import ipaddress

    try:
        ipaddress.ip_address(bind)
    except ValueError:
        raise TestbedError(f"--bind {bind!r}: expected an IP address such as 127.0.0.1 or "
                           "0.0.0.0") from None  # fmt: skip
    cmd = view_command(paths, bind)
    if dry_run:
        print(" ".join(cmd))
        return 0
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                 or os.environ.get("WAYLAND_DISPLAY")):
        from controller.errors import EnvironmentProblem

        raise EnvironmentProblem(
            "no display to open the rerun viewer on (DISPLAY and WAYLAND_DISPLAY are unset): "
            "run it on a desktop, under xvfb-run -a, or print its command with --print"
        )
    try:
        return subprocess.run(cmd, check=False).returncode
    except OSError as exc:
        raise TestbedError(f"cannot start the rerun viewer: {exc}") from None


def cmd_view(args: argparse.Namespace) -> int:
    """``asc-testbed view PATH... [--print]``."""
    return view([Path(p) for p in args.paths], dry_run=args.print, bind=args.bind)


def add_view_parser(sub) -> None:
    """Register the ``view`` subcommand on an argparse subparsers object."""
    sv = sub.add_parser("view", help="open the rerun viewer on a run or a sweep folder")
    sv.add_argument("paths", nargs="+", help="run folder, sweep folder or .rrd file")
    sv.add_argument("--print", action="store_true", help="only print the viewer command")
    sv.add_argument("--bind", default=DEFAULT_BIND, metavar="IP",
                    help="address of the viewer's server (default 127.0.0.1, the loopback "
                    "only; 0.0.0.0 listens on every interface)")  # fmt: skip
    sv.set_defaults(func=cmd_view)
