"""``asc-testbed build-controller``: compile one C controller into a shared library.

    asc-testbed build-controller my_law.c [-o libmy_law.so] [--cc CC] [--cflags "..."]

Runs the system compiler (``--cc``, else ``$CC``, else ``cc``) as

    CC -O2 -shared -fPIC -I <asc_testbed.include_dir()> [CFLAGS] my_law.c -o libmy_law.so -lm

The default output is ``lib<stem>.so`` beside the source (where a scenario's relative
``control.controller = "libmy_law.so"`` finds it). No ``-ffast-math`` and no ``-march``: the
torques stay reproducible (IEEE arithmetic, no contracted multiply-adds on x86-64 by default).
A missing compiler or a failed compile is one ``error:`` line (exit 2) with the compiler's
first error line; the compiler's warnings of a successful build go to stderr.
"""

from __future__ import annotations

import argparse
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

from controller.errors import ControllerLoadError

__all__ = ["add_build_controller_parser", "cmd_build_controller", "build_controller",
           "compile_command", "default_output", "include_dir"]

BASE_FLAGS = ("-O2", "-shared", "-fPIC")


def default_output(source: Path) -> Path:
    """lib<stem>.so beside the source."""
    return source.parent / f"lib{source.stem}.so"


def compile_command(source: Path, output: Path, cc: str, cflags: tuple[str, ...] = ()) -> list[str]:
    """The compiler's argument list."""
    return [cc, *BASE_FLAGS, "-I", include_dir(), *cflags, str(source), "-o", str(output),
            "-lm"]  # fmt: skip


def include_dir() -> str:
    """asc_testbed.include_dir(): the folder of asc_controller.h (asc_testbed and experiments
    are installed side by side, so the relative path is the fallback where asc_testbed is not
    importable, e.g. an editable install made before it existed)."""
    try:
        import asc_testbed
    except ImportError:
        return str(Path(__file__).resolve().parents[2] / "asc_testbed" / "include")
    return asc_testbed.include_dir()


def _first_error(text: str) -> str:
    """The compiler's first error line (the linker's own line rather than collect2's)."""
    lines = [x.strip() for x in text.splitlines() if x.strip()]
    for x in lines:
        if "error" in x.lower() and not x.startswith("collect2"):
            return x
    return lines[0] if lines else "no message"


def build_controller(source: str | Path, output: str | Path | None = None,
                     cc: str | None = None, cflags: tuple[str, ...] = (),
                     quiet: bool = False) -> Path:  # fmt: skip
    """Compile source into a shared library; returns its path.

    Raises:
        ControllerLoadError: no source file, no compiler, or the compile failed (the message
            holds the compiler's first error line).
    """
    src = Path(source)
    if not src.is_file():
        raise ControllerLoadError(f"build-controller: no file {src}")
    out = default_output(src) if output is None else Path(output)
    compiler = cc or os.environ.get("CC") or "cc"
    exe = shutil.which(compiler)
    if exe is None:
        raise ControllerLoadError(
            f"build-controller: no C compiler {compiler!r} on PATH (install gcc or clang, or "
            "pass --cc)"
        )
    out.parent.mkdir(parents=True, exist_ok=True)
    cmd = compile_command(src, out, compiler, tuple(cflags))
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    except OSError as exc:
        raise ControllerLoadError(f"build-controller: cannot run {compiler}: {exc}") from None
    if proc.returncode != 0:
        first = _first_error(proc.stderr + proc.stdout)
        raise ControllerLoadError(f"build-controller: {compiler} failed on {src}: {first}")
    if proc.stderr.strip() and not quiet:
        print(proc.stderr.rstrip(), file=sys.stderr)
    return out


def add_build_controller_parser(sub) -> None:
    """Register ``build-controller``."""
    p = sub.add_parser(
        "build-controller", help="compile a C controller (asc_controller.h) into a shared library"
    )
    p.add_argument("source", help="the C file")
    p.add_argument("-o", "--output", help="the library (default: lib<stem>.so beside the source)")
    p.add_argument("--cc", help="the C compiler (default: $CC, else cc)")
    p.add_argument("--cflags", default="",
                   help="extra compiler flags, one string (e.g. \"-Wall -DNDEBUG\")")  # fmt: skip
    p.set_defaults(func=cmd_build_controller)


def cmd_build_controller(args: argparse.Namespace) -> int:
    """Compile args.source; print the library's path."""
    out = build_controller(args.source, args.output, args.cc, tuple(shlex.split(args.cflags)))
    print(f"built {out}")
    return 0
