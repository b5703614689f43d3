"""Videos (experiments/output/video.py): MuJoCo's offscreen frames of a run as an MP4.

Skipped, with the reason, where no offscreen OpenGL backend loads (MUJOCO_GL=egl here).
The bad-backend path is tested in a subprocess with a backend that is not installed.
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from controller.errors import TestbedError
from controller.params import Scenario, TrajectoryParams
from experiments.cli import main
from experiments.output import video

try:
    video.check_video_backend()
    GL_ERROR = None
except TestbedError as exc:
    GL_ERROR = str(exc)
needs_gl = pytest.mark.skipif(GL_ERROR is not None, reason=f"no offscreen OpenGL: {GL_ERROR}")


def test_frame_indices_are_real_time():
    t = np.arange(0, 1.0001, 0.001)
    k = video.frame_indices(t, 30)
    assert k.size == 31  # 0, 1/30, ..., 1 s
    np.testing.assert_allclose(t[k], np.arange(31) / 30, atol=0.0005 + 1e-12)  # nearest sample


@needs_gl
def test_run_video_is_an_mp4_at_30_fps_with_captions(tmp_path):
    import imageio.v3 as iio

    out = tmp_path / "r"
    args = ["run", "--set", "trajectory.duration=0.5", "--video", "--quiet", "--no-record",
            "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    frames = iio.imread(out / "video.mp4", plugin="pyav")
    assert frames.shape == (16, 360, 640, 3)  # 0.5 s at 30 fps: 16 frames, 640 x 360
    meta = iio.immeta(out / "video.mp4", plugin="pyav")
    assert meta["fps"] == pytest.approx(30.0) and meta["codec"] == "h264"
    # the caption box (top left) is light, the scene is not uniform
    assert frames[0, 5:15, 5:100].mean() > 200 and frames[0].std() > 10
    assert not list(out.glob(".*tmp*"))


@needs_gl
def test_frame_strip_shows_the_states(tmp_path):
    from controller.planner import simulate

    scn = replace(Scenario(), trajectory=replace(TrajectoryParams(), duration=0.2))
    r = simulate(scn)
    p = video.frame_strip(r, [0.0, 0.1, 0.2], tmp_path / "strip.png", size=(320, 180))
    from PIL import Image

    img = np.asarray(Image.open(p))
    assert img.shape == (180, 960, 3)


def test_no_gl_backend_is_one_line_and_exit_2(tmp_path):
    """A backend that is not installed (osmesa here): one error line before any run."""
    env = {**os.environ, "MUJOCO_GL": "osmesa", "PYOPENGL_PLATFORM": "osmesa"}
    out = tmp_path / "r"
    code = ("import sys; from experiments.cli import main; "
            f"sys.exit(main(['run', '--video', '--quiet', '--out', {str(out)!r}]))")  # fmt: skip
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                       timeout=120)  # fmt: skip
    if p.returncode == 0:
        pytest.skip("osmesa is installed here: no missing backend to test")
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --video: no OpenGL backend"), lines
    assert "MUJOCO_GL=osmesa" in lines[0]
    assert not out.exists()
