"""Pictures of the motion: MuJoCo's own frames of a run as an MP4, and a frame strip (PNG).

The frames are rendered offscreen by :class:`mujoco.Renderer` from the scene of the run's
model (experiments.sim.model.scene_xml: the arms, the object, base plates, joint cylinders,
the wrists, a ghost of the planned object pose, a fixed camera "front"), at the run's
recorded states: one frame per 1/fps s of simulated time (the sample nearest to it), so the
video plays in real time. Each frame carries the time, the neighbourhood flag and |P − P*|.
Nothing is simulated here: the states are the result's.

Written with imageio's PyAV plugin (libx264, yuv420p): PyAV's wheels bring their own FFmpeg
libraries, so an MP4 needs nothing beyond pip (mediapy, the other candidate, calls an
``ffmpeg`` executable that a CI machine with only Python does not have).

Offscreen OpenGL: MuJoCo picks its backend from ``MUJOCO_GL`` when it is imported;
:func:`prepare` sets ``MUJOCO_GL=egl`` (if unset) before that, and
:func:`check_video_backend` makes one tiny context, so a machine without a working backend
fails with one line before a run starts.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from controller.errors import TestbedError
from controller.result import RunResult

__all__ = [
    "VIDEO_NAME", "FPS", "SIZE", "prepare", "check_video_backend", "write_video", "frame_strip",
]

VIDEO_NAME = "video.mp4"
FPS = 30
"""Frames per second of simulated time (real time)."""
SIZE = (640, 360)
"""Frame width, height, px (16:9, even for yuv420p)."""


def prepare() -> None:
    """Choose EGL (headless) as MuJoCo's OpenGL backend unless MUJOCO_GL is set; call before
    mujoco is imported (the CLI does, for --video)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])


def check_video_backend() -> None:
    """Raise TestbedError (one line) unless an offscreen frame can be rendered and encoded."""
    try:
        import imageio.v3  # noqa: F401
        from imageio.plugins.pyav import PyAVPlugin  # noqa: F401
    except ImportError as exc:
        raise TestbedError(f"--video needs imageio and av (PyAV): {exc}") from None
    try:
        import mujoco  # picks the backend now; a missing library can fail here already

        model = mujoco.MjModel.from_xml_string(
            "<mujoco><worldbody><geom type='sphere' size='0.1'/></worldbody></mujoco>"
        )
        with mujoco.Renderer(model, 16, 16) as r:
            r.update_scene(mujoco.MjData(model))
            r.render()
    except Exception as exc:  # noqa: BLE001 - any failure of the GL stack is the same answer
        gl = os.environ.get("MUJOCO_GL", "(unset)")
        why = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise TestbedError(
            f"--video: no OpenGL backend for offscreen rendering (MUJOCO_GL={gl}): {why}"
        ) from None


class _Frames:
    """Renders the states of one run from its scene's fixed camera."""

    def __init__(self, result: RunResult, size: tuple[int, int]):
        import mujoco

        from experiments.sim.model import QPOS_NAMES, build_scene

        self.mujoco = mujoco
        self.result = result
        self.model = build_scene(result.scenario)
        self.data = mujoco.MjData(self.model)
        self.qadr = [int(self.model.joint(n).qposadr[0]) for n in QPOS_NAMES]
        self.mocap = int(self.model.body("object_planned").mocapid[0])
        self._frame_camera()
        self.renderer = mujoco.Renderer(self.model, size[1], size[0])
        self.pose = result.planned()[0]
        self.dev = result.path_deviation()

    def _frame_camera(self) -> None:
        """Move the fixed camera "front" so that it frames everything this run covers (the
        planned motion and the actual one, sag included); it stays put during the video."""
        from controller.kinematics import joint_positions
        from experiments.sim.model import camera_pose

        r = self.result
        pts = [v.reshape(-1, 2) for v in joint_positions(r.scenario.system, r.q).values()]
        xy = np.concatenate([*pts, r.planned()[0][:, :2]])
        xy = xy[np.all(np.isfinite(xy), axis=1) & (np.abs(xy) < 5.0).all(axis=1)]
        if xy.size:
            (x0, y0), (x1, y1) = xy.min(axis=0) - 0.08, xy.max(axis=0) + 0.08
            cam = self.model.camera("front")
            cx, cy, dist = camera_pose((x0, x1, y0, y1), float(cam.fovy[0]))
            self.model.cam_pos[cam.id] = (cx, cy, dist)

    def close(self) -> None:
        self.renderer.close()

    def frame(self, i: int) -> np.ndarray:
        """The picture of sample i with its caption, (h, w, 3) uint8."""
        m, d, mj = self.model, self.data, self.mujoco
        d.qpos[self.qadr] = self.result.q[i]
        x, y, th = self.pose[i]
        d.mocap_pos[self.mocap] = (x, y, 0.0)
        d.mocap_quat[self.mocap] = (np.cos(th / 2), 0.0, 0.0, np.sin(th / 2))
        mj.mj_kinematics(m, d)
        mj.mj_camlight(m, d)
        self.renderer.update_scene(d, camera="front")
        flags = self.renderer.scene.flags  # software GL: shadows and reflections cost 3.5x
        flags[mj.mjtRndFlag.mjRND_SHADOW] = flags[mj.mjtRndFlag.mjRND_REFLECTION] = False
        return _caption(self.renderer.render(), self._text(i))

    def _text(self, i: int) -> list[str]:
        r = self.result
        inside = "inside" if r.in_window[i] else "outside"
        return [
            f"t = {r.t[i]:6.3f} s    neighbourhood: {inside}",
            f"|P - P*| = {1e3 * self.dev[i]:6.1f} mm    (grey: planned pose)",
        ]


def _caption(img: np.ndarray, lines: Sequence[str]) -> np.ndarray:
    from PIL import Image, ImageDraw, ImageFont

    im = Image.fromarray(img)
    draw = ImageDraw.Draw(im, "RGBA")
    size = max(12, img.shape[0] // 18)
    try:
        font = ImageFont.load_default(size=size)
    except TypeError:  # Pillow without FreeType: the fixed bitmap font
        font = ImageFont.load_default()
    pad = size // 2
    h = len(lines) * (size + 4) + pad
    w = max(draw.textlength(s, font=font) for s in lines) + 2 * pad
    draw.rectangle([0, 0, w, h], fill=(255, 255, 255, 200))
    for k, s in enumerate(lines):
        draw.text((pad, pad // 2 + k * (size + 4)), s, fill=(20, 20, 20, 255), font=font)
    return np.asarray(im)


def frame_indices(t: np.ndarray, fps: float) -> np.ndarray:
    """The sample nearest to each frame time 0, 1/fps, ... <= t[-1]."""
    if t.size == 0:
        return np.zeros(0, dtype=int)
    ft = np.arange(int(np.floor(t[-1] * fps + 1e-9)) + 1) / fps
    k = np.clip(np.searchsorted(t, ft), 1, max(1, t.size - 1))
    k = np.where(np.abs(t[k - 1] - ft) <= np.abs(t[np.minimum(k, t.size - 1)] - ft), k - 1, k)
    return np.minimum(k, t.size - 1)


def write_video(
    result: RunResult, path: Path, *, fps: int = FPS, size: tuple[int, int] = SIZE
) -> Path:
    """Render the run to an MP4 at path (written under a temporary name, then renamed)."""
    import imageio.v3 as iio

    path = Path(path)
    from experiments.output.atomic import atomic_path

    frames = _Frames(result, size)
    try:
        with atomic_path(path, ".mp4") as tmp, iio.imopen(tmp, "w", plugin="pyav") as out:
            out.init_video_stream("libx264", fps=fps, pixel_format="yuv420p")
            for i in frame_indices(result.t, fps):
                out.write_frame(frames.frame(int(i)))
    finally:
        frames.close()
    return path


def frame_strip(
    result: RunResult, times: Sequence[float], path: Path, *, size: tuple[int, int] = (480, 270)
) -> Path:
    """A PNG of the frames nearest to times, side by side (the README's picture)."""
    from PIL import Image

    frames = _Frames(result, size)
    try:
        k = [int(np.argmin(np.abs(result.t - t))) for t in times]
        img = np.concatenate([frames.frame(i) for i in k], axis=1)
    finally:
        frames.close()
    Image.fromarray(img).save(path)
    return Path(path)
