"""The paper's ASC method (section 7): F0, its bound, the deviations and the torques."""

from __future__ import annotations

import numpy as np
import pytest

from controller.actuation import ActuationSet, solve_torques
from controller.dynamics import bias, constraint_jacobian, mass_matrix
from controller.f0 import f0_bounded, f0_raw, h0_coefficients, paper_printed_K
from controller.kinematics import right_arm_to_chain
from controller.law import ASCLaw, paper_route_torques, planned_F0
from controller.params import ControlParams, Scenario, SystemParams
from controller.planner import planned_asc_times, simulate

PAPER = ActuationSet(("L1", "L2", "R1"))


def _axial_F0(q, lam):
    """The general solve's wrist force of arm R along link 2R: the F0 of eqs. 47-48."""
    t12 = q[3] + q[4]
    return np.cos(t12) * lam[3] + np.sin(t12) * lam[4]


def test_derived_eq49_matches_general_solve(paper_sys, states):
    for q, dq, ddq, _ in states:
        _, lam = solve_torques(paper_sys, PAPER, q, dq, ddq)
        K, K0, z = h0_coefficients(paper_sys, q, dq)
        F0 = f0_raw(paper_sys, K @ ddq[3:6] + K0, z)
        np.testing.assert_allclose(F0, _axial_F0(q, lam), rtol=1e-9, atol=1e-9)
        assert lam[2] == pytest.approx(0.0, abs=1e-9) and lam[5] == pytest.approx(0.0, abs=1e-9)


def test_printed_ek_f_is_an_erratum(paper_sys, states):
    """The printed K1R..K0 (Ek F) give a different F0: the README's errata table."""
    rel = []
    for q, dq, ddq, _ in states:
        _, lam = solve_torques(paper_sys, PAPER, q, dq, ddq)
        Kp, K0p = paper_printed_K(paper_sys, q, dq)
        F0p = f0_raw(paper_sys, Kp @ ddq[3:6] + K0p, np.sin(q[5]))
        rel.append(abs(F0p - _axial_F0(q, lam)) / abs(_axial_F0(q, lam)))
    assert np.median(rel) > 0.1


@pytest.mark.parametrize("H0", [-2.0, -0.3, 0.01, 0.7])
def test_bounded_F0_never_exceeds_the_saturation(H0):
    sys = SystemParams()
    z = np.linspace(-1, 1, 20001)
    F = f0_bounded(sys, H0, z, 50.0)
    assert np.all(np.abs(F) <= 50.0 * (1 + 1e-12))
    z0 = H0 / (2 * sys.a2 * sys.a3 * 50.0)
    assert abs(f0_bounded(sys, H0, z0, 50.0)) == pytest.approx(50.0, rel=1e-12)
    assert f0_bounded(sys, H0, 0.0, 50.0) == 0.0
    # far from the ASC the bounded form approaches eq. 57
    np.testing.assert_allclose(
        f0_bounded(sys, H0, 0.9, 50.0), f0_raw(sys, H0, 0.9), rtol=2 * (z0 / 0.9) ** 2
    )


def test_bounded_F0_at_H0_zero_is_zero():
    assert f0_bounded(SystemParams(), 0.0, 0.0, 50.0) == 0.0
    assert f0_raw(SystemParams(), 0.0, 0.0) == 0.0
    assert np.isinf(f0_raw(SystemParams(), 1.0, 0.0))


def _law(**control):
    return ASCLaw(Scenario(control=ControlParams(**control)), windows=[(0.0, 10.0)])


@pytest.mark.parametrize("weights", [(1.0, 1.0, 1.0), (1.0, 5.0, 0.2)])
def test_deviation_is_weighted_minimum_norm_solution_of_eq49(weights):
    """Reference: the KKT system of min ½ α̂ᵀWα̂ s.t. K·(α + α̂) + K0 = a2 a3 F0 z."""
    law = _law(weights=weights)
    sys = law.sys
    plan_q, plan_dq, _ = law.plan.joints(np.array(2.95))
    for _k, (dth, off) in enumerate([(0.0, 0.0), (0.05, 0.02), (-0.1, -0.03)]):
        thR = plan_q[3:6] + off
        dthR = plan_dq[3:6] + dth
        out = law.evaluate(2.95, thR, dthR)
        K, K0, z = h0_coefficients(sys, out.q, out.dq)
        H0 = K @ out.alpha + K0
        F0 = f0_bounded(sys, H0, z, 50.0)
        W = np.diag(weights)
        kkt = np.block([[W, K[:, None]], [K[None, :], np.zeros((1, 1))]])
        rhs = np.r_[np.zeros(3), sys.a2 * sys.a3 * F0 * z - H0]
        ref = np.linalg.solve(kkt, rhs)[:3]
        np.testing.assert_allclose(out.alpha_hat, ref, rtol=1e-10, atol=1e-12)
        # eq. 49 holds with the bounded F0 for the deviated accelerations
        assert K @ out.ddq[3:6] + K0 == pytest.approx(
            sys.a2 * sys.a3 * F0 * z, rel=1e-10, abs=1e-14
        )
        assert out.F0 == pytest.approx(F0, rel=1e-12)


def test_fast_path_matches_reference_in_and_out_of_window():
    scn = Scenario()
    law = ASCLaw(scn)
    rng = np.random.default_rng(7)
    for t in (0.5, 2.9, 3.0, 3.1, 6.0):
        q, dq, _ = law.plan.joints(np.array(t))
        thR = q[3:6] + rng.normal(0, 0.01, 3)
        dthR = dq[3:6] + rng.normal(0, 0.05, 3)
        a, b = law.evaluate(t, thR, dthR), law.evaluate_reference(t, thR, dthR)
        assert a.in_window == b.in_window
        for name in ("tau", "lam", "alpha", "alpha_hat", "q", "dq", "ddq"):
            ref = getattr(b, name)
            np.testing.assert_allclose(
                getattr(a, name),
                ref,
                rtol=1e-10,
                atol=1e-10 * (1 + np.abs(ref).max()),
                err_msg=name,
            )
        assert a.F0 == pytest.approx(b.F0, rel=1e-10)


def test_paper_route_with_raw_F0_equals_general_solve(paper_sys, states):
    scn = Scenario()
    for q, dq, ddq, _ in states:
        K, K0, z = h0_coefficients(paper_sys, q, dq)
        F0 = float(f0_raw(paper_sys, K @ ddq[3:6] + K0, z))
        tau, lam = paper_route_torques(scn, q, dq, ddq, F0)
        tau_g, lam_g = solve_torques(paper_sys, PAPER, q, dq, ddq)
        np.testing.assert_allclose(tau, tau_g, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(lam, lam_g, rtol=1e-9, atol=1e-9)


def test_law_is_finite_exactly_at_the_asc():
    """sin θ3R = 0 exactly: bounded F0 = 0, finite torques that satisfy all 9 equations."""
    law = _law()
    sys = law.sys
    thR = np.array([1.7, 2.0, 0.0])
    q, dq, _ = right_arm_to_chain(sys, thR, np.array([0.1, -0.1, 0.05]), np.zeros(3), 1)
    assert np.sin(q[5]) == 0.0
    out = law.evaluate(3.0, q[3:6], dq[3:6])
    assert out.F0 == 0.0 and np.isinf(out.F0_raw) or out.F0_raw == 0.0
    assert np.all(np.isfinite(out.tau))
    b = mass_matrix(sys, out.q) @ out.ddq + bias(sys, out.q, out.dq)
    B = np.eye(9)[:, [0, 1, 3]]
    res = B @ out.tau + constraint_jacobian(sys, out.q).T @ out.lam - b
    np.testing.assert_allclose(res, 0.0, atol=1e-10)


def test_paper_run_keeps_F0_and_torques_bounded_through_the_asc():
    scn = Scenario()
    r = simulate(scn)
    assert r.completed, r.error
    ((t0, t1),) = r.windows
    assert t0 < r.t_asc[0] < t1
    assert np.all(np.abs(r.F0) <= scn.control.F0_max * (1 + 1e-9))
    assert np.all(np.isfinite(r.tau))
    assert np.max(np.abs(r.tau)) < 40.0  # N m; measured ~20 N m (README table)
    assert r.in_window.any() and not r.in_window[r.t < t0 - 1e-9].any()
    # away from the neighbourhood the chain is back on the planned path
    assert np.max(r.path_deviation()[r.t > 6.0]) < 1e-4


def test_F0_without_the_method_grows_like_one_over_distance_to_asc():
    scn = Scenario()
    t_asc = planned_asc_times(scn)["L1-L2-R1"][0]
    d = np.array([1e-2, 1e-3, 1e-4, 1e-5])
    F = np.abs(planned_F0(scn, t_asc - d))
    assert np.all(np.diff(F) > 0)
    assert F[-1] > 1e6  # N
    # |F0| · d tends to a finite nonzero limit: F0 ~ 1/(t - t_asc)
    c = F * d
    np.testing.assert_allclose(c[1:], c[-1], rtol=0.05)
    # and the torques the plan requires with the plain law grow the same way
    law = ASCLaw(Scenario(control=ControlParams(method="none")))
    peaks = []
    for dd in d:
        q, dq, _ = law.plan.joints(np.array(t_asc - dd))
        peaks.append(np.max(np.abs(law.evaluate(t_asc - dd, q[3:6], dq[3:6]).tau)))
    np.testing.assert_allclose(np.array(peaks[1:]) * d[1:], peaks[-1] * d[-1], rtol=0.05)
