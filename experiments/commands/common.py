"""What the commands share: the scenario arguments, executor options, output folders.

Every command module registers itself with ``add_parser(subparsers)`` (which sets
``func``) and runs with ``run(args) -> exit status``; :mod:`experiments.cli` only parses and
dispatches.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from controller.errors import ScenarioError, TestbedError
from controller.params import Scenario
from controller.scenario import load_scenario
from experiments.commands.sweep_spec import MAX_RUNS, check_max_runs  # (re-exported)

__all__ = [
    "add_scenario_args", "scenario_from_args", "add_exec_args", "check_workers",
    "add_record_args", "add_timeseries_args", "add_video_args", "prepare_video",
    "early_video_backend", "MAX_RUNS",
    "check_max_runs",
]


def add_scenario_args(p: argparse.ArgumentParser, what: str = "scenario TOML") -> None:
    """SCENARIO (optional positional) and repeatable --set SECTION.KEY=VALUE."""
    p.add_argument("scenario", nargs="?", help=f"{what} (default: the paper scenario)")
    p.add_argument(
        "--set",
        action="append",
        metavar="SECTION.KEY=VALUE",
        help="override one key (TOML value syntax; repeatable)",
    )


def scenario_from_args(args: argparse.Namespace, mechanism: bool = False) -> Scenario:
    """Load SCENARIO (or the embedded paper scenario) with the --set overrides
    (load_scenario also checks that the planned motion stays in both arms' workspaces).

    A scenario with system.mjcf (a mechanism of the user's, docs/mechanisms.md) is refused
    unless the command takes one (mechanism=True); then its file and plan are checked."""
    text, source = None, "<paper scenario>"
    if args.scenario is not None:
        from experiments.output.folders import read_text

        s = str(args.scenario)
        if not Path(s).exists() and s.rstrip().endswith(("]", "}")) and args.set:
            raise ScenarioError(
                f"{s}: no such scenario file; it looks like the end of a list that the shell "
                f"split off an --set at a space: quote the whole option, e.g. "
                f"--set 'control.window=[2.7, 3.4]'"
            )
        text = read_text(args.scenario, "scenario")
        source = str(Path(args.scenario))
    scn = load_scenario(text, source, args.set or [])
    if scn.system.mjcf is not None:
        if not mechanism:
            refuse_mechanism(scn, source, getattr(args, "command", None) or "this command")
        from experiments.mechanism.model import check_scenario

        try:
            check_scenario(scn)
        except ScenarioError as exc:
            raise ScenarioError(f"{source}: {exc}") from None
    return scn


def refuse_mechanism(scn: Scenario, source: str, command: str) -> None:
    """ScenarioError (one line, exit 2) for a scenario with system.mjcf in a command that does
    not take a mechanism of the user's yet (docs/mechanisms.md)."""
    if scn.system.mjcf is not None:
        raise ScenarioError(
            f"{source}: system.mjcf: {command} does not take a mechanism of your own yet; "
            "asc, plan, run, sweep, compare, robustness and map do (docs/mechanisms.md)"
        )


def add_exec_args(p: argparse.ArgumentParser, max_runs: bool = True) -> None:
    """--workers, --force, --quiet (and --max-runs) of the commands that run many MuJoCo
    runs."""
    p.set_defaults(resumable=True)  # a study engine command: an interruption can be resumed
    p.add_argument("--workers", type=int,
                   help="processes or threads (default: one per core)")  # fmt: skip
    p.add_argument("--executor", choices=("auto", "process", "thread"), default="auto",
                   help="N workers as a process pool or as threads in this process (auto, "
                   "the default: threads where every run is a built-in method, else "
                   "processes; C controllers always run in worker processes)")
    p.add_argument("--force", action="store_true", help="redo runs that are complete")
    p.add_argument("--retry-failed", action="store_true",
                   help="run again the runs that failed or whose worker died (default: kept "
                   "as results)")  # fmt: skip
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress (a bar on a terminal, else a line every 10 s)")
    if max_runs:
        p.add_argument("--max-runs", type=int, default=MAX_RUNS, metavar="N",
                       help=f"refuse a study of more than N runs before any work (default "
                            f"{MAX_RUNS})")  # fmt: skip



def add_record_args(p: argparse.ArgumentParser) -> None:
    """--no-record: skip the rerun recording that every run folder gets by default."""
    p.add_argument("--no-record", action="store_true", help="no rerun recording (recording.rrd)")


def add_timeseries_args(p: argparse.ArgumentParser) -> None:
    """--no-timeseries: a study's run folders without timeseries.csv (a 10 s run's is
    7.8 MB: 78 GB for 10,000 runs); summaries, tables and verdicts are unchanged."""
    p.add_argument("--no-timeseries", action="store_true",
                   help="no timeseries.csv in the run folders (a large study: 7.8 MB a "
                        "10 s run); summaries and verdicts are computed from every step "
                        "either way")  # fmt: skip


def add_video_args(p: argparse.ArgumentParser) -> None:
    """--video: MuJoCo's frames of each run as DIR/video.mp4 (off by default)."""
    p.add_argument(
        "--video", action="store_true",
        help="also render each run to video.mp4 (offscreen OpenGL, MUJOCO_GL=egl by default)",
    )


def prepare_video(args: argparse.Namespace) -> bool:
    """For --video: pick the OpenGL backend and check it renders, before any run starts
    (TestbedError, one line, if not). Returns whether video was asked for."""
    if not getattr(args, "video", False):
        return False
    from experiments.output.video import check_video_backend, prepare

    prepare()
    check_video_backend()
    return True


def early_video_backend(args: argparse.Namespace) -> None:
    """For --video: MUJOCO_GL=egl (unless set) before anything imports mujoco (it picks its
    OpenGL backend then), e.g. a scenario's mechanism loaded by scenario_from_args."""
    if getattr(args, "video", False):
        from experiments.output.video import prepare

        prepare()


def check_workers(args: argparse.Namespace) -> None:
    """--workers must be at least 1 (TestbedError otherwise); --executor becomes the study
    engine's default (experiments.commands.study.set_default_executor)."""
    if getattr(args, "workers", None) is not None and args.workers < 1:
        raise TestbedError(f"--workers must be >= 1, got {args.workers}")
    from experiments.commands.study import set_default_executor

    set_default_executor(getattr(args, "executor", None) or "auto")
