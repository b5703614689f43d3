"""The compiled kernel (controller/compiled/fast.py) against the vectorised reference of the law.

Reference: ASCLaw.evaluate_reference (numpy modules: PlannedMotion, right_arm_to_chain,
h0_coefficients, f0_raw/f0_bounded, paper_route_torques with M q̈ + h and Φ_qᵀ λ), which shares
no code with the kernel. Tolerance 1e-10 relative to the largest entry of each reference
array (measured worst ~1e-13); λ's scale for F0 because F0 is a component of λR, α's scale
for α̂ because α̂ corrects α.
"""

from __future__ import annotations

import ctypes
import zlib

import numpy as np
import pytest
from kernel_checks import close, outcome, outputs_close

from controller.actuation import NONREDUNDANT_SETS
from controller.compiled import fast
from controller.law import ASCLaw, threshold_windows
from controller.params import ControlParams, Scenario, SystemParams, TrajectoryParams
from controller.scenario import load_scenario
from experiments.sim.model import MEASURED_SIM
from experiments.sim.simulate import run_mujoco

pytestmark = pytest.mark.skipif(not fast.AVAILABLE, reason="numba not installed")

SCENARIOS = {
    "paper": Scenario(),
    "masses": Scenario(system=SystemParams(m1=0.7, m2=0.3, m3=0.9, I3=0.01)),
    "start_pose": Scenario(trajectory=TrajectoryParams(start=(0.1636, 0.0611, -0.05))),
    "left_elbow_down": Scenario(trajectory=TrajectoryParams(elbows=(-1, 1))),
    "gains_weights_F0": Scenario(
        control=ControlParams(kp=49.0, kd=14.0, weights=(2.0, 0.5, 1.0), F0_max=30.0)
    ),
    "explicit_window": Scenario(control=ControlParams(window=(2.64, 3.44))),
    "method_none": Scenario(control=ControlParams(method="none")),
}


def _times(law: ASCLaw, rng) -> np.ndarray:
    T = law.scenario.trajectory.duration
    ts = [rng.uniform(0.0, T, 80), [0.0, T]]
    for a, b in law.windows:  # inside, at the closed edges, just outside
        ts += [rng.uniform(a, b, 30), [a, b, a - 1e-6, b + 1e-6]]
    return np.concatenate(ts)


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_kernel_matches_the_vectorised_reference(name):
    law = ASCLaw(SCENARIOS[name])
    fl = fast.FastLaw(law)
    assert fl.supported
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    counts = {"ok": 0, "inside": 0, "raised": 0, "asc": 0}
    worst = [0.0]
    for t in _times(law, rng):
        qs, dqs, _ = law.plan.joints(np.asarray(t))
        for noise in (0.02, 0.3):
            thR = qs[3:6] + rng.normal(0.0, noise, 3)
            dthR = dqs[3:6] + rng.normal(0.0, 5 * noise, 3)
            if rng.uniform() < 0.15:
                thR[2] = 0.0  # exactly at the ASC sin θ3R = 0
                counts["asc"] += 1
            ref, ref_exc = outcome(law.evaluate_reference, t, thR, dthR)
            got, got_exc = outcome(fl.evaluate, t, thR, dthR)
            if ref_exc is not None:
                counts["raised"] += 1
                assert type(got_exc) is type(ref_exc), (t, ref_exc, got_exc)
                _, py_exc = outcome(law.evaluate, t, thR, dthR)
                assert str(got_exc) == str(py_exc)  # the message run_mujoco reports
                assert fl.status(t, thR, dthR) != fast.STATUS_OK
                continue
            assert got_exc is None, (t, got_exc)
            assert fl.status(t, thR, dthR) == fast.STATUS_OK
            counts["ok"] += 1
            counts["inside"] += ref.in_window
            outputs_close(got, ref)
            worst[0] = max(worst[0], np.abs(got.tau - ref.tau).max() / np.abs(ref.tau).max())
    print(name, counts, f"worst tau rel {worst[0]:.2e}")
    assert counts["ok"] > 100 and counts["raised"] > 5 and counts["asc"] > 10
    assert (counts["inside"] > 20) == (law.ctrl.method == "paper")


@pytest.mark.parametrize("S", [S.name for S in NONREDUNDANT_SETS])
def test_kernel_covers_every_set(S):
    """The general route (controller/internal_force.py) compiled: against the Python law
    (numpy's LAPACK QR; 1e-10) and the 9x9 reference route (1e-7: near an ASC the 9x9 solve
    loses digits the reduced one keeps); threshold windows, and the state window."""
    act = '["' + '","'.join(S.split("-")) + '"]'
    rng = np.random.default_rng(zlib.crc32(S.encode()))
    counts = {"ok": 0, "inside": 0, "raised": 0}
    for window in ("threshold", "state"):
        scn = load_scenario("", S, [f"control.actuated={act}", f'control.window="{window}"'])
        law = ASCLaw(scn)
        fl = fast.FastLaw(law)
        assert fl.supported
        T = scn.trajectory.duration
        ts = list(rng.uniform(0.0, T, 15))
        for a, b in threshold_windows(scn):
            ts += list(rng.uniform(a, b, 15))
        for t in ts:
            qs, dqs, _ = law.plan.joints(np.asarray(t))
            thR, dthR = qs[3:6] + rng.normal(0.0, 0.01, 3), dqs[3:6] + rng.normal(0.0, 0.1, 3)
            law.reset()
            py, py_exc = outcome(law.evaluate, t, thR, dthR)
            law.reset()
            fl.buf[fast.BUF_ACTIVE] = 0.0
            got, got_exc = outcome(fl.evaluate, t, thR, dthR)
            if py_exc is not None:
                counts["raised"] += 1
                assert str(got_exc) == str(py_exc)
                continue
            law.reset()
            ref, ref_exc = outcome(law.evaluate_reference, t, thR, dthR)
            assert got_exc is None and ref_exc is None, (got_exc, ref_exc)
            counts["ok"] += 1
            counts["inside"] += py.in_window
            assert got.in_window == py.in_window == ref.in_window
            for field in ("tau", "lam", "q", "dq", "ddq"):
                close(getattr(got, field), getattr(py, field))
                a, b = getattr(got, field), getattr(ref, field)
                assert np.abs(a - b).max() <= 1e-7 * np.abs(b).max(), field
            lam_scale = np.abs(py.lam).max()
            close(got.F0, py.F0, scale=max(abs(py.F0), lam_scale))
            assert abs(got.F0 - ref.F0) <= 1e-7 * max(abs(ref.F0), lam_scale)
            ah_scale = max(np.abs(py.alpha_hat).max(), np.abs(py.alpha).max())
            close(got.alpha_hat, py.alpha_hat, scale=ah_scale)
    assert counts["ok"] >= 25, counts
    crosses = bool(threshold_windows(load_scenario("", S, [f"control.actuated={act}"])))
    assert (counts["inside"] > 5) == crosses, counts


def test_unsupported_laws_fall_back_to_the_python_law():
    """A subclass that changes what the kernel mirrors runs the Python law (its answers
    exactly); the laws of controller/methods themselves, and "none" on a redundant set, are
    compiled (tests/test_compiled_methods.py)."""
    from controller.methods.switching import SwitchLaw

    class Custom(ASCLaw):
        def command(self, t, thR, dthR):
            return super().command(t, thR, dthR) * 0.5

    class CustomSwitch(SwitchLaw):
        pass

    redundant = ASCLaw(Scenario(control=ControlParams(actuated=("L1", "L2", "R1", "R2"),
                                                      method="none")))  # fmt: skip
    assert fast.FastLaw(redundant).supported
    switch = Scenario(control=ControlParams(method="switch"))
    assert fast.FastLaw(SwitchLaw(switch)).supported
    assert not fast.FastLaw(CustomSwitch(switch)).supported
    law = Custom(Scenario())
    fl = fast.FastLaw(law)
    assert not fl.supported
    qs, dqs, _ = law.plan.joints(np.asarray(1.0))
    got, ref = fl.evaluate(1.0, qs[3:6], dqs[3:6]), law.evaluate(1.0, qs[3:6], dqs[3:6])
    np.testing.assert_array_equal(got.tau, ref.tau)


def test_non_finite_state_is_reported_not_computed():
    law = ASCLaw(Scenario())
    fl = fast.FastLaw(law)
    assert fl.status(1.0, [0.1, 0.2, np.nan], [0.0, 0.0, 0.0]) == fast.STATUS_NOT_FINITE
    assert fl.status(1.0, [0.1, 0.2, 0.3], [0.0, np.inf, 0.0]) == fast.STATUS_NOT_FINITE


def test_state_check_codes():
    qpos, qvel = np.zeros(9), np.zeros(9)
    warn = np.zeros(16, np.int32)[1::2]  # the layout of MuJoCo's data.warning.number
    assert fast.state_check(qpos, qvel, warn, 6, 7, 2.0) == fast.CHECK_OK
    qpos[6:8] = 1.5, 1.5  # |P| = 2.12 m
    assert fast.state_check(qpos, qvel, warn, 6, 7, 2.0) == fast.CHECK_WORKSPACE
    warn[3] = 1
    assert fast.state_check(qpos, qvel, warn, 6, 7, 2.0) == fast.CHECK_WARNING
    qvel[2] = np.nan
    assert fast.state_check(qpos, qvel, warn, 6, 7, 2.0) == fast.CHECK_NOT_FINITE


def test_cache_fallback_compiles_without_cache(monkeypatch):
    calls = []
    real = fast.numba.njit

    def njit(*args, **kw):  # numba's own modules call it too (with the function), lazily
        if args:
            return real(*args, **kw)
        calls.append(kw["cache"])
        if kw["cache"]:
            raise RuntimeError("cannot cache function 'f': no locator available")
        return real(**kw)

    monkeypatch.setattr(fast.numba, "njit", njit)
    with pytest.warns(UserWarning, match="numba cache unavailable"):
        f = fast._jit(lambda x: x + 1.0)
    assert calls == [True, False] and f(1.0) == 2.0


def _plus_one(x):
    return x + 1.0


def _plus_two(x):
    return x + 2.0


def test_functions_hash_follows_the_sources():
    """The key of the run-time kernels (the native loops) changes with any callee's source;
    a numba dispatcher counts as its Python function."""
    from controller.compiled.cache import functions_hash

    a, b = functions_hash((_plus_one,)), functions_hash((_plus_two,))
    assert a != b and a % 2 == 1 and 0 < a < 2**60
    assert functions_hash((fast._jit(_plus_one),)) == a
    assert functions_hash((_plus_one, _plus_two)) != functions_hash((_plus_two, _plus_one))


def test_jit_passes_inline_to_numba(monkeypatch):
    """``_jit(fn, inline="always")`` (switching._rotate) is numba's IR inlining; the default
    stays a call."""
    seen = []
    real = fast.numba.njit

    def njit(*args, **kw):  # numba's own modules call it too (with the function)
        if not args:
            seen.append(kw["inline"])
        return real(*args, **kw)

    monkeypatch.setattr(fast.numba, "njit", njit)
    inl, call = fast._jit(_plus_two, inline="always"), fast._jit(_plus_two)
    assert seen == ["always", "never"]
    assert inl(0.25) == call(0.25) == 2.25
    from controller.compiled import switching  # jit_all hands inline on

    assert switching._rotate.targetoptions["inline"] == "always"
    assert switching._partial_sweep.targetoptions["inline"] == "never"


_KERNELS = """
from controller.compiled.fast import _jit


def g(a, k):
    return a[k] * 2.0


g = _jit(g)


def f(a):
    return g(a, 0) + g(a, 1)


f = _jit(f)
"""


def _kernels(folder):
    import importlib.util

    (folder / "kern.py").write_text(_KERNELS)
    spec = importlib.util.spec_from_file_location("kern", folder / "kern.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_a_callee_is_compiled_once_for_the_constants_it_is_passed(tmp_path):
    """f calls g(a, 0) and g(a, 1): numba alone compiles g twice (Literal[int](0) and (1))."""
    kern = _kernels(tmp_path)
    assert kern.f(np.array([1.0, 2.0, 3.0])) == 6.0
    assert [str(t) for t in kern.g.signatures[0]] == ["array(float64, 1d, C)", "int64"]
    assert len(kern.g.signatures) == 1, kern.g.signatures


_HOLDER = """
import pathlib, time
from filelock import FileLock
from numba.core import types
import kern
with FileLock(kern.f._cache._cache_file._index_path + ".lock"):
    pathlib.Path("held").touch()
    while not pathlib.Path("asking").exists():
        time.sleep(0.01)
    time.sleep(1.0)  # the other process is now in f's compile, or compiling it itself
    type(kern.f).compile(kern.f, (types.float64[::1],))  # compiles and caches, past the lock
"""
_ASKER = """
import json, pathlib, time
import numpy as np
import kern
pathlib.Path("asking").touch()
t0 = time.perf_counter()
value = kern.f(np.array([1.0, 2.0, 3.0]))
print(json.dumps({"value": value, "waited_s": time.perf_counter() - t0,
                  "misses": sum(kern.f.stats.cache_misses.values()),
                  "hits": sum(kern.f.stats.cache_hits.values())}))
"""


def test_processes_sharing_the_cache_compile_a_kernel_once(tmp_path):
    """One process holds f's compile lock (as while it compiles f), another asks for f: it
    waits, then loads f from the cache instead of compiling it a second time."""
    import json
    import os
    import subprocess
    import sys
    import time

    from controller.compiled import cache

    (tmp_path / "kern.py").write_text(_KERNELS)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(cache.PACKAGE_ROOT), str(tmp_path)])}
    env.pop("NUMBA_CACHE_DIR", None)
    holder = subprocess.Popen([sys.executable, "-c", _HOLDER], cwd=tmp_path, env=env)
    deadline = time.monotonic() + 120
    while not (tmp_path / "held").exists() and time.monotonic() < deadline:
        time.sleep(0.01)
    out = subprocess.run([sys.executable, "-c", _ASKER], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=300)  # fmt: skip
    assert holder.wait(timeout=300) == 0 and out.returncode == 0, out.stderr
    r = json.loads(out.stdout)
    assert r["value"] == 6.0
    assert (r["misses"], r["hits"]) == (0, 1), r  # loaded the holder's compile
    assert r["waited_s"] > 0.9, r  # for the holder's lock (its 1.0 s after "asking")


def _mj(**control):
    return Scenario(sim=MEASURED_SIM, control=ControlParams(**control))


@pytest.mark.parametrize("native", [True, False], ids=["native_callback", "python_callback"])
@pytest.mark.parametrize(
    "control", [{}, {"window": (0.1, 0.2)}, {"window": (0.1, 0.2), "actuated": ("L1", "R1", "R2")}],
    ids=["paper", "window_0.1-0.2", "L1-R1-R2_window_0.1-0.2"],
)
def test_mujoco_run_is_the_same_with_the_kernel_and_the_python_law(control, native):
    scn = _mj(**control)
    law = ASCLaw(scn)
    a = run_mujoco(scn, law, t_end=0.3, fast=True, native=native)
    b = run_mujoco(scn, law, t_end=0.3, fast=False)
    assert a.completed and b.completed, (a.error, b.error)
    assert len(a.t) == len(b.t) == 301
    np.testing.assert_array_equal(a.in_window, b.in_window)
    assert a.in_window.any() == ("window" in control)
    # measured (L1-L2-R1): bitwise equal outside the window; inside ≤ 2e-15 relative, α̂
    # 1.8e-13 (E0 of eq. 51 cancels where F0 ≈ F0_raw). Another set: the kernel's QR and
    # numpy's LAPACK QR round differently, and the difference grows over 1200 steps (measured
    # 2.3e-12 for q̇, 2.7e-12 for α̂)
    general = "actuated" in control
    for field, rtol in [(f, 1e-10 if general else 1e-12)
                        for f in ("q", "dq", "tau", "lam", "F0", "F0_raw")] + [
        ("alpha_hat", 1e-9 if general else 1e-11)
    ]:  # fmt: skip
        x, y = getattr(a, field), getattr(b, field)
        err = np.abs(x - y).max() / max(np.abs(y).max(), 1e-300)
        assert err <= rtol, field
    np.testing.assert_allclose(a.extra["mj_lam_R_x"], b.extra["mj_lam_R_x"], rtol=0, atol=1e-9)


@pytest.mark.parametrize("native", [True, False], ids=["native_callback", "python_callback"])
def test_mujoco_run_stops_with_the_same_kinematics_error(native):
    """F0* = 5 N in an early window lets the chain sag until arm L cannot close it."""
    scn = _mj(F0_max=5.0, window=(0.05, 0.6))
    law = ASCLaw(scn)
    a = run_mujoco(scn, law, t_end=0.3, fast=True, native=native)
    b = run_mujoco(scn, law, t_end=0.3, fast=False)
    assert not a.completed and "arm L is out of reach" in a.error
    assert a.error == b.error
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_allclose(a.tau, b.tau, rtol=1e-9)  # torques grow to ~2e3 N m at the end


def test_native_callback_finds_the_time_and_is_inert_without_a_context():
    import mujoco

    from controller.compiled import native
    from experiments.sim.model import build_model
    from experiments.sim.native_control import mjdata_time_offset, native_context

    scn = _mj()
    model = build_model(scn)
    data = mujoco.MjData(model)
    off = mjdata_time_offset(data)
    assert off is not None
    data.time = 0.123456789
    raw = np.frombuffer(ctypes.string_at(data._address + off, 8), dtype=np.float64)[0]
    assert raw == 0.123456789
    fl = fast.FastLaw(ASCLaw(scn))
    assert native_context(fl, data, np.arange(9), np.zeros(20), np.full(3, np.inf)) is not None
    # no active context: the installed pointer leaves ctrl alone
    data.ctrl[:] = 7.0
    mujoco.set_mjcb_control(native.callback_pointer())
    try:
        mujoco.mj_step(model, data)
    finally:
        mujoco.set_mjcb_control(None)
    np.testing.assert_array_equal(data.ctrl, 7.0)


def test_kernel_caches_are_stamped_with_every_controller_source(tmp_path):
    """numba stamps a cached function with its own file only; the kernels' stamp also holds a
    hash of every controller source (controller/compiled/cache.py), so an edit of fast.py
    invalidates the native callback that compiles fast._law into itself."""
    import shutil

    from controller.compiled import cache, native

    cb = native._build()
    for disp in (cb, fast._law, fast.control_kernel):
        loc = disp._cache._impl._locator
        assert type(loc).__name__.startswith("Kernel"), type(loc)
        stamp = loc.get_source_stamp()
        assert stamp[1] == cache.KERNEL_HASH
    root = tmp_path / "pkg"
    shutil.copytree(cache.PACKAGE_ROOT / "controller", root / "controller",
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    h0 = cache.source_hash(root)
    assert h0 == cache.source_hash(cache.PACKAGE_ROOT)
    f = root / "controller" / "compiled" / "fast.py"
    f.write_text(f.read_text() + "\n# an edit\n")
    assert cache.source_hash(root) != h0
