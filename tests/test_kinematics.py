"""Kinematics: IK∘FK round trips and derivatives against central finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from controller.compiled import scalar
from controller.errors import KinematicsError
from controller.kinematics import (
    arm_forward,
    joint_positions,
    object_to_joints,
    right_arm_to_chain,
)
from controller.params import SystemParams
from tests.conftest import random_states


def test_ik_then_fk_returns_the_wrists(paper_sys):
    for q, _dq, _ddq, _el in random_states(paper_sys, 40, seed=1):
        pos = joint_positions(paper_sys, q)
        P, tb = q[6:8], q[8]
        e = np.array([np.cos(tb), np.sin(tb)])
        np.testing.assert_allclose(pos["L3"], P - paper_sys.b3 * e, atol=1e-12)
        np.testing.assert_allclose(pos["R3"], P + paper_sys.b3 * e, atol=1e-12)
        wL = arm_forward(paper_sys, q[0:3], np.zeros(3), np.zeros(3))[0]
        wR = arm_forward(paper_sys, q[3:6], np.zeros(3), np.zeros(3))[0]
        # last links point along θb (left) and θb + π (right)
        assert np.cos(wL[2] - tb) == pytest.approx(1.0, abs=1e-12)
        assert np.cos(wR[2] - tb - np.pi) == pytest.approx(1.0, abs=1e-12)


def test_elbow_sign_is_the_sign_of_sin_theta2(paper_sys):
    for q, _dq, _ddq, el in random_states(paper_sys, 20, seed=2):
        assert np.sign(np.sin(q[1])) == el[0]
        assert np.sign(np.sin(q[4])) == el[1]


def test_fk_then_ik_round_trip_through_the_right_arm(paper_sys):
    for q, dq, ddq, el in random_states(paper_sys, 20, seed=3):
        q2, dq2, ddq2 = right_arm_to_chain(paper_sys, q[3:6], dq[3:6], ddq[3:6], el[0])
        np.testing.assert_allclose(q2, q, atol=1e-11)
        np.testing.assert_allclose(dq2, dq, atol=1e-11)
        np.testing.assert_allclose(ddq2, ddq, atol=1e-10)


@pytest.mark.parametrize("elbows", [(1, 1), (-1, 1), (1, -1), (-1, -1)])
def test_ik_rates_match_central_differences(paper_sys, elbows):
    """A smooth non-polynomial object motion; q̇, q̈ from IK vs differences of q(t)."""
    def motion(t):
        pose = np.array([0.25 + 0.03 * np.sin(2 * t), 0.12 + 0.02 * np.cos(3 * t), 0.2 * np.sin(t)])
        dpose = np.array([0.06 * np.cos(2 * t), -0.06 * np.sin(3 * t), 0.2 * np.cos(t)])
        ddpose = np.array([-0.12 * np.sin(2 * t), -0.18 * np.cos(3 * t), -0.2 * np.sin(t)])
        return pose, dpose, ddpose

    h = 1e-5
    for t in (0.1, 0.7, 1.3):
        try:
            q, dq, ddq = object_to_joints(paper_sys, *motion(t), elbows)
        except KinematicsError:
            pytest.skip("pose unreachable for this elbow combination")
        qp = object_to_joints(paper_sys, *motion(t + h), elbows)
        qm = object_to_joints(paper_sys, *motion(t - h), elbows)
        np.testing.assert_allclose(dq, (qp[0] - qm[0]) / (2 * h), atol=1e-8)
        np.testing.assert_allclose(ddq, (qp[1] - qm[1]) / (2 * h), atol=1e-7)
        # second difference of positions too: independent of the velocity formulas
        np.testing.assert_allclose(ddq, (qp[0] - 2 * q + qm[0]) / h**2, atol=2e-4)


def test_scalar_twins_match_the_vectorised_reference(paper_sys):
    for q, dq, ddq, el in random_states(paper_sys, 20, seed=4):
        qs, dqs, ddqs = scalar.object_ik(paper_sys, q[6:9], dq[6:9], ddq[6:9], el, 0.0)
        np.testing.assert_allclose(qs, q, atol=1e-12)
        np.testing.assert_allclose(dqs, dq, atol=1e-12)
        np.testing.assert_allclose(ddqs, ddq, atol=1e-11)
        qc, dqc, ddqc = scalar.chain_from_right(paper_sys, q[3:6], dq[3:6], ddq[3:6], el[0], 0.0)
        np.testing.assert_allclose(qc, q, atol=1e-11)
        np.testing.assert_allclose(dqc, dq, atol=1e-11)
        np.testing.assert_allclose(ddqc, ddq, atol=1e-10)


def test_unreachable_pose_names_the_arm_and_time():
    sys = SystemParams()
    t = np.linspace(0, 2, 21)
    pose = np.stack([0.15 + 0.3 * t, 0.06 + 0 * t, 0 * t], axis=-1)  # P moves far to the right
    with pytest.raises(KinematicsError, match=r"arm L is out of reach at t = \d\.\d{4} s") as e:
        object_to_joints(sys, pose, None, None, (1, 1), t=t)
    assert e.value.arm == "L" and 0.0 < e.value.t <= 2.0


def test_stretched_arm_is_reported_singular():
    sys = SystemParams()
    # left wrist exactly at full reach a1 + a2 along x: sin θ2L = 0
    pose = np.array([sys.a1 + sys.a2 + sys.b3, 0.0, 0.0])
    with pytest.raises(KinematicsError, match="arm L is singular"):
        object_to_joints(sys, pose, None, None, (1, 1))
