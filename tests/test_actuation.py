"""The general torque solve against the paper's closed form Ê and an independent null-space
solve."""

from __future__ import annotations

import numpy as np
import pytest

from controller.actuation import (
    NONREDUNDANT_SETS,
    ActuationSet,
    paper_torque_matrix,
    paper_virtual_velocities,
    solve_torques,
    solve_torques_paper,
    system_matrix,
)
from controller.dynamics import bias, constraint_jacobian, mass_matrix
from controller.errors import ActuationError


def test_there_are_twenty_nonredundant_sets():
    assert len(NONREDUNDANT_SETS) == 20
    assert len({S.name for S in NONREDUNDANT_SETS}) == 20


@pytest.mark.parametrize(
    "spec, message",
    [
        (("L1", "L2"), "at least 3"),
        (("L1", "L1", "R1"), "repeated"),
        (("L1", "L2", "X9"), "unknown joint"),
    ],
)
def test_invalid_sets_are_rejected(spec, message):
    with pytest.raises(ActuationError, match=message):
        ActuationSet(spec)


def test_set_is_kept_in_canonical_order():
    assert ActuationSet.parse("R1-L2-L1").name == "L1-L2-R1"


def test_solve_satisfies_all_nine_equations(paper_sys, states):
    for q, dq, ddq, _ in states:
        b = mass_matrix(paper_sys, q) @ ddq + bias(paper_sys, q, dq)
        for S in NONREDUNDANT_SETS:
            tau, lam = solve_torques(paper_sys, S, q, dq, ddq)
            x = np.concatenate([tau, lam])
            np.testing.assert_allclose(
                system_matrix(paper_sys, S, q) @ x, b, atol=1e-9 * (1 + np.abs(x).max())
            )


def test_paper_E_rows_are_feasible_motions(paper_sys, states):
    """Each row of Ê (Ek E) with the object velocity it implies satisfies Φ_q q̇ = 0."""
    for q, *_ in states:
        V = paper_virtual_velocities(paper_sys, q)
        np.testing.assert_allclose(constraint_jacobian(paper_sys, q) @ V.T, 0.0, atol=1e-12)
        assert np.linalg.matrix_rank(paper_torque_matrix(paper_sys, q), tol=1e-9) == 3


def test_general_solve_matches_paper_closed_form_for_all_sets(paper_sys, states):
    for q, dq, ddq, _ in states:
        for S in NONREDUNDANT_SETS:
            tau, _ = solve_torques(paper_sys, S, q, dq, ddq)
            tau_paper = solve_torques_paper(paper_sys, S, q, dq, ddq)
            scale = 1.0 + np.abs(tau).max()
            np.testing.assert_allclose(tau_paper, tau, atol=1e-9 * scale, err_msg=S.name)


def test_reduced_determinants_are_proportional_across_sets(paper_sys, states):
    """det Ê'_S / det A_S is the same for every set at one q: both vanish at the same ASCs."""
    for q, *_ in states[:10]:
        E = paper_torque_matrix(paper_sys, q)
        ratios = []
        for S in NONREDUNDANT_SETS:
            dA = np.linalg.det(system_matrix(paper_sys, S, q))
            if abs(dA) > 1e-6:
                ratios.append(np.linalg.det(E[:, list(S.indices)]) / dA)
        np.testing.assert_allclose(ratios, ratios[0], rtol=1e-7)


@pytest.mark.parametrize(
    "joints",
    [("L1", "L2", "R1", "R2"), ("L1", "L2", "L3", "R1", "R2"), tuple("L1 L2 L3 R1 R2 R3".split())],
)
def test_redundant_sets_give_minimum_norm_torques(paper_sys, states, joints):
    """Reference: τ = pinv(Tᵀ B_S) Tᵀ b with T an orthonormal null-space basis of Φ_q (SVD)."""
    S = ActuationSet(joints)
    for q, dq, ddq, _ in states[:10]:
        tau, lam = solve_torques(paper_sys, S, q, dq, ddq)
        b = mass_matrix(paper_sys, q) @ ddq + bias(paper_sys, q, dq)
        _, _, vt = np.linalg.svd(constraint_jacobian(paper_sys, q))
        T = vt[6:].T  # 9 x 3, Φ_q T = 0
        B = np.eye(9)[:, list(S.indices)]
        ref = np.linalg.lstsq(T.T @ B, T.T @ b, rcond=None)[0]
        np.testing.assert_allclose(tau, ref, atol=1e-9 * (1 + np.abs(ref).max()))
        np.testing.assert_allclose(
            B @ tau + constraint_jacobian(paper_sys, q).T @ lam, b, atol=1e-9
        )
