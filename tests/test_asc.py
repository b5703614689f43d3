"""ASC detection: determinant sign changes vs the geometric criterion of section 6."""

from __future__ import annotations

import numpy as np
import pytest

from controller.actuation import NONREDUNDANT_SETS, ActuationSet
from controller.asc import asc_measure, collinearity, crossing_times
from controller.errors import KinematicsError
from controller.law import threshold_windows
from controller.params import Scenario, SystemParams, TrajectoryParams
from controller.planner import planned_asc_times
from controller.trajectory import PlannedMotion


def _random_motions(n, seed=0):
    rng = np.random.default_rng(seed)
    sys = SystemParams()
    out = []
    while len(out) < n:
        tr = TrajectoryParams(
            start=(rng.uniform(0.0, 0.5), rng.uniform(0.0, 0.3), rng.uniform(-0.8, 0.8)),
            velocity=(rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), rng.uniform(-0.2, 0.2)),
            duration=3.0,
            elbows=(int(rng.choice([-1, 1])), int(rng.choice([-1, 1]))),
        )
        plan = PlannedMotion(sys, tr)
        try:
            plan.joints(plan.times(0.01))
        except KinematicsError:
            continue
        out.append(plan)
    return sys, out


def test_determinant_and_collinearity_cross_zero_together():
    sys, plans = _random_motions(12, seed=5)
    n_cross = 0
    for plan in plans:
        t = plan.times(0.01)
        q = plan.joints(t)[0]
        for S in NONREDUNDANT_SETS:

            def qt(tt, plan=plan):
                return plan.joints(np.array([tt]))[0]

            t_det = crossing_times(
                t, asc_measure(sys, S, q), lambda tt, S=S: float(asc_measure(sys, S, qt(tt))[0])
            )
            t_geo = crossing_times(
                t, collinearity(sys, S, q),
                lambda tt, S=S: float(collinearity(sys, S, qt(tt))[0]),
            )
            assert len(t_det) == len(t_geo), S.name
            np.testing.assert_allclose(t_det, t_geo, atol=1e-6, err_msg=S.name)
            n_cross += len(t_det)
    assert n_cross > 20  # the random motions do meet ASCs, so the test has teeth


def test_paper_set_asc_is_sin_theta3R_zero():
    """For L12-R1 the determinant vanishes exactly where sin θ3R does (section 7)."""
    scn = Scenario()
    plan = PlannedMotion(scn.system, scn.trajectory)
    S = ActuationSet(("L1", "L2", "R1"))
    t = plan.times(0.01)
    q = plan.joints(t)[0]

    def qt(tt):
        return plan.joints(np.array([tt]))[0]

    t_det = crossing_times(
        t, asc_measure(scn.system, S, q), lambda tt: float(asc_measure(scn.system, S, qt(tt))[0])
    )
    t_s3 = crossing_times(t, np.sin(q[:, 5]), lambda tt: float(np.sin(qt(tt)[0, 5])))
    assert len(t_det) == 1
    np.testing.assert_allclose(t_det, t_s3, atol=1e-8)


def test_paper_scenario_asc_time_and_neighbourhood():
    """Paper, section 8: ASC at t = 3.04 s; F0* = 50 N gives 2.84 ≤ t ≤ 3.24 s."""
    scn = Scenario()
    t_asc = planned_asc_times(scn)["L1-L2-R1"]
    assert len(t_asc) == 1
    assert t_asc[0] == pytest.approx(3.04, abs=0.01)
    ((t0, t1),) = threshold_windows(scn)
    assert t0 == pytest.approx(2.84, abs=0.02)
    assert t1 == pytest.approx(3.24, abs=0.02)
    assert t0 < t_asc[0] < t1
