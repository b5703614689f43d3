"""Scale-free conditioning of the torque solve [B_S | Φ_qᵀ] (choice of actuation sets).

The 9 equations of motion (*) of :mod:`controller.actuation`, [B_S | Φ_qᵀ] [τ_S; λ] = M q̈ + h,
mix units: the six joint rows and the object's rotation row are moment balances (N m), the
object's x and y rows force balances (N); the unknowns are torques (N m), wrist forces (N) and
wrist moments (N m). Their singular values therefore depend on the unit of length. With the
reach of one arm ℓ = a1 + a2 as the length scale,

    Ã = D_r A D_c,   D_r = diag(1/ℓ on the 7 moment rows, 1 on the 2 force rows),
                     D_c = diag(ℓ on the torque and wrist-moment unknowns, 1 on the forces),

is dimensionless (Ã x̃ = D_r b with x̃ = D_c⁻¹ x, every entry in N). The measure of a set is
its inverse condition number

    c_S(q) = σ_min(Ã) / σ_max(Ã) ∈ [0, 1],

0 exactly at an ASC of a non-redundant set (rank loss) and independent of the overall scale of
the torques. For a redundant set (9 x (n_S + 6)) σ_min is the 9th singular value: 0 when the
equations cannot be solved for every right-hand side. Decision (not in the paper): ℓ = a1 + a2.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from controller.actuation import ActuationSet, selection_matrix, system_matrix
from controller.params import SystemParams

__all__ = ["length_scale", "scaled_system_matrix", "inverse_condition"]

_MOMENT_ROWS = (0, 1, 2, 3, 4, 5, 8)
"""Rows of (*) that are moment balances: the six joints and the object's rotation θb."""


def length_scale(sys: SystemParams) -> float:
    """ℓ = a1 + a2, m: the reach of one arm."""
    return float(sys.a1 + sys.a2)


def scaled_system_matrix(
    sys: SystemParams, S: ActuationSet, q: npt.ArrayLike, Phi: np.ndarray | None = None
) -> np.ndarray:
    """Ã = D_r [B_S | Φ_qᵀ] D_c, (..., 9, n_S + 6), dimensionless (see the module text).

    Phi: Φ_q (6, 9) at q if already known (one state only), to save its evaluation.
    """
    ell = length_scale(sys)
    n = len(S.joints)
    rows = np.ones(9)
    rows[list(_MOMENT_ROWS)] = 1.0 / ell
    # unknowns: τ_S (N m), then per wrist (force x, force y, moment)
    cols = np.concatenate([np.full(n, ell), [1.0, 1.0, ell, 1.0, 1.0, ell]])
    A = system_matrix(sys, S, q) if Phi is None else np.hstack([selection_matrix(S), Phi.T])
    return A * rows[:, None] * cols[None, :]


def inverse_condition(
    sys: SystemParams, S: ActuationSet, q: npt.ArrayLike, Phi: np.ndarray | None = None
) -> np.ndarray:
    """c_S(q) = σ_min / σ_max of Ã, (...,), dimensionless in [0, 1]; 0 at an ASC."""
    s = np.linalg.svd(scaled_system_matrix(sys, S, q, Phi), compute_uv=False)
    return s[..., 8] / s[..., 0]
