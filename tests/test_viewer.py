"""The real rerun viewer opens every kind of recording the testbed writes without an error.

Runs the viewer in a virtual X display (xvfb-run, software Vulkan), driven through rerun's
ViewerClient (experiments/tools/screenshots.py); fails on an ERROR, or a WARN that is not
about this machine, in the viewer's own log. Skipped, with the reason, where the virtual
display or the renderer is not installed (CI machines have only Python and pip).
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess
import sys
import textwrap

import pytest

from experiments.tools.screenshots import INSTALL, missing_tools

MISSING = missing_tools()
pytestmark = pytest.mark.skipif(
    bool(MISSING), reason=f"needs {', '.join(MISSING)} ({INSTALL})"
)


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    """One recording of each kind: plan, run, sweep run, sweep overlay, compare overlay."""
    from controller.params import Scenario
    from controller.planner import simulate
    from experiments.commands.compare import compare
    from experiments.commands.sweep import run_sweep
    from experiments.commands.sweep_spec import build_sweep
    from experiments.output.folders import write_outputs
    from experiments.sim.simulate import run_mujoco

    w = tmp_path_factory.mktemp("viewer")
    scn = Scenario()
    short = dataclasses.replace(scn, trajectory=dataclasses.replace(scn.trajectory,
                                                                    duration=3.3))  # fmt: skip
    write_outputs(simulate(short), w / "plan")
    write_outputs(run_mujoco(short), w / "run")
    sweep = build_sweep(None, "<paper>", ["trajectory.duration=3.3"], [50.0, 80.0], [], {},
                        "<test sweep>")  # fmt: skip
    run_sweep(sweep, w / "sweep", workers=1, progress=False, figures=False)
    compare(short, w / "compare", methods=("paper", "redundant"))
    return {
        "plan": w / "plan" / "recording.rrd",
        "run": w / "run" / "recording.rrd",
        "sweep run": w / "sweep" / "F0star_50" / "recording.rrd",
        "sweep overlay": w / "sweep" / "sweep.rrd",
        "compare overlay": w / "compare" / "compare.rrd",
        "compare run": w / "compare" / "paper" / "recording.rrd",
    }


def test_every_recording_loads_in_the_viewer(recordings, tmp_path):
    for p in recordings.values():
        assert p.is_file(), p
    script = textwrap.dedent(f"""
        import sys
        from pathlib import Path
        from experiments.tools.screenshots import Viewer, viewer_problems
        files = {[str(p) for p in recordings.values()]!r}
        with Viewer(size=(800, 500)) as v:  # half the screenshots' size: a quarter of the
            # software renderer's work (~1.7 of the 2 cores at 1600 x 1000, beside the suite)
            for i, f in enumerate(files):
                rec = v.load(Path(f))
                assert [t.name for t in rec.timelines] == ["time"], (f, rec.timelines)
                shot = v.screenshot(Path({str(tmp_path)!r}) / f"{{i}}.png", 3.04)
                assert shot.stat().st_size > 20_000, f  # a drawn window, not a blank one
                v.close_all()
            problems = viewer_problems(v.logs())
        print("\\n".join(problems))
        sys.exit(1 if problems else 0)
    """)
    env = {**os.environ, "PYTHONPATH": os.getcwd()}
    p = subprocess.run(
        [shutil.which("xvfb-run"), "-a", "-s", "-screen 0 1600x1000x24", sys.executable, "-c",
         script], capture_output=True, text=True, timeout=600, env=env,
    )  # fmt: skip
    assert p.returncode == 0, f"viewer problems or failure:\n{p.stdout}\n{p.stderr[-3000:]}"


def test_view_listens_on_the_loopback_only(recordings):
    """`asc-testbed view` starts rerun's viewer with its server on 127.0.0.1 (rerun's own
    default is 0.0.0.0): every listening socket on its port is a loopback address."""
    import socket
    import time

    import psutil

    from experiments.commands.view import view_command

    with socket.socket() as s:  # a free port, so that no other viewer answers for ours
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    cmd = view_command([recordings["run"]])
    cmd.insert(3, f"--port={port}")
    proc = subprocess.Popen(["xvfb-run", "-a", "-s", "-screen 0 1024x768x24", *cmd],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)  # fmt: skip
    try:
        found = []
        deadline = time.monotonic() + 60
        while not found and time.monotonic() < deadline:
            found = [c.laddr.ip for c in psutil.net_connections("inet")
                     if c.status == psutil.CONN_LISTEN and c.laddr.port == port]  # fmt: skip
            time.sleep(0.5)
        assert found, f"the viewer did not listen on port {port} within 60 s"
        assert set(found) == {"127.0.0.1"}, found
    finally:
        os.killpg(proc.pid, 9)
        proc.wait(timeout=30)
