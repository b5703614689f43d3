"""Lagrangian dynamics of the closed chain with multipliers (paper, section 5).

The equations of motion over the 9 generalized coordinates q (eq. 27, derived anew here) are

    M(q) q̈ + h(q, q̇) = B τ + Φ_q(q)ᵀ λ,        Φ(q) = 0  (6 constraints, eqs. 10-12)

with λ = [λ1L λ2L λ3L λ1R λ2R λ3R]: the force (x, y) and moment that the object side (third
link + object) exerts on link 2 of each arm at its wrist. The constraint rows are
φ1j, φ2j = (wrist of arm j from its joints) - (wrist from the object pose), φ3j = θ123j - θj.

Kinetic energy (paper Ek B, with the θ̇1 factor of I1 that the print shows as θ̇2):
K12j = ½ I1(θ2) θ̇1² + ½ I2 θ̇2² + I12(θ2) θ̇1 θ̇2, I1 = m1 b1² + m2 (a1² + 2 a1 b2 cos θ2 + b2²),
I2 = m2 b2², I12 = m2 b2 (a1 cos θ2 + b2); K3 = ½ m3 (ẋp² + ẏp²) + ½ I3 θ̇b².
Velocity terms (paper Ek D, with B2j corrected from 2 m2 a1 b2 θ̇2² sin θ2 to the standard
m2 a1 b2 θ̇1² sin θ2): h1j = -m2 a1 b2 sin θ2 θ̇2 (2 θ̇1 + θ̇2) + G1 cos θ1 + G12 cos θ12,
h2j = m2 a1 b2 sin θ2 θ̇1² + G12 cos θ12, h3j = 0; object: (0, m3 g, 0).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from controller.formulas import arm_inertia, arm_rows, wrap_array
from controller.params import SystemParams

__all__ = [
    "mass_matrix",
    "bias",
    "constraint",
    "constraint_jacobian",
    "constraint_bias",
    "kinetic_energy",
    "potential_energy",
]

_ARM = (("L", 0, -1.0), ("R", 3, 1.0))  # name, first index in q, side sign s_j (B = P - b3 e)


def mass_matrix(sys: SystemParams, q: npt.ArrayLike) -> np.ndarray:
    """M(q), (..., 9, 9), kg m² / kg. The θ3j rows are zero: the third links are in m3."""
    q = np.asarray(q, dtype=float)
    M = np.zeros(q.shape[:-1] + (9, 9))
    for _, k, _s in _ARM:
        I1, I12, I2 = arm_inertia(sys.a1, sys.b1, sys.b2, sys.m1, sys.m2, np.cos(q[..., k + 1]))
        M[..., k, k] = I1
        M[..., k, k + 1] = M[..., k + 1, k] = I12
        M[..., k + 1, k + 1] = I2
    M[..., 6, 6] = M[..., 7, 7] = sys.m3
    M[..., 8, 8] = sys.inertia3
    return M


def bias(sys: SystemParams, q: npt.ArrayLike, dq: npt.ArrayLike) -> np.ndarray:
    """h(q, q̇): Coriolis, centrifugal and gravity terms, (..., 9), N m / N."""
    q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
    h = np.zeros(np.broadcast_shapes(q.shape, dq.shape))
    for _, k, _s in _ARM:
        t1, t2 = q[..., k], q[..., k + 1]
        h[..., k], h[..., k + 1] = arm_rows(
            sys.a1, sys.b1, sys.b2, sys.m1, sys.m2, sys.g, np.cos(t1), np.sin(t2), np.cos(t2),
            np.cos(t1 + t2), dq[..., k], dq[..., k + 1], 0.0, 0.0
        )  # fmt: skip
    h[..., 7] = sys.m3 * sys.g
    return h


def constraint(sys: SystemParams, q: npt.ArrayLike) -> np.ndarray:
    """Φ(q), (..., 6): closure errors [φ1L φ2L φ3L φ1R φ2R φ3R] in m, m, rad (eqs. 10-12).

    φ3j is wrapped to (-π, π].
    """
    q = np.asarray(q, dtype=float)
    out = np.zeros(q.shape[:-1] + (6,))
    tb = q[..., 8]
    for i, (_, k, s) in enumerate(_ARM):
        t1, t12 = q[..., k], q[..., k] + q[..., k + 1]
        base_x = 0.0 if k == 0 else sys.a0
        xj = q[..., 6] + s * sys.b3 * np.cos(tb) - base_x
        yj = q[..., 7] + s * sys.b3 * np.sin(tb)
        out[..., 3 * i] = sys.a1 * np.cos(t1) + sys.a2 * np.cos(t12) - xj
        out[..., 3 * i + 1] = sys.a1 * np.sin(t1) + sys.a2 * np.sin(t12) - yj
        d = q[..., k] + q[..., k + 1] + q[..., k + 2] - tb - (np.pi if k else 0.0)
        out[..., 3 * i + 2] = wrap_array(d)
    return out


def constraint_jacobian(sys: SystemParams, q: npt.ArrayLike) -> np.ndarray:
    """Φ_q(q) = ∂Φ/∂q, (..., 6, 9) (paper Ek C: Φ_ikj, Φ_10j, Φ_20j)."""
    q = np.asarray(q, dtype=float)
    J = np.zeros(q.shape[:-1] + (6, 9))
    tb = q[..., 8]
    for i, (_, k, s) in enumerate(_ARM):
        r = 3 * i
        t1, t12 = q[..., k], q[..., k] + q[..., k + 1]
        s1, c1, s12, c12 = np.sin(t1), np.cos(t1), np.sin(t12), np.cos(t12)
        J[..., r, k] = -(sys.a1 * s1 + sys.a2 * s12)
        J[..., r, k + 1] = -sys.a2 * s12
        J[..., r + 1, k] = sys.a1 * c1 + sys.a2 * c12
        J[..., r + 1, k + 1] = sys.a2 * c12
        J[..., r + 2, k : k + 3] = 1.0
        J[..., r, 6] = -1.0
        J[..., r + 1, 7] = -1.0
        J[..., r, 8] = s * sys.b3 * np.sin(tb)
        J[..., r + 1, 8] = -s * sys.b3 * np.cos(tb)
        J[..., r + 2, 8] = -1.0
    return J


def constraint_bias(sys: SystemParams, q: npt.ArrayLike, dq: npt.ArrayLike) -> np.ndarray:
    """Φ̇_q q̇, (..., 6): the velocity-product term of Φ_q q̈ + Φ̇_q q̇ = 0, m/s², rad/s²."""
    q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
    out = np.zeros(np.broadcast_shapes(q.shape[:-1], dq.shape[:-1]) + (6,))
    tb, dtb = q[..., 8], dq[..., 8]
    for i, (_, k, s) in enumerate(_ARM):
        t1, t12 = q[..., k], q[..., k] + q[..., k + 1]
        d1, d12 = dq[..., k], dq[..., k] + dq[..., k + 1]
        out[..., 3 * i] = -(sys.a1 * np.cos(t1) * d1**2 + sys.a2 * np.cos(t12) * d12**2) + (
            s * sys.b3 * np.cos(tb) * dtb**2
        )
        out[..., 3 * i + 1] = -(sys.a1 * np.sin(t1) * d1**2 + sys.a2 * np.sin(t12) * d12**2) + (
            s * sys.b3 * np.sin(tb) * dtb**2
        )
    return out


def kinetic_energy(sys: SystemParams, q: npt.ArrayLike, dq: npt.ArrayLike) -> np.ndarray:
    """K(q, q̇) = ½ q̇ᵀ M q̇, J (eq. 13)."""
    dq = np.asarray(dq, dtype=float)
    return 0.5 * np.einsum("...i,...ij,...j->...", dq, mass_matrix(sys, q), dq)


def potential_energy(sys: SystemParams, q: npt.ArrayLike) -> np.ndarray:
    """U(q) = Σj (G1 sin θ1j + G12 sin θ12j) + m3 g y_p, J (eq. 14, Ek B)."""
    q = np.asarray(q, dtype=float)
    G1 = sys.g * (sys.m1 * sys.b1 + sys.m2 * sys.a1)
    G12 = sys.m2 * sys.g * sys.b2
    U = sys.m3 * sys.g * q[..., 7]
    for _, k, _s in _ARM:
        U = U + G1 * np.sin(q[..., k]) + G12 * np.sin(q[..., k] + q[..., k + 1])
    return U
