r"""The chain's dynamics in its three independent coordinates θR (for methods "optimal", "lqr").

The closed chain has 3 degrees of freedom; with θR (the right arm's joints) as coordinates,
every feasible motion is q̇ = J(θR) θ̇R and q̈ = J θ̈R + c(θR, θ̇R), J (9 x 3) the chain's
velocity map (controller.kinematics.right_arm_to_chain: arm R's forward kinematics gives
the object, arm L's inverse kinematics its joints). J spans the null space of Φ_q, so the
virtual power of the multipliers vanishes, Jᵀ Φ_qᵀ λ = 0, and Jᵀ of eq. 27 gives

    M_r θ̈R + h_r = B_r τ_S,     M_r = Jᵀ M J,  h_r = Jᵀ (M c + h),  B_r = Jᵀ B_S,

with M_r symmetric positive definite (kinetic energy), so the **forward dynamics**
θ̈R = M_r⁻¹ (B_r τ_S − h_r) is regular everywhere, ASCs included. A set's ASCs are where
B_r (3 x 3 for three joints: the rows of J at the actuated joints, transposed) is singular:
det B_r = 0 ⇔ det [B_S | Φ_qᵀ] = 0 (tests/test_reduced.py). There the *inverse* dynamics
τ_S = B_r⁻¹ (M_r θ̈R + h_r) needs M_r θ̈R + h_r in the range of B_r: the consistency
condition (eq. 49 for L1-L2-R1). A motion planned through the forward dynamics with bounded
torques satisfies it by construction; that is what methods "optimal" and "lqr" use.

Units: θR in rad, M_r in kg m², h_r and B_r τ in N m (moments about the joints of arm R, the
generalised forces of θR).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from controller.actuation import ActuationSet
from controller.dynamics import bias, mass_matrix
from controller.kinematics import right_arm_to_chain
from controller.params import SystemParams

__all__ = ["velocity_map", "reduced_dynamics", "forward_dynamics", "inverse_dynamics"]


def velocity_map(sys: SystemParams, thR: npt.ArrayLike, dthR: npt.ArrayLike, sigma_L: int):
    """(q, q̇, J, c): the chain state (..., 9), J (..., 9, 3) and c (..., 9) with
    q̈ = J θ̈R + c (q̈ is affine in θ̈R; J's columns are q̈ for θ̈R = e_i at θ̇R = 0).

    Raises:
        KinematicsError: arm L cannot close the chain.
    """
    thR = np.asarray(thR, dtype=float)
    dthR = np.broadcast_to(np.asarray(dthR, dtype=float), thR.shape)
    zero = np.zeros_like(thR)
    q, dq, c = right_arm_to_chain(sys, thR, dthR, zero, sigma_L)
    cols = []
    for i in range(3):
        e = np.zeros_like(thR)
        e[..., i] = 1.0
        cols.append(right_arm_to_chain(sys, thR, zero, e, sigma_L)[2])
    return q, dq, np.stack(cols, axis=-1), c


def reduced_dynamics(sys: SystemParams, S: ActuationSet, thR: npt.ArrayLike,
                     dthR: npt.ArrayLike, sigma_L: int):  # fmt: skip
    """(M_r (..., 3, 3), h_r (..., 3), B_r (..., 3, n_S)) of M_r θ̈R + h_r = B_r τ_S."""
    q, dq, J, c = velocity_map(sys, thR, dthR, sigma_L)
    M = mass_matrix(sys, q)
    h = bias(sys, q, dq)
    JT = np.swapaxes(J, -1, -2)
    Mr = JT @ M @ J
    hr = np.einsum("...ij,...j->...i", JT, np.einsum("...ij,...j->...i", M, c) + h)
    Br = JT[..., :, list(S.indices)]
    return Mr, hr, Br


def forward_dynamics(sys: SystemParams, S: ActuationSet, thR, dthR, tau, sigma_L: int):
    """θ̈R = M_r⁻¹ (B_r τ_S − h_r), rad/s² (regular at every ASC)."""
    Mr, hr, Br = reduced_dynamics(sys, S, thR, dthR, sigma_L)
    rhs = np.einsum("...ij,...j->...i", Br, np.asarray(tau, dtype=float)) - hr
    return np.linalg.solve(Mr, rhs[..., None])[..., 0]


def inverse_dynamics(sys: SystemParams, S: ActuationSet, thR, dthR, ddthR, sigma_L: int):
    """τ_S = B_r⁻¹ (M_r θ̈R + h_r), N m, for a 3-joint set (singular at its ASCs)."""
    Mr, hr, Br = reduced_dynamics(sys, S, thR, dthR, sigma_L)
    rhs = np.einsum("...ij,...j->...i", Mr, np.asarray(ddthR, dtype=float)) + hr
    return np.linalg.solve(Br, rhs[..., None])[..., 0]
