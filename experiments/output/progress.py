"""Progress of a study's runs (and of their resolution) on stderr, with or without a terminal.

* stderr is a terminal: a tqdm bar (runs done / total, the last run and whether it passed);
* stderr is a file or a pipe (CI, nohup, a Dask worker's log): one line at most every
  ``INTERVAL_S`` seconds and one at the end::

      sweep: 380/1000 runs, 2 failed, 5m00s elapsed, ~8m10s remaining

  (the estimate from the runs done in this session; runs already complete in the folder
  count as done but not towards the rate);
* ``enabled=False`` (``--quiet``): nothing;
* ``final_line=False`` (the resolution of a study's runs): the end line only if a periodic
  line was printed (a quick resolution stays silent).

``ASC_TESTBED_PROGRESS_S`` overrides INTERVAL_S (tests, very long studies).
"""

from __future__ import annotations

import os
import sys
import time
from typing import TextIO

__all__ = ["INTERVAL_S", "Progress", "format_duration", "announce_compiles", "COMPILE_NOTICE"]

INTERVAL_S = 10.0
"""Seconds between two progress lines without a terminal."""


COMPILE_NOTICE = ("compiling the testbed's numba kernels: once after a fresh checkout or an "
                  "edit of their sources (~25-35 s; later runs load them in under a second)")
"""The line :func:`announce_compiles` prints (26.5 s for the first ``asc-testbed run`` on an
empty cache, 2026-12-25; docs/performance.md)."""

_announcing = False
_listener = None
ANNOUNCE_ENV = "ASC_TESTBED_ANNOUNCE_COMPILES"
"""Set to 1 by :func:`announce_compiles` once armed, so that a study's spawned worker
processes (which inherit the environment and the terminal) arm theirs too
(experiments.commands.study._worker_init)."""


def announce_compiles(stream: TextIO | None = None):
    """Print :data:`COMPILE_NOTICE` once on stream (stderr) when numba first compiles a
    kernel in this process (numba's ``numba:compile`` event: a compile, not a load from the
    cache), so a first run does not sit silent for half a minute. Only where stream is a
    terminal: captured or piped output (tests, CI logs, scripts reading stderr) stays as it
    was. Returns the listener it registered (once per process), else None."""
    global _announcing, _listener
    stream = sys.stderr if stream is None else stream
    if _announcing or not stream.isatty():
        return None
    try:
        from numba.core import event
    except ImportError:  # no numba: nothing is compiled
        return None

    class _Once(event.Listener):
        said = False

        def on_start(self, ev) -> None:
            if not self.said:
                self.said = True
                print(COMPILE_NOTICE, file=stream, flush=True)

        def on_end(self, ev) -> None:
            pass

    _listener = _Once()
    event.register("numba:compile", _listener)
    _announcing = True
    os.environ[ANNOUNCE_ENV] = "1"
    return _listener


def format_duration(s: float) -> str:
    """0.4 s -> '0.4s', 75 s -> '1m15s', 4000 s -> '1h06m40s'."""
    if s < 10:
        return f"{s:.1f}s"
    s = int(round(s))
    h, rem = divmod(s, 3600)
    m, sec = divmod(rem, 60)
    if h:
        return f"{h}h{m:02d}m{sec:02d}s"
    return f"{m}m{sec:02d}s" if m else f"{sec}s"


class Progress:
    """Counts runs and shows them (module text). Use as a context manager or call close()."""

    def __init__(self, total: int, desc: str, *, enabled: bool = True, initial: int = 0,
                 unit: str = "runs", final_line: bool = True,
                 stream: TextIO | None = None):  # fmt: skip
        self.total, self.desc, self.unit = int(total), desc, unit
        self.done, self.initial, self.failed = int(initial), int(initial), 0
        self.stream = stream or sys.stderr
        self.final_line = final_line
        self.t0 = time.monotonic()
        self._last = self.t0
        self._bar = None
        self._closed = False
        self._printed = False
        env = os.environ.get("ASC_TESTBED_PROGRESS_S")
        self.interval = float(env) if env else INTERVAL_S
        self.enabled = enabled
        if enabled and _isatty(self.stream):
            from tqdm import tqdm

            self._bar = tqdm(total=self.total, initial=self.done, desc=desc, unit=unit[:-1] or unit,
                             file=self.stream, dynamic_ncols=True)  # fmt: skip

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def update(self, n: int = 1, *, failed: bool = False, note: str = "") -> None:
        """n more done (failed: one of them failed); note: shown beside the bar."""
        self.done += n
        self.failed += int(failed)
        if self._bar is not None:
            self._bar.update(n)
            if note:
                self._bar.set_postfix_str(note)
            return
        now = time.monotonic()
        if self.enabled and now - self._last >= self.interval:
            self._last = now
            self._line(now)

    def line(self) -> str:
        """The current progress line (without a newline)."""
        now = time.monotonic()
        el = now - self.t0
        parts = [f"{self.desc}: {self.done}/{self.total} {self.unit}"]
        if self.failed:
            parts.append(f"{self.failed} failed")
        elif self.unit == "runs":
            parts.append("0 failed")
        parts.append(f"{format_duration(el)} elapsed")
        new = self.done - self.initial
        left = self.total - self.done
        if left > 0 and new > 0 and el > 0:
            parts.append(f"~{format_duration(left * el / new)} remaining")
        return ", ".join(parts)

    def _line(self, now: float) -> None:
        self._printed = True
        print(self.line(), file=self.stream, flush=True)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self._bar is not None:
            self._bar.close()
        elif self.enabled and (self.final_line or self._printed):
            self._line(time.monotonic())


def _isatty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False
