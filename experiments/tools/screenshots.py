"""Screenshots of the real rerun viewer, and a load check of recordings in it.

The viewer (``rerun --renderer vulkan --window-size WxH``) runs in a virtual X display
(``xvfb-run``, software Vulkan from Mesa's lavapipe) and is driven through rerun's
:class:`rerun.experimental.ViewerClient`: open a recording, wait until it is loaded, move the
time cursor (the blueprint cannot: rerun 0.41's TimePanel has no cursor position), save a
screenshot, and read the viewer's own log.

    python -m experiments.tools.screenshots --out docs/figures [--work out/screenshots]

writes ``viewer_run.png`` (the paper run), ``viewer_sweep.png`` (the default sweep's overlay)
and ``viewer_compare.png`` (the compare overlay), each at the planned ASC; ``make screenshots``
runs it under ``xvfb-run``. It needs Debian's ``xvfb xauth mesa-vulkan-drivers``; without
them :func:`missing_tools` names the install line.
"""

from __future__ import annotations

import argparse
import os
import shutil
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

__all__ = [
    "INSTALL", "missing_tools", "Viewer", "BENIGN", "viewer_problems", "make_screenshots",
]

INSTALL = "apt-get install -y xvfb xauth mesa-vulkan-drivers"
"""The one install line for the virtual display and the software Vulkan renderer."""

WINDOW = (1600, 1000)
"""Viewer window size, px."""

BENIGN = (
    "running the Rerun Viewer inside a Docker container",
    "Software rasterizer detected",
    "XSETTINGS",
    "XRandR reported",
    "Failed to parse locale",
    "XDG_RUNTIME_DIR",
    "Guessed window scale factor",
)
"""Viewer log messages (WARN) that describe this machine, not the recording."""


def missing_tools() -> list[str]:
    """What the screenshots need and this machine lacks (empty: all there)."""
    out = []
    if shutil.which("xvfb-run") is None:
        out.append("xvfb-run (Debian package xvfb)")
    if shutil.which("xauth") is None:
        out.append("xauth")
    icd = Path("/usr/share/vulkan/icd.d")
    if not (icd.is_dir() and any("lvp" in p.name for p in icd.iterdir())):
        out.append("the lavapipe Vulkan driver (Debian package mesa-vulkan-drivers)")
    return out


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Viewer:
    """A rerun viewer process on the current DISPLAY, driven by a ViewerClient."""

    size: tuple[int, int] = WINDOW
    proc: subprocess.Popen | None = field(default=None, init=False)
    client: object | None = field(default=None, init=False)

    def __enter__(self) -> Viewer:
        from rerun.experimental import ViewerClient

        port = _free_port()
        exe = Path(sys.executable).with_name("rerun")
        size = f"{self.size[0]}x{self.size[1]}"
        cmd = [str(exe) if exe.exists() else "rerun", "--renderer", "vulkan", "--window-size",
               size, "--bind", "127.0.0.1", "--port", str(port),
               "--hide-welcome-screen"]  # fmt: skip (its server on the loopback only, as view's)
        self.proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        url = f"rerun+http://127.0.0.1:{port}/proxy"
        deadline = time.monotonic() + 60.0
        while True:
            try:
                self.client = ViewerClient.connect(url)
                self.client.get_state()
                break
            except Exception:  # noqa: BLE001 - not listening yet
                if self.proc.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError(
                        f"the rerun viewer did not start ({' '.join(cmd)})"
                    ) from None
                time.sleep(0.25)
        return self

    def __exit__(self, *exc) -> None:
        if self.proc is not None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()

    def load(self, rrd: Path, timeout: float = 60.0):
        """Open rrd and wait until its timeline is known and the data stopped arriving;
        returns the recording's state (rerun.experimental.Recording)."""
        res = self.client.open(str(Path(rrd).resolve()))
        store = res.store_ids[0]
        deadline = time.monotonic() + timeout
        last, stable = None, 0
        while time.monotonic() < deadline:
            rec = next((r for r in self.client.get_state().recordings if r.store_id == store),
                       None)  # fmt: skip
            ends = None if rec is None else [(t.name, t.end) for t in rec.timelines]
            stable = stable + 1 if ends and ends == last else 0
            if stable >= 4:
                return rec
            last = ends
            time.sleep(0.25)
        raise RuntimeError(f"{rrd}: not loaded in the viewer within {timeout:g} s")

    def screenshot(self, path: Path, t: float | None = None) -> Path:
        """Pause the time cursor at t (s; None: leave it) and save the window as PNG."""
        if t is not None:
            self.client.set_time("time", duration=float(t), play_state="paused")
            time.sleep(1.5)  # a few frames of the software renderer
        self.client.save_screenshot(str(path))
        return Path(path)

    def close_all(self) -> None:
        self.client.close("all")

    def logs(self) -> list:
        return list(self.client.get_logs())


def viewer_problems(logs) -> list[str]:
    """The viewer's ERROR messages, and WARN messages that are not about this machine."""
    out = []
    for e in logs:
        if e.level == "ERROR" or (e.level == "WARN" and not any(b in e.message for b in BENIGN)):
            out.append(f"{e.level} {e.target}: {e.message}")
    return out


def _recordings(work: Path) -> dict[str, tuple[Path, float]]:
    """The paper run, the default sweep and a comparison, each as (recording, ASC time)."""
    from controller.params import Scenario
    from experiments.commands.compare import compare
    from experiments.commands.sweep import run_sweep
    from experiments.commands.sweep_spec import default_sweep
    from experiments.output.folders import write_outputs
    from experiments.sim.simulate import run_mujoco

    scn = Scenario()
    run = run_mujoco(scn)
    write_outputs(run, work / "paper", name="paper run")
    t_asc = run.t_asc[0]
    run_sweep(default_sweep(), work / "sweep", progress=False, figures=False)
    compare(scn, work / "compare", progress=False)
    return {
        "viewer_run.png": (work / "paper" / "recording.rrd", t_asc),
        "viewer_sweep.png": (work / "sweep" / "sweep.rrd", t_asc),
        "viewer_compare.png": (work / "compare" / "compare.rrd", t_asc),
    }


def make_screenshots(out: Path, work: Path) -> list[Path]:
    """Write the three screenshots into out (recordings made in work); raises on a viewer
    problem (viewer_problems)."""
    out.mkdir(parents=True, exist_ok=True)
    shots = _recordings(work)
    paths = []
    with Viewer() as v:
        for name, (rrd, t) in shots.items():
            v.load(rrd)
            paths.append(v.screenshot(out / name, t))
            v.close_all()
        problems = viewer_problems(v.logs())
    if problems:
        raise RuntimeError("the viewer reported problems:\n" + "\n".join(problems))
    return paths


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("docs/figures"))
    ap.add_argument("--work", type=Path, default=Path("out/screenshots"))
    args = ap.parse_args(argv)
    missing = missing_tools()
    if missing:
        print(f"error: screenshots need {', '.join(missing)}: {INSTALL}", file=sys.stderr)
        return 2
    if not os.environ.get("DISPLAY"):
        print("error: no DISPLAY: run under xvfb-run (make screenshots does)", file=sys.stderr)
        return 2
    for p in make_screenshots(args.out, args.work):
        print(p)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
