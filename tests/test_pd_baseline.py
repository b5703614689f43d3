"""The baseline method "pd" (controller/methods/pd.py): a joint PD on the plan, no model."""

from __future__ import annotations

import numpy as np
import pytest

from controller.params import JOINTS
from controller.scenario import load_scenario
from controller.trajectory import PlannedMotion
from experiments.sim.dispatch import run_scenario


def test_pd_torques_are_the_pd_of_the_sampled_state_and_the_plan():
    """At every tick the applied torque is kp (q* − q) + kd (q̇* − q̇) of MuJoCo's own state
    at the tick and the planned joints (trajectory.PlannedMotion), per actuated joint."""
    s = load_scenario(overrides=["control.method=pd", "control.rate_hz=1000",
                                 "control.pd_kp=7.5", "control.pd_kd=0.8",
                                 "trajectory.duration=0.5"])  # fmt: skip
    r = run_scenario(s, record_dt=0.001)
    assert r.completed and r.summary()["method"] == "pd"
    idx = [JOINTS.index(j) for j in s.control.actuated]
    q_plan, dq_plan, _ = PlannedMotion(s.system, s.trajectory).joints(r.t)
    ref = 7.5 * (q_plan[:, idx] - r.q[:, idx]) + 0.8 * (dq_plan[:, idx] - r.dq[:, idx])
    np.testing.assert_allclose(r.tau[:-1], ref[:-1], rtol=0, atol=1e-12)
    assert np.abs(ref).max() > 0.5  # the sag gives a torque a sign error would show


def test_pd_on_the_paper_motion_sags_but_stays_bounded_in_both_plants():
    s = load_scenario(overrides=["control.method=pd", "trajectory.duration=4.0"])
    mj = run_scenario(s).summary()
    an = run_scenario(s, "analytic").summary()
    assert mj["completed"] and an["completed"]
    # no model inversion: bounded torques through the planned ASC at 3.04 s, the object sags
    assert max(mj["max_abs_torque_Nm"].values()) < 5.0
    assert mj["max_path_deviation_m"] > 0.1
    # the analytic plant and MuJoCo agree on the same loop
    assert an["energy_J"] == pytest.approx(mj["energy_J"], rel=1e-3)
    assert an["max_path_deviation_m"] == pytest.approx(mj["max_path_deviation_m"], rel=1e-3)


def test_pd_is_a_method_of_compare(tmp_path):
    from experiments.commands.compare import compare

    base = load_scenario(overrides=["trajectory.duration=0.3"])
    rows, results, skipped = compare(base, tmp_path, methods=("paper", "pd"), record=False)
    assert [r["method"] for r in rows] == ["paper", "pd"] and all(r["completed"] for r in rows)
    assert results["pd"].summary()["method"] == "pd"
