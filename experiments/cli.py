"""asc-testbed: MuJoCo validation testbed for two planar 3R arms near their ASCs.

    asc-testbed plan [SCENARIO.toml] [--set section.key=value ...] --out DIR
    asc-testbed run  [SCENARIO.toml] [--set ...] --out DIR
    asc-testbed asc  [SCENARIO.toml] [--set ...] [--json]
    asc-testbed sweep [SWEEP.toml] [--set ...] --out DIR [--workers N] [--scheduler ADDR] [--force]
    asc-testbed reproduce --out DIR
    asc-testbed view PATH [PATH ...] [--print]
    asc-testbed bench [--json] [--repeat N] [--scaling]
    asc-testbed compare [SCENARIO.toml] [--set ...] --out DIR
    asc-testbed robustness [ROBUSTNESS.toml] [--set ...] --out DIR [--workers N]
    asc-testbed sets [SCENARIO.toml] [--set ...] --out DIR [--methods paper] [--redundant]
    asc-testbed map  [SCENARIO.toml] [--set ...] [--actuated SET | --all] --out DIR
    asc-testbed new-controller DIR [--lang python|c]
    asc-testbed build-controller FILE.c [-o LIB.so]

Bad input exits with status 2 and one line ``error: ...``; a run that does not complete
writes its summary with completed = false and exits with status 1.

This module only parses and dispatches: each command lives in experiments/commands/ and
registers its own arguments (``add_*_parser``), setting ``func``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from controller.errors import (
    EXIT_BAD_INPUT,
    EXIT_ENVIRONMENT,
    EnvironmentProblem,
    TestbedError,
    environment_line,
)
from experiments.commands.asc import add_asc_parser
from experiments.commands.bench import add_bench_parser
from experiments.commands.build_controller import add_build_controller_parser
from experiments.commands.compare import add_compare_parser
from experiments.commands.maps import add_map_parser
from experiments.commands.new_controller import add_new_controller_parser
from experiments.commands.reproduce import add_reproduce_parser
from experiments.commands.robustness import add_robustness_parser
from experiments.commands.run import add_plan_parser, add_run_parser
from experiments.commands.sets import add_sets_parser
from experiments.commands.sweep import add_sweep_parser
from experiments.commands.view import add_view_parser

__all__ = ["main", "build_parser"]

COMMANDS = (
    add_plan_parser, add_run_parser, add_asc_parser, add_sweep_parser, add_reproduce_parser,
    add_view_parser, add_bench_parser, add_compare_parser, add_robustness_parser,
    add_sets_parser, add_map_parser, add_new_controller_parser, add_build_controller_parser,
)
"""The subcommands, in the order of the help text."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, status 2, as for every bad input
        print(f"error: {message}", file=sys.stderr)
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    """The whole command line (also the source of docs/cli.md)."""
    p = _Parser(prog="asc-testbed", description=__doc__.split("\n\n")[0])
    p.add_argument("--version", action="version", version=f"asc-testbed {_version()}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for add in COMMANDS:
        add(sub)
    for sp in sub.choices.values():  # -q/--quiet on every command
        if not any("--quiet" in a.option_strings for a in sp._actions):
            sp.add_argument("-q", "--quiet", action="store_true",
                            help="no progress lines or notes (errors and results only)")
    return p


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("asc-testbed")
    except PackageNotFoundError:
        return "unknown"


class Interrupted(KeyboardInterrupt):
    """SIGTERM or SIGINT arrived (raised by the handlers :func:`main` installs)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _raise_interrupted(signum, _frame) -> None:
    raise Interrupted(signum)


def _interrupted_line(args: argparse.Namespace, argv: list[str], signum: int) -> str:
    import shlex
    import signal

    name = signal.Signals(signum).name
    out = getattr(args, "out", None)
    if getattr(args, "resumable", False):  # set by common.add_exec_args
        again = shlex.join(a for a in argv if a != "--force")  # --force would redo them all
        return (f"interrupted ({name}): the complete runs in {out} are kept (unfinished ones "
                f"only as removable .NAME.tmp-PID folders); resume with: asc-testbed {again}")
    return f"interrupted ({name}): {out or 'the output'} may be incomplete; run the command again"


def main(argv: Sequence[str] | None = None) -> int:
    """Parse, dispatch, map errors to exit codes (controller.errors.EXIT_*): 2 for bad input
    (one ``error:`` line), 3 for the environment (a full disk, a read-only or vanished folder),
    128 + signal for SIGINT (130) and SIGTERM (143), after the study engine has stopped its
    workers (experiments/commands/study.py)."""
    import signal

    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    np.seterr(all="ignore")
    if not getattr(args, "quiet", False):
        from experiments.output.progress import announce_compiles

        announce_compiles()  # on a terminal: a line when the kernels compile
    old = {s: signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGINT)}
    for s in old:
        signal.signal(s, _raise_interrupted)
    try:
        return args.func(args)
    except Interrupted as exc:
        print(_interrupted_line(args, argv, exc.signum), file=sys.stderr)
        return 128 + exc.signum
    except BrokenPipeError:  # the reader went away (| head): stop quietly, as cat does
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except EnvironmentProblem as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_ENVIRONMENT
    except TestbedError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:  # a full disk, a read-only or vanished output folder
        print(f"error: {environment_line(exc)}", file=sys.stderr)
        return EXIT_ENVIRONMENT
    except KeyboardInterrupt:
        print(_interrupted_line(args, argv, signal.SIGINT), file=sys.stderr)
        return 130
    finally:
        for s, h in old.items():
            signal.signal(s, h)


if __name__ == "__main__":
    raise SystemExit(main())
