"""The wrist force F0 of arm R along its link 2 and the condition it imposes (eqs. 43-49, 57, 58).

For the set L12-R1 (T3L = T2R = T3R = 0, hence λ3L = λ3R = 0) the right wrist force splits into

    λR = F2R (-sin θ12R, cos θ12R) + F0 (cos θ12R, sin θ12R)                    (47, 48)

with F2R = M2R / a2 fixed by the moment balance of link 2R, and F0 the force along link 2R.
The object's moment balance then reads (eq. 46, multiplied by a2 a3)

    H0 := K1 θ̈1R + K2 θ̈2R + K3 θ̈3R + K0 = a2 a3 F0 sin θ3R                      (49)

so F0 = H0 / (a2 a3 sin θ3R) (eq. 57) grows without bound at the ASC sin θ3R = 0.

Derived here anew (see README, errata): with b3 = a3/2 the distance from each wrist to P,
    a3 F3 = I3 θ̈b - b3 m3 sin θb ẍp + b3 cos θb (m3 ÿp + m3 g),
    K1 = a3 cos θ3R I12R + a2 m3 b3 (a1 cos θ23R + a2 cos θ3R + b3) - a2 I3,
    K2 = a3 cos θ3R I2R + a2 m3 b3 (a2 cos θ3R + b3) - a2 I3,
    K3 = a2 (m3 b3² - I3),
    K0 = a3 cos θ3R B2R + a2 m3 b3 (a1 θ̇1R² sin θ23R + a2 θ̇12R² sin θ3R - g cos θb).
The printed Ek F differs (a3 for b3, missing cos θ3R factors, cos θ12R for cos θ23R);
:func:`paper_printed_K` keeps the printed form so that tests can show the difference.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from controller.params import SystemParams

__all__ = ["h0_coefficients", "paper_printed_K", "f0_raw", "f0_bounded", "z0_of"]


def _right(sys: SystemParams, q: np.ndarray, dq: np.ndarray):
    t1, t2, t3 = q[..., 3], q[..., 4], q[..., 5]
    d1, d12 = dq[..., 3], dq[..., 3] + dq[..., 4]
    I12 = sys.m2 * sys.b2 * (sys.a1 * np.cos(t2) + sys.b2)
    I2 = sys.m2 * sys.b2**2
    B2 = sys.m2 * sys.a1 * sys.b2 * np.sin(t2) * d1**2 + sys.m2 * sys.g * sys.b2 * np.cos(t1 + t2)
    return t1, t2, t3, d1, d12, I12, I2, B2


def h0_coefficients(
    sys: SystemParams, q: npt.ArrayLike, dq: npt.ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """K = (K1R, K2R, K3R), K0 and z = sin θ3R of eq. (49) at a state (derived form).

    Args:
        q, dq: (..., 9) consistent state.

    Returns:
        (K (..., 3) in kg m³, K0 (...,) in kg m³/s² = N m², z (...,)).
    """
    q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
    _t1, t2, t3, d1, d12, I12, I2, B2 = _right(sys, q, dq)
    a1, a2, a3, b3, m3, I3 = sys.a1, sys.a2, sys.a3, sys.b3, sys.m3, sys.inertia3
    c3, s3 = np.cos(t3), np.sin(t3)
    c23, s23 = np.cos(t2 + t3), np.sin(t2 + t3)
    K1 = a3 * c3 * I12 + a2 * m3 * b3 * (a1 * c23 + a2 * c3 + b3) - a2 * I3
    K2 = a3 * c3 * I2 + a2 * m3 * b3 * (a2 * c3 + b3) - a2 * I3
    K3 = np.broadcast_to(a2 * (m3 * b3**2 - I3), K1.shape)
    K0 = a3 * c3 * B2 + a2 * m3 * b3 * (
        a1 * d1**2 * s23 + a2 * d12**2 * s3 - sys.g * np.cos(q[..., 8])
    )
    return np.stack([K1, K2, K3], axis=-1), K0, s3


def paper_printed_K(
    sys: SystemParams, q: npt.ArrayLike, dq: npt.ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """K and K0 exactly as printed in the paper's Ek F (for the errata comparison only)."""
    q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
    t1, t2, t3, d1, d12, I12, I2, B2 = _right(sys, q, dq)
    a1, a2, a3, b3, m3, I3 = sys.a1, sys.a2, sys.a3, sys.b3, sys.m3, sys.inertia3
    K1 = a2 * (m3 * a3 * (a1 * np.cos(t1 + t2) + b3) - I3) + a3 * (I12 + m3 * a2**2)
    K2 = a2 * (m3 * a3 * b3 - I3) + a3 * (I2 + m3 * a2**2)
    K3 = np.broadcast_to(a2 * (m3 * a3 * b3 - I3), K1.shape)
    K0 = a3 * (
        B2 * np.cos(t3)
        + m3
        * a2
        * (a1 * d1**2 * np.sin(t2 + t3) + a2 * d12**2 * np.sin(t3) - sys.g * np.cos(q[..., 8]))
    )
    return np.stack([K1, K2, K3], axis=-1), K0


def f0_raw(sys: SystemParams, H0: npt.ArrayLike, z: npt.ArrayLike) -> np.ndarray:
    """F0 = H0 / (a2 a3 z), N (eq. 57); ±inf at z = 0 with H0 ≠ 0, 0 when both vanish.

    Vectorised apart from controller.formulas.signed_ratio (the kernel's and the scalar law's)
    on purpose: kept as the independent reference of tests/test_fast.py."""
    H0, z = np.asarray(H0, dtype=float), np.asarray(z, dtype=float)
    den = sys.a2 * sys.a3 * z
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(den != 0.0, H0 / np.where(den != 0.0, den, 1.0), np.sign(H0) * np.inf)
    return np.where((den == 0.0) & (H0 == 0.0), 0.0, out)


def z0_of(sys: SystemParams, H0: npt.ArrayLike, F0_max: float) -> np.ndarray:
    """z0 = H0 / (2 a2 a3 F0*) (eq. 58), dimensionless."""
    return np.asarray(H0, dtype=float) / (2.0 * sys.a2 * sys.a3 * F0_max)


def f0_bounded(sys: SystemParams, H0: npt.ArrayLike, z: npt.ArrayLike, F0_max: float) -> np.ndarray:
    """F0 = H0 z / (a2 a3 (z² + z0²)), N (eq. 58); |F0| ≤ F0* with equality at |z| = |z0|.

    Finite everywhere, 0 at z = 0 and for H0 = 0 (no division by zero).
    """
    H0, z = np.asarray(H0, dtype=float), np.asarray(z, dtype=float)
    z0 = z0_of(sys, H0, F0_max)
    den = sys.a2 * sys.a3 * (z * z + z0 * z0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0.0, H0 * z / np.where(den > 0.0, den, 1.0), 0.0)
