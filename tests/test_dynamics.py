"""Dynamics against an independent Lagrangian of point masses, and energy balance.

The reference builds the kinetic and potential energy from the world positions of the point
masses (link 1 at b1, link 2 at b2 beyond the elbow, the object's m3 and I3 at P) and takes
every derivative by central finite differences; it shares no formula with controller.dynamics.
"""

from __future__ import annotations

import numpy as np

from controller.actuation import ActuationSet, solve_torques
from controller.dynamics import (
    bias,
    constraint,
    constraint_bias,
    constraint_jacobian,
    mass_matrix,
)
from controller.params import Scenario, TrajectoryParams
from controller.trajectory import PlannedMotion


def _points(sys, q):
    """World positions (x, y) of the four link point masses and P."""
    out = []
    for k, base in ((0, 0.0), (3, sys.a0)):
        t1, t12 = q[k], q[k] + q[k + 1]
        out.append(np.array([base + sys.b1 * np.cos(t1), sys.b1 * np.sin(t1)]))
        out.append(
            np.array(
                [
                    base + sys.a1 * np.cos(t1) + sys.b2 * np.cos(t12),
                    sys.a1 * np.sin(t1) + sys.b2 * np.sin(t12),
                ]
            )
        )
    out.append(q[6:8].copy())
    return out


def _masses(sys):
    return [sys.m1, sys.m2, sys.m1, sys.m2, sys.m3]


def _jacobians(sys, q, h=1e-6):
    """∂p_i/∂q by central differences, list of (2, 9)."""
    J = [np.zeros((2, 9)) for _ in range(5)]
    for n in range(9):
        e = np.zeros(9)
        e[n] = h
        pp, pm = _points(sys, q + e), _points(sys, q - e)
        for i in range(5):
            J[i][:, n] = (pp[i] - pm[i]) / (2 * h)
    return J


def _M_ref(sys, q):
    M = sum(m * Ji.T @ Ji for m, Ji in zip(_masses(sys), _jacobians(sys, q), strict=False))
    M[8, 8] += sys.inertia3
    return M


def _U_ref(sys, q):
    return sys.g * sum(m * p[1] for m, p in zip(_masses(sys), _points(sys, q), strict=False))


def _h_ref(sys, q, dq, h=1e-5):
    """Euler-Lagrange velocity and gravity terms: Ṁ q̇ - ∂K/∂q + ∂U/∂q."""
    dM = np.zeros((9, 9, 9))  # dM[n] = ∂M/∂q_n
    dU = np.zeros(9)
    for n in range(9):
        e = np.zeros(9)
        e[n] = h
        dM[n] = (_M_ref(sys, q + e) - _M_ref(sys, q - e)) / (2 * h)
        dU[n] = (_U_ref(sys, q + e) - _U_ref(sys, q - e)) / (2 * h)
    Mdot = np.einsum("nij,n->ij", dM, dq)
    dKdq = 0.5 * np.einsum("i,nij,j->n", dq, dM, dq)
    return Mdot @ dq - dKdq + dU


def test_mass_matrix_matches_point_mass_lagrangian(paper_sys, states):
    for q, _dq, _ddq, _el in states[:10]:
        np.testing.assert_allclose(mass_matrix(paper_sys, q), _M_ref(paper_sys, q), atol=1e-9)


def test_bias_matches_euler_lagrange_differences(paper_sys, states):
    for q, dq, _ddq, _el in states[:10]:
        np.testing.assert_allclose(bias(paper_sys, q, dq), _h_ref(paper_sys, q, dq), atol=1e-6)


def test_bias_velocity_term_is_not_the_printed_B2j(paper_sys):
    """The paper's B2j = 2 m2 a1 b2 θ̇2² sin θ2 (Ek D) is an erratum: with θ̇2 = 0 and θ̇1 ≠ 0
    the reference still has the centrifugal m2 a1 b2 θ̇1² sin θ2 that the print lacks."""
    s = paper_sys
    q = np.array([0.3, 1.1, 0.0, 0, 0, 0, 0, 0, 0])
    dq = np.array([2.0, 0.0, 0, 0, 0, 0, 0, 0, 0])
    h_ref = _h_ref(s, q, dq)
    gravity = _h_ref(s, q, np.zeros(9))
    centrifugal = h_ref[1] - gravity[1]
    np.testing.assert_allclose(centrifugal, s.m2 * s.a1 * s.b2 * 4.0 * np.sin(1.1), rtol=1e-5)
    printed = 2 * s.m2 * s.a1 * s.b2 * 0.0**2 * np.sin(1.1)
    assert abs(centrifugal - printed) > 0.5 * abs(centrifugal)  # the print misses it entirely


def test_constraint_jacobian_and_bias_match_differences(paper_sys, states):
    h = 1e-6
    for q, dq, _ddq, _el in states[:10]:
        np.testing.assert_allclose(constraint(paper_sys, q), 0.0, atol=1e-12)
        J = constraint_jacobian(paper_sys, q)
        Jfd = np.stack(
            [
                (constraint(paper_sys, q + h * e) - constraint(paper_sys, q - h * e)) / (2 * h)
                for e in np.eye(9)
            ],
            axis=-1,
        )
        np.testing.assert_allclose(J, Jfd, atol=1e-8)
        Jdot_dq = (
            (
                constraint_jacobian(paper_sys, q + h * dq)
                - constraint_jacobian(paper_sys, q - h * dq)
            )
            @ dq
            / (2 * h)
        )
        np.testing.assert_allclose(constraint_bias(paper_sys, q, dq), Jdot_dq, atol=1e-8)


def _simpson(y, dx):
    assert len(y) % 2 == 1
    return dx / 3 * (y[0] + y[-1] + 4 * y[1:-1:2].sum() + 2 * y[2:-1:2].sum())


def _energy_ref(sys, q, dq):
    return 0.5 * dq @ _M_ref(sys, q) @ dq + _U_ref(sys, q)


def test_energy_balance_along_planned_motion_with_bounded_set():
    """Net actuator work = ΔK + ΔU (no friction, no external force), here for L1-L2-L3, which has
    no ASC on this motion, and for the redundant set L1-L2-R1-R2 through the L12-R1 ASC."""
    scn = Scenario(trajectory=TrajectoryParams(duration=4.0, velocity=(0.0416, 0.0208, 0.05)))
    PlannedMotion(scn.system, scn.trajectory)
    # a non-constant-speed motion: s(t) = t + 0.3 sin t, so the object accelerates
    t = np.linspace(0.0, 4.0, 4001)
    s, ds, dds = t + 0.3 * np.sin(t), 1 + 0.3 * np.cos(t), -0.3 * np.sin(t)
    p0, v = np.array(scn.trajectory.start), np.array(scn.trajectory.velocity)
    from controller.kinematics import object_to_joints

    q, dq, ddq = object_to_joints(
        scn.system, p0 + v * s[:, None], v * ds[:, None], v * dds[:, None], scn.trajectory.elbows
    )
    for joints in (("L1", "L2", "L3"), ("L1", "L2", "R1", "R2")):
        S = ActuationSet(joints)
        tau, _ = solve_torques(scn.system, S, q, dq, ddq)
        power = (tau * dq[:, list(S.indices)]).sum(axis=1)
        work = _simpson(power, t[1] - t[0])
        dE = _energy_ref(scn.system, q[-1], dq[-1]) - _energy_ref(scn.system, q[0], dq[0])
        np.testing.assert_allclose(work, dE, rtol=1e-6, err_msg=S.name)
