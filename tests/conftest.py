"""Shared fixtures: seeded random reachable states of the closed chain.

MUJOCO_GL is set to egl (unless set) before anything imports mujoco, which picks its
offscreen OpenGL backend at import: the video tests render headless. ASC_TESTBED_CACHE (the
solved passages of method "optimal", the LQR gains) points to a fresh temporary folder for the
session, so the tests solve every passage themselves and leave the user's cache alone, or to
the folder ASC_TESTBED_TEST_SOLVES names (``make test``: the solves of the last session whose
controller sources were the same, as numba keeps its compiled kernels). The
pytest-xdist workers share the folder of the process that started them (they inherit its
environment): a passage solved by one worker is a hit for the other, as in one process.

The tests are run slowest first (:data:`SLOW_FIRST`, :func:`pytest_collection_modifyitems`)
and handed to the xdist workers one at a time (``--maxschedchunk 1``, :func:`pytest_configure`,
unless given): xdist's default first chunk is a quarter of the suite per worker, which put
every slow test on one worker (measured 502 against 275 CPU-s); one at a time, each long test
goes to the worker that is free, and no long test starts last. The second worker starts
with two tests that need no compiled kernel (:data:`KERNEL_FREE`).
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile

os.environ.setdefault("MUJOCO_GL", "egl")
_OWNER = "ASC_TESTBED_TEST_CACHE_OWNER"
"""Set by the process that made the session's cache folder (its pid), inherited by workers."""
_KEPT = "ASC_TESTBED_TEST_SOLVES"
"""A folder that keeps the session's solves for the next session (``make test`` sets it, like
numba's cache of the kernels; a plain ``pytest`` starts from an empty folder). The entries are
keyed by the controller package's sources (controller/disk_cache.py), so an edit of any of
them solves again; tests/test_disk_cache.py checks a fresh solve against a cached one."""
if not (os.environ.get("PYTEST_XDIST_WORKER") and os.environ.get(_OWNER)
        and os.environ.get("ASC_TESTBED_CACHE")):  # fmt: skip
    if os.environ.get(_KEPT):
        os.makedirs(os.environ[_KEPT], exist_ok=True)
        os.environ["ASC_TESTBED_CACHE"] = os.environ[_KEPT]
    else:
        os.environ["ASC_TESTBED_CACHE"] = tempfile.mkdtemp(prefix="asc-testbed-test-cache-")
        atexit.register(shutil.rmtree, os.environ["ASC_TESTBED_CACHE"], True)
    os.environ[_OWNER] = str(os.getpid())

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from controller.errors import KinematicsError  # noqa: E402
from controller.kinematics import object_to_joints  # noqa: E402
from controller.params import PAPER_START, SystemParams, TrajectoryParams  # noqa: E402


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


def from_time(t0: float, duration: float = 1.2) -> list[str]:
    """Overrides of the paper motion from t0 on, as a motion of its own: the same path started
    at its pose at t0 (an ASC of the paper motion at t_a falls at t_a − t0). Tests that use
    the same (t0, duration) share their passages of method "optimal" (one IPOPT solve)."""
    start = np.array(PAPER_START) + t0 * np.array(TrajectoryParams().velocity)
    return [f"trajectory.start={start.tolist()}", f"trajectory.duration={duration}"]


@pytest.fixture
def paper_sys() -> SystemParams:
    return SystemParams()


@pytest.fixture
def states(paper_sys):
    return random_states(paper_sys, 25)


SLOW_FIRST = (
    "tests/test_compiled_methods.py::test_native_run_equals_the_python_callback",
    "tests/test_bench.py::test_bench_runs_across_the_asc_at_the_default_duration",
    "tests/test_optimal_lqr.py::test_torque_limit_is_planned_for",
    "tests/test_optimal_lqr.py::test_collocation_defect_shrinks",
    "tests/test_compiled_methods.py::test_compiled_method_equals_its_python_law",
    "tests/test_reproduce.py::test_reproduce_writes_the_table",
    "tests/test_optimal_lqr.py::test_both_methods_pass_the_asc_in_mujoco",
    "tests/test_optimal_lqr.py::test_passage_meets_the_dynamics",
    "tests/test_sets.py::test_map_command_writes_every_set",
    "tests/test_calibrate.py::test_quick_search_writes_every_combination",
    "tests/test_compiled_methods.py::test_native_clock_equals_the_python_clock",
    "tests/test_study_controllers.py",
    "tests/test_sweep.py",
    "tests/test_planner.py::test_compiled_planner_equals_the_python_loop",
    "tests/test_viewer.py",
    "tests/test_environment_faults.py::test_real_tiny_and_read_only_file_systems",
    "tests/test_mujoco_runs.py::test_open_loop_analytic_torques",
    "tests/test_robustness.py",
    "tests/test_grasp.py::test_strong_grasp_gives_the_weld_run",
    "tests/test_grasp.py::test_slip_onset_of_a_rising_internal_load_is_the_capacity",
    "tests/test_mechanism.py::test_commands_asc_and_run_take_a_mechanism",
    "tests/test_mechanism.py::test_mujoco_runs_of_the_paper_pair_by_the_numerical_route",
)
"""Node-id prefixes of the tests of more than about 5 s of CPU each (measured with -n 2,
docs/performance.md "The test suite"), slowest first; the rest keep their order after them."""


KERNEL_FREE = (
    "tests/test_optimal_lqr.py::test_collocation_defect_shrinks",
    "tests/test_optimal_lqr.py::test_passage_meets_the_dynamics_the_joins_and_the_deviation_bounds[L1-R1-R2]",
    "tests/test_optimal_lqr.py::test_passage_meets_the_dynamics_the_joins_and_the_deviation_bounds[beyond]",
    "tests/test_optimal_lqr.py::test_passage_meets_the_dynamics",
)
"""Node-id prefixes of slow tests that call no numba kernel (IPOPT solves and numpy), in
this order: they go third onwards. xdist hands the first two tests to the first worker and
the next two to the second, then the next pending test to whichever worker is free; the first
worker is busy with the two slowest tests, so on an empty kernel cache (a fresh clone, an
edit of controller/) the second worker solves these ~30 s of passages while the first
compiles the kernels (the law's ~33 s), instead of waiting on their compile locks
(controller/compiled/cache.py exclusive_compiles). Measured on a fresh clone with a timeline
plugin (docs/performance.md): with two of them, the second worker waited 19 s on the lock."""


def pytest_configure(config):
    if config.pluginmanager.hasplugin("xdist") and config.getoption("maxschedchunk") is None:
        config.option.maxschedchunk = 1


def pytest_collection_modifyitems(config, items):
    """Put the tests of :data:`SLOW_FIRST` first, in its order (stable otherwise). Every
    xdist worker collects the same order, which xdist requires."""

    def rank(item) -> int:
        for i, prefix in enumerate(SLOW_FIRST):
            if item.nodeid.startswith(prefix):
                return i
        return len(SLOW_FIRST)

    items.sort(key=rank)
    def free_rank(item) -> int:
        return next(i for i, p in enumerate(KERNEL_FREE) if item.nodeid.startswith(p))

    free = sorted((it for it in items if it.nodeid.startswith(KERNEL_FREE)), key=free_rank)
    for it in free:
        items.remove(it)
    items[2:2] = free
