"""The methods "consistent", "optimal" and "lqr" compiled (controller/compiled/reference.py,
lqr.py, fast.py) against their Python laws.

References: each law's evaluate_reference (numpy modules: the corrected plan or the
passage through PlannedMotion-like ``joints``, right_arm_to_chain, h0_coefficients or
internal_force.Consistency, the 9x9 / 15x15 solves of controller.dynamics), which shares no
code with the kernel; and the scalar Python evaluate. Tolerance 1e-10 relative to the largest
entry of each reference array, as tests/test_fast.py. Then whole MuJoCo runs: the native
callback against the Python callback (same law, same model) sample by sample.
"""

from __future__ import annotations

import zlib

import numpy as np
import pytest
from kernel_checks import close, outcome, outputs_close

from controller.compiled import fast, scalar
from controller.compiled.chain import BUF_OUT
from controller.dynamics import bias, mass_matrix
from controller.internal_force import Consistency
from controller.methods import make_law
from controller.scenario import load_scenario
from experiments.sim.simulate import run_mujoco
from tests.conftest import from_time

pytestmark = pytest.mark.skipif(not fast.AVAILABLE, reason="numba not installed")

SHORT = ["trajectory.duration=4.0"]
"""The paper motion up to 4 s: its ASC at 3.038 s and the methods' windows around it."""
BEYOND = ["trajectory.velocity=[0.03, 0.025, 0.04]", "trajectory.duration=8.0", "system.m3=0.9",
          "system.I3=0.01", "system.m1=0.7"]  # fmt: skip
"""Another motion, other masses and object inertia (tests/test_optimal_lqr.py)."""
L1R1R2 = 'control.actuated=["L1","R1","R2"]'


PASSAGE_FROM = {"optimal_L1-R1-R2": 1.2}
"""Where the run of test_native_run_equals_the_python_callback starts on the paper motion: 2.4 s
(the L12-R1 ASC at 3.038 s falls at 0.638 s), 1.2 s for L1-R1-R2 (its ASC at 1.824 s)."""

CASES = {
    "consistent": ['control.method="consistent"', *SHORT],
    "consistent_masses": ['control.method="consistent"', "system.m3=0.9", "system.I3=0.01",
                          "control.consistent_deviation=0.01", *SHORT],
    "optimal": ['control.method="optimal"', *SHORT],
    # on the motions of test_native_run_equals_the_python_callback: its passages, solved once
    "optimal_L1-R1-R2": ['control.method="optimal"', L1R1R2, *from_time(1.2)],
    "lqr_optimal": ['control.method="lqr"', *from_time(2.4)],
    "lqr_consistent": ['control.method="lqr"', 'control.lqr_reference="consistent"', *SHORT],
    # the motion of optimal_L1-R1-R2: the same passage (tests/test_optimal_lqr.py's too)
    "lqr_L1-R1-R2": ['control.method="lqr"', L1R1R2, *from_time(1.2)],
    "redundant": ['control.method="redundant"', 'control.actuated=["L1","L2","R1","R2"]',
                  "control.torque_weights=[1.0, 2.0, 0.5, 1.0, 4.0, 1.0]", *SHORT],
    "redundant_6": ['control.method="redundant"',
                    'control.actuated=["L1","L2","L3","R1","R2","R3"]', *BEYOND],
    "none_5": ['control.method="none"', 'control.actuated=["L1","L2","L3","R1","R2"]', *SHORT],
}
SWITCH = {
    "switch": ['control.method="switch"', *SHORT],
    "switch_some": ['control.method="switch"', 'control.switch_sets=["L1-L2-R3","L1-R1-R2"]',
                    "control.switch_thresholds=[0.02, 0.05]", *BEYOND],
}


class _Laws(dict):
    """The laws of CASES, each made when a test first asks for it: an xdist worker that runs
    only some tests of this module makes (and solves the passages of) only their laws."""

    def __missing__(self, name: str):
        law = self[name] = make_law(load_scenario("", name, CASES[name]))
        return law


@pytest.fixture(scope="module")
def laws():
    return _Laws()


def _times(law, rng) -> np.ndarray:
    T = law.scenario.trajectory.duration
    ts = [rng.uniform(0.0, T, 40 if law.windows else 140), [0.0, T]]
    for a, b in law.windows:  # inside, at the closed edges, just outside
        ts += [rng.uniform(a, b, 60), [a, b, a - 1e-6, b + 1e-6]]
    ref = getattr(law, "reference_law", law)  # an LQR's reference law
    for c in (*getattr(ref, "passages", ()), *getattr(ref, "corrections", ())):
        ts.append(c.t_c + rng.normal(0.0, 2e-3, 20))  # near each crossing
    return np.concatenate(ts)


@pytest.mark.parametrize("name", list(CASES))
def test_compiled_method_equals_its_python_law(laws, name):
    law = laws[name]
    fl = fast.FastLaw(law)
    assert fl.supported and fl.params.size > fast.N_PARAMS  # the reference is in the tail
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    counts = {"ok": 0, "inside": 0, "raised": 0}
    for t in _times(law, rng):
        qs, dqs, _ = law.plan.joints(np.asarray(t))
        for noise in (0.005, 0.05):
            thR = qs[3:6] + rng.normal(0.0, noise, 3)
            dthR = dqs[3:6] + rng.normal(0.0, 5 * noise, 3)
            ref, ref_exc = outcome(law.evaluate_reference, t, thR, dthR)
            got, got_exc = outcome(fl.evaluate, t, thR, dthR)
            if ref_exc is not None:
                counts["raised"] += 1
                assert type(got_exc) is type(ref_exc), (t, ref_exc, got_exc)
                continue
            assert got_exc is None, (t, got_exc)
            assert fl.status(t, thR, dthR) == fast.STATUS_OK, t
            counts["ok"] += 1
            counts["inside"] += ref.in_window
            outputs_close(got, ref)
            py = law.evaluate(t, thR, dthR)  # the scalar Python law too
            close(got.tau, py.tau)
    print(name, counts)
    assert counts["ok"] > 150 and (counts["inside"] > 50 or not law.windows)


@pytest.mark.parametrize("name", list(SWITCH))
def test_compiled_switching_equals_the_python_law(name):
    """The stateful hand-over: two laws driven through the same states in time order (along
    the plan, perturbed), one compiled: the same active set and c at every call, torques to
    1e-10, the same events after FastLaw.sync (times, sets, c, torque jumps)."""
    scn = load_scenario("", name, SWITCH[name])
    py, twin = make_law(scn), make_law(scn)
    fl = fast.FastLaw(twin)
    assert fl.supported
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    T = scn.trajectory.duration
    n, rows, outs = 0, [], []
    for t in np.linspace(0.0, T, 1500):
        qs, dqs, _ = py.plan.joints(np.asarray(t))
        thR, dthR = qs[3:6] + rng.normal(0, 0.003, 3), dqs[3:6] + rng.normal(0, 0.01, 3)
        a, a_exc = outcome(py.evaluate, t, thR, dthR)
        b, b_exc = outcome(fl.evaluate, t, thR, dthR)
        if a_exc is not None:
            assert type(b_exc) is type(a_exc) and str(b_exc) == str(a_exc)
            continue
        assert b_exc is None, b_exc
        assert (b.active, b.conditioning) == (a.active, pytest.approx(a.conditioning, rel=1e-10))
        for field in ("tau", "lam", "q", "ddq"):
            close(getattr(b, field), getattr(a, field))
        assert b.F0 == pytest.approx(a.F0, rel=1e-10, abs=1e-10 * np.abs(a.lam).max())
        rows.append(fl.buf[:BUF_OUT].copy())
        outs.append(a)
        n += 1
    # the per-sample columns of a run read off its kernel rows at once (kernel_columns) are
    # those of the LawOutputs of the same rows, exactly, and the Python law's sets and c
    rows = np.array(rows)
    got = twin.kernel_columns(rows)
    ref = twin.extra_columns([fl.row_output(r) for r in rows])
    assert set(got) == set(ref) == {"active_set", "conditioning"}
    for k in got:
        assert got[k].dtype == ref[k].dtype and np.array_equal(got[k], ref[k]), k
    assert got["active_set"].tolist() == [o.active for o in outs]
    np.testing.assert_allclose(got["conditioning"], [o.conditioning for o in outs],
                               rtol=1e-10, atol=0)  # fmt: skip
    fl.sync()
    assert n > 1000 and len(py.events) >= 2, py.events  # it switches, and back
    assert len(twin.events) == len(py.events)
    for e, g in zip(py.events, twin.events, strict=True):
        assert (g["t_s"], g["from"], g["to"]) == (e["t_s"], e["from"], e["to"])
        assert g["c_from"] == pytest.approx(e["c_from"], rel=1e-10)
        assert g["c_to"] == pytest.approx(e["c_to"], rel=1e-10)
        for j, v in e["torque_jump_Nm"].items():
            assert g["torque_jump_Nm"][j] == pytest.approx(v, rel=1e-9, abs=1e-10)
    assert twin.active == py.active


def test_a_run_reads_the_columns_off_the_kernel_rows_only_for_the_class_that_defines_them():
    """experiments.sim.simulate._extra_columns: SwitchLaw's columns off the rows at once; a
    subclass that changes extra_columns or kernel_output (what the columns are made of) gets
    its own through the LawOutputs; without kernel rows, the LawOutputs too."""
    from controller.methods.switching import SwitchLaw
    from experiments.sim.simulate import _extra_columns

    calls = []

    class Spy(SwitchLaw):  # kernel_columns and extra_columns of SwitchLaw, counted
        def kernel_columns(self, rows):
            calls.append("rows")
            return {"k": rows}

        def extra_columns(self, outputs):
            calls.append("outputs")
            return {"o": outputs}

        def kernel_output(self, out, row):
            return SwitchLaw.kernel_output(self, out, row)

    class OwnColumns(Spy):
        def extra_columns(self, outputs):
            calls.append("own")
            return {}

    class OwnOutput(Spy):
        def kernel_output(self, out, row):
            return out

    rows = np.zeros((3, BUF_OUT))
    for cls, law_rows, want in ((Spy, rows, "rows"), (Spy, None, "outputs"),
                                (OwnColumns, rows, "own"), (OwnOutput, rows, "outputs")):
        calls.clear()
        _extra_columns(object.__new__(cls), [], law_rows)
        assert calls == [want], (cls.__name__, calls)


def test_kernel_scale_of_the_general_force_is_the_consistency_s(laws):
    """The damped force of "optimal" on another set sees the scale of s: the kernel's
    (H, s) = (c · r, det A) divided by |w_k| must be internal_force.Consistency's (up to the
    sign of w). Checked through the kernel's own output: f inside a window computed from
    Consistency.s and .H at the state equals the kernel's F0 (1e-10)."""
    law = laws["optimal_L1-R1-R2"]
    fl = fast.FastLaw(law)
    rng = np.random.default_rng(5)
    (a, b), = law.windows
    n = 0
    for t in rng.uniform(a, b, 40):
        qs, dqs, _ = law.plan.joints(np.asarray(t))
        thR, dthR = qs[3:6] + rng.normal(0, 0.002, 3), dqs[3:6] + rng.normal(0, 0.02, 3)
        out, exc = outcome(fl.evaluate, t, thR, dthR)
        if exc is not None:  # arm L is folded near its reach on this passage
            continue
        alpha = out.alpha
        q, dq, ddq = (np.array(x) for x in scalar.chain_from_right(
            law.sys, list(thR), list(dthR), list(alpha), law.sigma_L, t))  # fmt: skip
        c = Consistency(law.sys, law.S, q)
        H = c.H(mass_matrix(law.sys, q) @ ddq + bias(law.sys, q, dq))
        fr, mu = law.reference_force(t)
        f = max(-law.F0_bound, min(law.F0_bound, (c.s * H + mu * mu * fr) / (c.s**2 + mu**2)))
        assert out.F0 == pytest.approx(f, rel=1e-10, abs=1e-10 * abs(fr))
        n += 1
    assert n >= 30


@pytest.mark.parametrize("name", ["consistent", "optimal_L1-R1-R2", "lqr_optimal", "redundant",
                                  "switch"])  # fmt: skip
def test_native_run_equals_the_python_callback(laws, name):
    """A whole MuJoCo run through the methods' windows with the native callback and with the
    Python law in a Python callback: the same samples to 1e-8 (the law agrees to 1e-10 per
    call; RK4 over 4800 steps amplifies round-off) and the same verdict. The motion is the
    paper's from t = 2.4 s on (started there: its ASC at 0.64 s, the windows around it), so
    the Python law's run is 1.2 s instead of 3.6 s (:data:`PASSAGE_FROM`)."""
    spec = {**CASES, **SWITCH}[name]
    scn = load_scenario("", name, [*spec, *from_time(PASSAGE_FROM.get(name, 2.4))])
    law = make_law(scn)
    a = run_mujoco(scn, law, record_dt=0.01)
    b = run_mujoco(scn, make_law(scn), record_dt=0.01, fast=False)
    assert a.completed and b.completed, (a.error, b.error)
    if name in CASES:  # through a window, inside the run
        assert bool(law.windows) != law.S.redundant
        assert all(0.1 < w0 < w1 < 1.19 for w0, w1 in law.windows), law.windows
    for x, y in ((a.q, b.q), (a.tau, b.tau), (a.F0, b.F0)):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-8 * max(np.abs(y).max(), 1.0))
    assert a.peaks["max_abs_torque_Nm"] == pytest.approx(b.peaks["max_abs_torque_Nm"], rel=1e-8)
    ea, eb = (r.extra_summary.get("switch_events", []) for r in (a, b))
    assert [e["to"] for e in ea] == [e["to"] for e in eb]
    np.testing.assert_allclose([e["t_s"] for e in ea], [e["t_s"] for e in eb], atol=1e-12)
    if name == "switch":  # the native run's columns off its kernel rows (kernel_columns)
        assert len(ea) >= 1 and np.array_equal(a.extra["active_set"], b.extra["active_set"])
        assert a.extra["conditioning"].dtype == b.extra["conditioning"].dtype
        np.testing.assert_allclose(a.extra["conditioning"], b.extra["conditioning"],
                                   rtol=1e-8, atol=0)  # fmt: skip


REAL = ["control.rate_hz=1000", "control.delay_s=0.001",
        'sensors.velocity="difference"', "sensors.velocity_filter_hz=200",
        "sensors.position_noise_rad=1e-4", "sensors.seed=3", "plant.m3=0.66"]  # fmt: skip
"""A realistic controller: 1 kHz with a delay, noisy encoders with filtered difference
velocities, a heavier object than the law assumes, saturating motors. Without quantisation:
a round-off difference of the two routes (1e-16) can flip an encoder count, and from there
the runs differ by the count (measured: 7.6e-4 rad at 65536 counts on redundant_6 at 1.5 N
m, 6e-14 without quantisation); tests/test_realtime.py covers the quantiser itself."""


@pytest.mark.parametrize("case", [("switch_some", 3.0), ("switch_some", 1.5), ("redundant_6", 1.5),
                                  ("lqr_optimal", 6.0)], ids=str)  # fmt: skip
def test_native_clock_equals_the_python_clock(case):
    """The law on a clock with sensors, plant error and saturating motors in the native
    callback (controller/compiled/native.py mode 1) against the Python discrete controller
    with the Python law: the same samples to 1e-8, saturation, law calls, events and verdict
    (switch_some at 1.5 N m stops: no candidate is well-conditioned; the same error)."""
    name, limit = case
    spec = {**CASES, **SWITCH}[name]
    scn = load_scenario("", name, [*spec, *REAL, f"plant.torque_limit={limit}"])
    a = run_mujoco(scn, make_law(scn), record_dt=0.01)
    b = run_mujoco(scn, make_law(scn), record_dt=0.01, fast=False)
    assert (a.completed, a.error) == (b.completed, b.error)
    for x, y in ((a.q, b.q), (a.tau, b.tau)):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-8 * max(np.abs(y).max(), 1.0))
    assert a.peaks["saturated_fraction"] == b.peaks["saturated_fraction"]
    assert max(a.peaks["saturated_fraction"].values()) > 0.0  # the motors do saturate
    assert a.peaks["law_calls"] == b.peaks["law_calls"]
    ea, eb = (r.extra_summary.get("switch_events", []) for r in (a, b))
    assert [(e["to"], e["t_s"]) for e in ea] == [(e["to"], e["t_s"]) for e in eb]
