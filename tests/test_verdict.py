"""Verdicts from every step (controller/verdict.py): independent of how often a run is sampled.

References: the vectorised ASC measure (controller.asc.asc_sine, itself checked against the
determinant's sign changes), MuJoCo's own site frames for the weld violation, mj_step for the
split step, and the same run sampled at every step.
"""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest

from controller.actuation import NONREDUNDANT_SETS
from controller.asc import asc_sine
from controller.compiled import monitor as cm
from controller.law import ASCLaw
from controller.params import Scenario, TrajectoryParams
from controller.planner import simulate
from controller.verdict import Monitor
from experiments.sim.model import build_model, set_state
from experiments.sim.simulate import _integrator, run_mujoco
from tests.conftest import random_states

VERDICT_KEYS = (
    "completed", "error", "asc_crossings", "max_abs_torque_Nm", "max_abs_F0_N",
    "max_path_deviation_m", "max_orientation_deviation_rad", "max_weld_violation_m",
    "max_weld_violation_rad", "steps_monitored", "law_calls",
)  # fmt: skip


def _verdict(summary: dict) -> dict:
    return {k: summary[k] for k in VERDICT_KEYS}


def test_paper_run_verdict_does_not_depend_on_the_sampling():
    """Issue 11.1: the bench recorded two samples, and the old sample-based check put the
    crossing at their midpoint, 5.0 s, outside the window. Now: the same verdict, crossing
    time and peaks with 10001 samples and with two."""
    scn = Scenario()
    dense = run_mujoco(scn, record_dt=0.001)
    sparse = run_mujoco(scn, record_dt=scn.trajectory.duration)
    assert dense.t.size == 10001 and sparse.t.size == 2
    a, b = dense.summary(), sparse.summary()
    assert a["completed"] and a["error"] is None, a["error"]
    assert _verdict(a) == _verdict(b)
    (c,) = a["asc_crossings"]  # the sag moves it from the planned 3.038 s to 2.970 s
    assert c["covered"] and 2.96 < c["t_s"] < 2.98
    # the peaks of every step bound the sampled ones
    assert a["max_path_deviation_m"] >= dense.path_deviation().max()
    for i, j in enumerate(dense.actuation.joints):
        assert a["max_abs_torque_Nm"][j] >= np.abs(dense.tau[:, i]).max()


def test_failed_verdict_does_not_depend_on_the_sampling():
    """I3 = 0.05: the actual crossing leaves the window; the same error text either way."""
    scn = Scenario()
    scn = replace(scn, system=replace(scn.system, I3=0.05))
    a = run_mujoco(scn, record_dt=0.001).summary()
    b = run_mujoco(scn, record_dt=scn.trajectory.duration).summary()
    assert not a["completed"] and "crossed the ASC of L1-L2-R1 at t = 3.34" in a["error"]
    assert _verdict(a) == _verdict(b)


def test_method_none_fails_at_the_planned_asc_in_the_planner():
    """Method none tracks the plan, so its actual crossing is the planned ASC (3.0380 s,
    tests/test_asc.py) to within the 1 ms step of the planner."""
    scn = Scenario()
    scn = replace(scn, control=replace(scn.control, method="none"),
                  trajectory=replace(scn.trajectory, duration=3.2))  # fmt: skip
    r = simulate(scn)
    assert not r.completed and "crossed the ASC of L1-L2-R1" in r.error, r.error
    t_c = r.summary()["asc_crossings"][0]["t_s"]
    assert abs(t_c - 3.038030983) < 1e-3


def test_compiled_sine_equals_the_vectorised_measure_for_every_set():
    sys_ = Scenario().system
    qs = np.array([s[0] for s in random_states(sys_, 40, seed=3)])
    qadr = np.arange(9, dtype=np.int64)
    for S in NONREDUNDANT_SETS:
        mon = Monitor(sys_, TrajectoryParams(), S, [])
        ref = asc_sine(sys_, S, qs)
        got = np.array([cm.passive_sine(mon.params, q, qadr) for q in qs])
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-13, err_msg=S.name)
        assert np.all(np.abs(ref) <= 1.0 + 1e-12)


def test_sine_is_sin_theta3R_near_the_paper_asc():
    """For L1-L2-R1 the measure is the paper's |sin θ3R| where the angle at D is the largest
    of the passive-joint triangle (B-elbow R the longest side), which holds near the ASC."""
    from controller.trajectory import PlannedMotion

    scn = Scenario()
    pl = PlannedMotion(scn.system, scn.trajectory)
    t = np.linspace(2.5, 3.5, 1001)
    q = pl.joints(t)[0]
    S = ASCLaw(scn).S
    np.testing.assert_allclose(np.abs(asc_sine(scn.system, S, q)), np.abs(np.sin(q[:, 5])),
                               rtol=1e-12, atol=1e-15)  # fmt: skip


def test_monitor_peaks_equal_the_per_step_samples():
    """A run sampled at every step: the monitor's weld-violation peak (from the joint angles)
    equals the peak of MuJoCo's own site frames over the samples, and its path deviation
    the samples' peak (the samples are the step-start states, the monitor sees the same
    states after each step, plus the last)."""
    scn = replace(Scenario(), trajectory=replace(TrajectoryParams(), duration=0.5))
    r = run_mujoco(scn, record_dt=scn.sim.timestep)
    s = r.summary()
    assert s["steps_monitored"] == r.t.size  # the initial state and one per step
    np.testing.assert_allclose(s["max_weld_violation_m"], r.extra["weld_pos_m"].max(),
                               rtol=1e-6, atol=1e-15)  # fmt: skip
    np.testing.assert_allclose(s["max_weld_violation_rad"], r.extra["weld_rot_rad"].max(),
                               rtol=1e-6, atol=1e-15)  # fmt: skip
    np.testing.assert_allclose(s["max_path_deviation_m"], r.path_deviation().max(),
                               rtol=1e-12, atol=1e-15)  # fmt: skip


@pytest.mark.parametrize("integrator", ["RK4", "Euler", "implicit", "implicitfast"])
def test_split_step_is_mj_step_bit_for_bit(integrator):
    """The runner takes the sample between mj_forward and the integrator of mj_step."""
    scn = Scenario()
    scn = replace(scn, sim=replace(scn.sim, integrator=integrator))
    model = build_model(scn)
    law = ASCLaw(scn)
    act = [model.actuator(j).id for j in law.S.joints]
    integrate = _integrator(model)
    assert integrate is not None

    def cb(m, d):
        d.ctrl[act] = law.evaluate(d.time, d.qpos[3:6], d.qvel[3:6]).tau

    out = []
    for split in (False, True):
        d = mujoco.MjData(model)
        q0, dq0, _ = law.plan.joints(np.asarray(0.0))
        set_state(model, d, q0, dq0)
        mujoco.set_mjcb_control(cb)
        try:
            for _ in range(200):
                if split:
                    mujoco.mj_checkPos(model, d)
                    mujoco.mj_checkVel(model, d)
                    mujoco.mj_forward(model, d)
                    mujoco.mj_checkAcc(model, d)
                    integrate(model, d)
                else:
                    mujoco.mj_step(model, d)
        finally:
            mujoco.set_mjcb_control(None)
        out.append((d.qpos.copy(), d.qvel.copy(), d.time))
    np.testing.assert_array_equal(out[0][0], out[1][0])
    np.testing.assert_array_equal(out[0][1], out[1][1])
    assert out[0][2] == out[1][2]


@pytest.mark.parametrize("windows", [[(3.0, 3.1)], [(1.0, 2.0)]])
def test_monitor_finds_the_planned_crossing_once(windows):
    """The planned motion's states (consistent chains) through its L1-L2-R1 ASC: one
    crossing at the interpolated zero, within 1e-6 s of the bisected planned ASC
    (tests/test_asc.py), covered only by a window that contains it."""
    scn = Scenario()
    law = ASCLaw(scn, windows=windows)
    mon = Monitor(scn.system, scn.trajectory, law.S, law.windows)
    qadr = np.arange(9, dtype=np.int64)
    t = np.arange(2.9, 3.2, 0.001)
    hits = [mon.step(float(tt), q, qadr) for tt, q in zip(t, law.plan.joints(t)[0], strict=True)]
    (c,) = mon.crossings
    assert abs(c.t - 3.038030983) < 1e-6
    assert c.covered == (windows == [(3.0, 3.1)])
    assert sum(hits) == (0 if c.covered else 1)
    assert (mon.uncovered_t is None) == c.covered


def test_verdict_calls_is_step_verdict_at_every_state():
    """bench's timing loop of the verdict (monitor.verdict_calls) makes the calls the
    compiled run loops make: the same codes and the same monitor state as step_verdict
    called state by state, on the planned passage with a NaN state, a state outside the
    workspace and an uncovered crossing (a window that misses the ASC at 3.038 s)."""
    from controller.compiled.fast import CHECK_NOT_FINITE, CHECK_OK, CHECK_WORKSPACE

    scn = Scenario()
    law = ASCLaw(scn, windows=[(1.0, 2.0)])
    mon = Monitor(scn.system, scn.trajectory, law.S, law.windows)
    t = np.arange(2.9, 3.2, 0.001)
    q, dq, _ = law.plan.joints(t)
    Q, V = np.ascontiguousarray(q), np.ascontiguousarray(dq)
    Q[10, 4] = np.nan
    Q[20, 6] = 9.0  # P at 9 m: beyond the 2 m limit below
    warn, qadr = np.zeros(16, np.int32)[1::2], np.arange(9, dtype=np.int64)
    st_one = mon.state.copy()
    codes = [cm.step_verdict(float(t[k]), Q[k], V[k], warn, qadr, 2.0, mon.params, mon.win,
                             st_one, False) for k in range(len(t))]  # fmt: skip
    assert codes[10] == CHECK_NOT_FINITE and codes[20] == CHECK_WORKSPACE
    assert codes.count(cm.CHECK_ASC) == 1  # the uncovered crossing, once
    assert sum(c != CHECK_OK for c in codes) == 3
    st_loop = mon.state.copy()
    n = cm.verdict_calls(t, Q, V, warn, qadr, 2.0, mon.params, mon.win, st_loop)
    assert n == 3
    np.testing.assert_array_equal(st_loop, st_one)  # every peak, crossing and count
