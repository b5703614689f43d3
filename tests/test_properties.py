"""Numerical guard rails (issue 5, item 5).

1. The law at sin θ3R = 0 exactly: inside the neighbourhood (method "paper") eq. 58 with z = 0
   gives F0 = 0 and finite torques that satisfy all nine equations of motion; outside it, or with
   method "none", an ActuationError names the ASC. Never a ZeroDivisionError or a silent NaN
   (numpy floating-point errors are turned into exceptions around every call).
2. Property-based (hypothesis) over random reachable states and random actuation sets: the torque
   solve returns finite torques that satisfy M q̈ + h = B τ + Φ_qᵀ λ to 1e-9 relative (and agree
   with the paper's closed form, or are the minimum-norm distribution), or reports an ASC, and
   then the ASC measure (σ_min / σ_max of [B_S | Φ_qᵀ]) is small.
3. The same for the law over random states near the planned motion, with θ3R = 0 exactly in a
   share of the examples.
"""

from __future__ import annotations

import math
from itertools import combinations

import numpy as np
import pytest
from hypothesis import assume, event, example, given, settings
from hypothesis import strategies as st

from controller.actuation import (
    NONREDUNDANT_SETS,
    ActuationSet,
    selection_matrix,
    solve_torques,
    solve_torques_paper,
    system_matrix,
)
from controller.dynamics import bias, constraint_bias, constraint_jacobian, mass_matrix
from controller.errors import ActuationError, KinematicsError, SimulationError
from controller.f0 import f0_bounded, f0_raw, h0_coefficients
from controller.kinematics import object_to_joints, right_arm_to_chain
from controller.law import PAPER_SET, ASCLaw
from controller.params import JOINTS, Scenario, SystemParams
from controller.scenario import with_overrides

PROPS = settings(max_examples=200, deadline=None, derandomize=True)
"""Reproducible in CI: derandomized examples, no per-example deadline."""

SETS = NONREDUNDANT_SETS + tuple(
    ActuationSet(c) for n in (4, 5, 6) for c in combinations(JOINTS, n)
)
"""The 20 non-redundant sets and all 22 redundant ones (4-6 joints)."""

RAISE = {"divide": "raise", "invalid": "raise", "over": "raise"}
"""numpy floating-point errors that must not happen silently (underflow is harmless)."""

ASC_RATIO = 1e-8
"""σ_min / σ_max of [B_S | Φ_qᵀ] below which a failed solve counts as an ASC."""


def _eom_residual(sys: SystemParams, S: ActuationSet, q, dq, ddq, tau, lam) -> float:
    """‖M q̈ + h - B τ - Φ_qᵀ λ‖ relative to the size of the terms (|M| |q̈| + |h|, B τ, Φ_qᵀ λ)."""
    M, h = mass_matrix(sys, q), bias(sys, q, dq)
    Bt = selection_matrix(S) @ tau
    Pl = constraint_jacobian(sys, q).T @ lam
    size = np.linalg.norm(np.abs(M) @ np.abs(ddq) + np.abs(h))
    scale = max(size, np.linalg.norm(Bt), np.linalg.norm(Pl))
    return float(np.linalg.norm(M @ ddq + h - Bt - Pl) / scale)


def _closure_residual(sys: SystemParams, q, dq, ddq) -> float:
    """‖Φ_q q̈ + Φ̇_q q̇‖ relative to the size of the terms (|Φ_q| |q̈| + |Φ̇_q q̇|)."""
    Phi = constraint_jacobian(sys, q)
    c = constraint_bias(sys, q, dq)
    size = np.linalg.norm(np.abs(Phi) @ np.abs(ddq) + np.abs(c))
    return float(np.linalg.norm(Phi @ ddq + c) / max(size, 1e-300))


# ---------------------------------------------------------------------------------------------
# 1. sin θ3R = 0 exactly


@pytest.fixture(scope="module")
def paper_law() -> ASCLaw:
    return ASCLaw(Scenario())


def _at_zero(law: ASCLaw, t: float, zero: float = 0.0, ddth: float = 0.0):
    """θR = (θ1R*(t), θ2R*(t), ±0.0) and θ̇R*(t) (+ ddth): a state with sin θ3R = 0 exactly."""
    qs, dqs, _ = law.plan.joints(np.asarray(t))
    thR = [float(qs[3]), float(qs[4]), zero]
    dthR = [float(dqs[3]) + ddth, float(dqs[4]), float(dqs[5]) - ddth]
    assert math.sin(thR[2]) == 0.0
    return thR, dthR


def test_f0_formulas_at_z_zero_exactly():
    sys = SystemParams()
    with np.errstate(**RAISE):
        assert float(f0_bounded(sys, 3.7, 0.0, 50.0)) == 0.0  # eq. 58: H0 z / (...) with z = 0
        assert float(f0_bounded(sys, 0.0, 0.0, 50.0)) == 0.0  # 0/0 guarded
        assert float(f0_raw(sys, 3.7, 0.0)) == math.inf  # eq. 57: unbounded, not an exception
        assert float(f0_raw(sys, -3.7, -0.0)) == -math.inf
        assert float(f0_raw(sys, 0.0, 0.0)) == 0.0


@pytest.mark.parametrize("t", [2.9, 3.038, 3.2])
@pytest.mark.parametrize("zero", [0.0, -0.0])
@pytest.mark.parametrize("ddth", [0.0, 0.3])
def test_law_at_sin_theta3R_zero_inside_the_neighbourhood(paper_law, t, zero, ddth):
    law = paper_law
    assert law.in_window(t)
    thR, dthR = _at_zero(law, t, zero, ddth)
    with np.errstate(**RAISE):
        fast = law.evaluate(t, thR, dthR)
        ref = law.evaluate_reference(t, thR, dthR)
    sys = law.sys
    for out in (fast, ref):
        assert out.in_window and np.all(np.isfinite(out.tau)) and np.all(np.isfinite(out.lam))
        assert out.F0 == 0.0  # eq. 58 with z = 0
        assert math.isinf(out.F0_raw) or out.F0_raw == 0.0  # eq. 57 unbounded there
        # all nine rows, incl. the object's moment balance that eq. 49 / eq. 56 must enforce
        assert _eom_residual(sys, PAPER_SET, out.q, out.dq, out.ddq, out.tau, out.lam) < 1e-9
        assert _closure_residual(sys, out.q, out.dq, out.ddq) < 1e-9
        K, K0, z = h0_coefficients(sys, out.q, out.dq)
        H0 = float(K @ out.ddq[3:6] + K0)
        assert float(z) == 0.0 and abs(H0) <= 1e-9 * (np.abs(K).sum() + abs(float(K0)))
    np.testing.assert_allclose(fast.tau, ref.tau, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(fast.lam, ref.lam, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize(
    "method, t", [("paper", 2.7), ("paper", 3.4), ("none", 3.038), ("none", 2.9)]
)
def test_law_at_sin_theta3R_zero_without_neighbourhood_reports_the_asc(paper_law, method, t):
    law = (
        paper_law
        if method == "paper"
        else ASCLaw(with_overrides(Scenario(), control={"method": "none"}))
    )
    assert not law.in_window(t)
    thR, dthR = _at_zero(law, t)
    for f in (law.evaluate, law.evaluate_reference):
        with (
            np.errstate(**RAISE),
            pytest.raises(ActuationError, match=r"ASC of L1-L2-R1 at t = "),
        ):
            f(t, thR, dthR)


def test_eq56_with_all_K_zero_is_an_actuation_error(paper_law):
    """The only division of eq. 56, by Kᵀ Ŵ⁻¹ K, is guarded."""
    with pytest.raises(ActuationError, match="eq. 56 is degenerate"):
        paper_law._deviation(3.0, (0.0, 0.0, 0.0), 1.0, 0.1, np.zeros(3))


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_law_rejects_a_non_finite_state(paper_law, bad):
    thR, dthR = _at_zero(paper_law, 3.0)
    for f in (paper_law.evaluate, paper_law.evaluate_reference):
        with pytest.raises(SimulationError, match="not finite at t = 3.0000 s"):
            f(3.0, [thR[0], bad, thR[2]], dthR)
        with pytest.raises(SimulationError, match="not finite"):
            f(3.0, thR, [bad, 0.0, 0.0])


# ---------------------------------------------------------------------------------------------
# 2. The torque solve over random reachable states and actuation sets

_unit = st.floats(-1.0, 1.0, allow_nan=False)


@st.composite
def chain_states(draw, sys: SystemParams = SystemParams()):  # noqa: B008 (immutable)
    """A consistent (q, q̇, q̈) of the closed chain, both arms away from |sin θ2j| < 0.05."""
    pose = (draw(st.floats(-0.05, 0.55)), draw(st.floats(-0.1, 0.35)), draw(_unit))
    vel = tuple(0.5 * draw(_unit) for _ in range(3))
    acc = tuple(2.0 * draw(_unit) for _ in range(3))
    elbows = (draw(st.sampled_from([-1, 1])), draw(st.sampled_from([-1, 1])))
    try:
        q, dq, ddq = object_to_joints(sys, np.array(pose), np.array(vel), np.array(acc), elbows)
    except KinematicsError:
        assume(False)
    assume(min(abs(math.sin(q[1])), abs(math.sin(q[4]))) >= 0.05)
    return q, dq, ddq


def _asc_ratio(sys: SystemParams, S: ActuationSet, q) -> float:
    sv = np.linalg.svd(system_matrix(sys, S, q), compute_uv=False)
    return float(sv[-1] / sv[0])


def _exact_asc_state():
    """(q, q̇, q̈) with θ3R = 0.0 exactly at the paper's planned ASC: an exact ASC of L1-L2-R1."""
    law = ASCLaw(with_overrides(Scenario(), control={"method": "none"}))
    thR, dthR = _at_zero(law, 3.038)
    return right_arm_to_chain(law.sys, np.array(thR), np.array(dthR), np.zeros(3), 1)


@PROPS
@given(state=chain_states(), S=st.sampled_from(SETS))
# At the exact ASC (σ_min/σ_max ~ 1e-19) np.linalg.solve returns |τ| ~ 1e15 that satisfy the
# equations to round-off (backward stable): the solve alone cannot tell; the law refuses it
# (test_law_at_sin_theta3R_zero_without_neighbourhood_reports_the_asc).
@example(state=_exact_asc_state(), S=PAPER_SET)
def test_solve_torques_satisfies_the_equations_of_motion_or_reports_an_asc(state, S):
    sys = SystemParams()
    q, dq, ddq = state
    assert _closure_residual(sys, q, dq, ddq) < 1e-9  # the state is consistent
    try:
        with np.errstate(**RAISE):
            tau, lam = solve_torques(sys, S, q, dq, ddq)
    except ActuationError:
        event("solve: ActuationError (ASC)")
        assert _asc_ratio(sys, S, q) < ASC_RATIO
        return
    if not (np.all(np.isfinite(tau)) and np.all(np.isfinite(lam))):
        event("solve: non-finite (ASC)")
        assert _asc_ratio(sys, S, q) < ASC_RATIO
        return
    event(f"solve: finite, {'redundant' if S.redundant else 'non-redundant'} set")
    assert _eom_residual(sys, S, q, dq, ddq, tau, lam) < 1e-9
    ratio = _asc_ratio(sys, S, q)
    if not S.redundant:
        # independent route: the paper's virtual-power closed form Ê' τ = R (eq. 33);
        # forward error ≤ c·eps·cond (measured max 0.85 eps·cond over 1000 random states)
        tp = solve_torques_paper(sys, S, q, dq, ddq)
        err = np.linalg.norm(tau - tp) / np.linalg.norm(tau)
        assert err <= 1e-13 / ratio + 1e-12, (err, 1 / ratio)
    else:
        # minimum norm: τ is orthogonal to the τ-part of the null space of [B_S | Φ_qᵀ]
        A = system_matrix(sys, S, q)
        _, sv, Vt = np.linalg.svd(A)
        N_tau = Vt[9:, : len(S.joints)]  # rows beyond rank 9 span the null space
        assert np.linalg.norm(N_tau @ tau) <= 1e-9 * np.linalg.norm(tau) / max(ratio, 1e-300)


# ---------------------------------------------------------------------------------------------
# 3. The law over random states near the planned motion


@PROPS
@given(
    t=st.one_of(st.floats(0.0, 10.0), st.floats(2.7, 3.4)),  # half of them near the ASC
    dth=st.tuples(*(st.floats(-0.05, 0.05) for _ in range(3))),
    ddth=st.tuples(*(st.floats(-0.5, 0.5) for _ in range(3))),
    exact_zero=st.booleans(),
)
def test_law_gives_finite_torques_that_satisfy_the_dynamics_or_reports_an_asc(
    paper_law, t, dth, ddth, exact_zero
):
    law = paper_law
    qs, dqs, _ = law.plan.joints(np.asarray(t))
    thR = [float(qs[3 + i]) + dth[i] for i in range(3)]
    dthR = [float(dqs[3 + i]) + ddth[i] for i in range(3)]
    if exact_zero:
        assume(abs(thR[2]) < 0.2)  # near the ASC, where θ3R = 0 is a small change
        thR[2] = 0.0
    outs = []
    for f in (law.evaluate, law.evaluate_reference):
        try:
            with np.errstate(**RAISE):
                outs.append(f(t, thR, dthR))
        except KinematicsError:
            assume(False)  # the left arm cannot close the chain: not this property
        except ActuationError:
            # only an exact ASC with no neighbourhood covering t
            assert exact_zero and not law.in_window(t)
            event("law: ActuationError at sin θ3R = 0 outside the neighbourhood")
            return
    event(f"law: finite, in_window={outs[0].in_window}, sin θ3R = 0: {exact_zero}")
    for out in outs:
        assert np.all(np.isfinite(out.tau)) and np.all(np.isfinite(out.lam))
        assert _eom_residual(law.sys, PAPER_SET, out.q, out.dq, out.ddq, out.tau, out.lam) < 1e-9
        if out.in_window:
            assert abs(out.F0) <= law.ctrl.F0_max * (1 + 1e-12)
    np.testing.assert_allclose(outs[0].tau, outs[1].tau, rtol=1e-9, atol=1e-9)
