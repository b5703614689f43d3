"""Shared fixtures: seeded random reachable states of the closed chain.

MUJOCO_GL is set to egl (unless set) before anything imports mujoco, which picks its
offscreen OpenGL backend at import: the video tests render headless. ASC_TESTBED_CACHE (the
solved passages of method "optimal") points to a fresh temporary folder for the session, so
the tests solve every passage themselves and leave the user's cache alone.
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ["ASC_TESTBED_CACHE"] = tempfile.mkdtemp(prefix="asc-testbed-test-cache-")
atexit.register(shutil.rmtree, os.environ["ASC_TESTBED_CACHE"], True)

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from controller.errors import KinematicsError  # noqa: E402
from controller.kinematics import object_to_joints  # noqa: E402
from controller.params import SystemParams  # noqa: E402


def random_states(sys: SystemParams, n: int, seed: int = 0, elbows=None):
    """n random consistent (q, dq, ddq) with both arms away from their singularities."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        pose = np.array([rng.uniform(-0.05, 0.55), rng.uniform(-0.1, 0.35), rng.uniform(-1, 1)])
        el = elbows or (int(rng.choice([-1, 1])), int(rng.choice([-1, 1])))
        try:
            q, dq, ddq = object_to_joints(
                sys, pose, rng.normal(0, 0.3, 3), rng.normal(0, 1.0, 3), el
            )
        except KinematicsError:
            continue
        if min(abs(np.sin(q[1])), abs(np.sin(q[4]))) < 0.2:
            continue
        out.append((q, dq, ddq, el))
    return out


@pytest.fixture
def paper_sys() -> SystemParams:
    return SystemParams()


@pytest.fixture
def states(paper_sys):
    return random_states(paper_sys, 25)
