"""One source for the small formulas that the Python modules and the numba kernels share.

Every function here is plain arithmetic on its arguments (the trigonometry is done by the
caller, or by :mod:`math` on floats: those take floats only), so one text serves

- numba: :mod:`controller.compiled.chain` registers each (JITABLE) with numba's
  ``register_jitable``, so a kernel that calls one compiles it into itself, while from Python
  it stays this plain function (this module imports no numba: the Python laws stay numpy
  only, tests/test_layers.py);
- Python floats (controller/compiled/scalar.py, the scalar law's twins of the kernels' blocks;
  controller/law.py, controller/methods/);
- numpy arrays of any shape (controller/dynamics.py: mass_matrix, bias);
- CasADi SX expressions (controller/methods/optimal.py ``_symbolic``: the arm rows of M and h).

Arm j (j = L, R) has joints θ1, θ2 (the third link is part of the object, m3, I3), link
lengths a1, centres of mass b1, b2 from joints 1 and 2, masses m1, m2 (paper, Ek B and Ek D
with the corrections of controller/dynamics.py). Units: m, kg, rad, rad/s, rad/s², N, N m.

Validated independently by tests/test_dynamics.py (a Lagrangian of point masses with finite
differences, which shares no formula with this module) through controller.dynamics.
"""

from __future__ import annotations

import math

import numpy as np


def _jitable(fn):
    """Mark fn as one of the shared formulas (controller.compiled.chain registers each with
    numba's register_jitable where numba is installed; this module imports no numba)."""
    JITABLE.append(fn)
    return fn


JITABLE: list = []
"""The functions of this module that kernels may call (registered by controller.compiled.chain)."""

__all__ = [
    "arm_inertia",
    "arm_rows",
    "wrap",
    "wrap_array",
    "axial_force",
    "signed_ratio",
    "arm_ik",
    "object_from_right",
    "l12r1_route",
    "h0_terms",
]


@_jitable
def arm_inertia(a1, b1, b2, m1, m2, c2):
    """(I1, I12, I2): one arm's 2 x 2 block of M(q), kg m², from c2 = cos θ2.

    I1 = m1 b1² + m2 (a1² + 2 a1 b2 cos θ2 + b2²), I12 = m2 b2 (a1 cos θ2 + b2), I2 = m2 b2².
    """
    I1 = m1 * b1 * b1 + m2 * (a1 * a1 + 2 * a1 * b2 * c2 + b2 * b2)
    I12 = m2 * b2 * (a1 * c2 + b2)
    I2 = m2 * b2 * b2
    return I1, I12, I2


@_jitable
def arm_rows(a1, b1, b2, m1, m2, g, c1, s2, c2, c12, d1, d2, e1, e2):
    """(r1, r2) = the rows of joints 1 and 2 of M q̈ + h for one arm, N m.

    c1 = cos θ1, s2, c2 = sin θ2, cos θ2, c12 = cos(θ1 + θ2); d1, d2 = θ̇1, θ̇2 (rad/s);
    e1, e2 = θ̈1, θ̈2 (rad/s²). With e1 = e2 = 0 they are h1, h2 of controller.dynamics.bias:
    h1 = -m2 a1 b2 sin θ2 θ̇2 (2 θ̇1 + θ̇2) + G1 cos θ1 + G12 cos θ12,
    h2 = m2 a1 b2 sin θ2 θ̇1² + G12 cos θ12, G1 = g (m1 b1 + m2 a1), G12 = m2 g b2.
    """
    I1, I12, I2 = arm_inertia(a1, b1, b2, m1, m2, c2)
    G12c = m2 * g * b2 * c12
    mab = m2 * a1 * b2 * s2
    r1 = I1 * e1 + I12 * e2 - mab * d2 * (2 * d1 + d2) + g * (m1 * b1 + m2 * a1) * c1 + G12c
    r2 = I12 * e1 + I2 * e2 + mab * d1 * d1 + G12c
    return r1, r2


@_jitable
def wrap(a):
    """One angle (float, rad) wrapped to (-π, π]."""
    return math.atan2(math.sin(a), math.cos(a))


def wrap_array(a):
    """Angle(s) (array-like, rad) wrapped to (-π, π], as a float array."""
    a = np.asarray(a, dtype=float)
    return np.arctan2(np.sin(a), np.cos(a))


@_jitable
def axial_force(t12, lx, ly):
    """λR · (cos θ12R, sin θ12R), N: the force of the wrist on link 2R along that link (the F0
    of eqs. 47-48 read off λR = (lx, ly), any actuation set); t12 = θ1R + θ2R, rad."""
    return math.cos(t12) * lx + math.sin(t12) * ly


@_jitable
def signed_ratio(num, den):
    """num / den for floats, with the limit at den = 0: ±inf (the sign of num) where num ≠ 0,
    0 where both vanish (F0 of eq. 57, the internal force f = H / s of a set at an ASC)."""
    if den != 0.0:
        return num / den
    if num == 0.0:
        return 0.0
    return math.copysign(math.inf, num)


@_jitable
def arm_ik(a1, a2, sing, x, y, phi, vx, vy, vphi, ax, ay, aphi, sigma):
    """One arm's closed-form IK (eqs. 4-9; the kernels' and scalar.arm_ik's) of the wrist
    target (x, y, φ) relative to the arm's base and its rates, m, rad, m/s, m/s²; sing is the
    singular bound on |sin θ2|, sigma the elbow sign. Returns (status: 0 ok, 1 out of reach,
    2 singular; θ1..3, θ̇1..3, θ̈1..3)."""
    c2 = (x * x + y * y - a1 * a1 - a2 * a2) / (2.0 * a1 * a2)
    s2sq = 1.0 - c2 * c2
    if not s2sq >= 0.0:
        return 1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    s2 = math.sqrt(s2sq)
    if s2 < sing:
        return 2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    s2 *= sigma
    th2 = math.atan2(s2, c2)
    A = (a1 + a2 * c2) * x + a2 * s2 * y
    B = (a1 + a2 * c2) * y - a2 * s2 * x
    th1 = math.atan2(B, A)
    th3 = wrap(phi - th1 - th2)
    s1, c1 = math.sin(th1), math.cos(th1)
    s12, c12 = math.sin(th1 + th2), math.cos(th1 + th2)
    det = a1 * a2 * s2
    j11, j12, j21, j22 = -a1 * s1 - a2 * s12, -a2 * s12, a1 * c1 + a2 * c12, a2 * c12
    d1 = (j22 * vx - j12 * vy) / det
    d2 = (-j21 * vx + j11 * vy) / det
    d12 = d1 + d2
    bx = ax + a1 * c1 * d1 * d1 + a2 * c12 * d12 * d12
    by = ay + a1 * s1 * d1 * d1 + a2 * s12 * d12 * d12
    dd1 = (j22 * bx - j12 * by) / det
    dd2 = (-j21 * bx + j11 * by) / det
    return 0, th1, th2, th3, d1, d2, vphi - d1 - d2, dd1, dd2, aphi - dd1 - dd2


@_jitable
def object_from_right(a0, a1, a2, b3, t1, t2, t3, d1, d2, d3, e1, e2, e3):
    """The object and arm L's wrist from the right arm's joints θR, θ̇R, θ̈R (rad, rad/s,
    rad/s²): P = base_R + a1 e(θ1) + a2 e(θ12) + b3 e(θ123), θb = θ123 − π wrapped, and
    B = P − b3 e(θb) relative to arm L's base, with their rates; returns (xp, yp, tb, vx, vy,
    ax, ay, bx, by, bvx, bvy, bax, bay) in m, rad, m/s, m/s² (also scalar.chain_from_right)."""
    t12, t123 = t1 + t2, t1 + t2 + t3
    d12, d123 = d1 + d2, d1 + d2 + d3
    e12, e123 = e1 + e2, e1 + e2 + e3
    c1, s1, c12, s12 = math.cos(t1), math.sin(t1), math.cos(t12), math.sin(t12)
    c123, s123 = math.cos(t123), math.sin(t123)
    xp = a0 + a1 * c1 + a2 * c12 + b3 * c123
    yp = a1 * s1 + a2 * s12 + b3 * s123
    vx = -a1 * s1 * d1 - a2 * s12 * d12 - b3 * s123 * d123
    vy = a1 * c1 * d1 + a2 * c12 * d12 + b3 * c123 * d123
    ax = (
        -a1 * (s1 * e1 + c1 * d1 * d1)
        - a2 * (s12 * e12 + c12 * d12 * d12)
        - b3 * (s123 * e123 + c123 * d123 * d123)
    )
    ay = (
        a1 * (c1 * e1 - s1 * d1 * d1)
        + a2 * (c12 * e12 - s12 * d12 * d12)
        + b3 * (c123 * e123 - s123 * d123 * d123)
    )
    tb = wrap(t123 - math.pi)
    c, s = math.cos(tb), math.sin(tb)
    return (xp, yp, tb, vx, vy, ax, ay, xp - b3 * c, yp - b3 * s, vx + b3 * d123 * s,
            vy - b3 * d123 * c, ax + b3 * (e123 * s + d123 * d123 * c),
            ay - b3 * (e123 * c - d123 * d123 * s))  # fmt: skip


@_jitable
def l12r1_route(a1, a2, m3, g, qL1, qL2, qR1, qR2, bL1, bL2, bR1, bR2, ax, ay, F0):
    """Torques (T1L, T2L, T1R), N m, and λ (λ1L, λ2L, λ1R, λ2R), N, of L12-R1 for F0 (eqs.
    34-48) from the joints 1, 2 of both arms, their rows b of M q̈ + h and the object's
    acceleration (ax, ay), m/s² (also scalar.paper_route)."""
    t12 = qR1 + qR2
    c12, s12 = math.cos(t12), math.sin(t12)
    F2R = bR2 / a2
    lR1, lR2 = -F2R * s12 + F0 * c12, F2R * c12 + F0 * s12
    lL1 = -(lR1 + m3 * ax)
    lL2 = -(lR2 + m3 * ay + m3 * g)
    tL12 = qL1 + qL2
    sL1, cL1, sL12, cL12 = math.sin(qL1), math.cos(qL1), math.sin(tL12), math.cos(tL12)
    s1R, c1R = math.sin(qR1), math.cos(qR1)
    T1L = bL1 - (-(a1 * sL1 + a2 * sL12) * lL1 + (a1 * cL1 + a2 * cL12) * lL2)
    T2L = bL2 - (-a2 * sL12 * lL1 + a2 * cL12 * lL2)
    T1R = bR1 - (-(a1 * s1R + a2 * s12) * lR1 + (a1 * c1R + a2 * c12) * lR2)
    return T1L, T2L, T1R, lL1, lL2, lR1, lR2


@_jitable
def h0_terms(a1, a2, a3, b1, b2, b3, m1, m2, m3, I3, g, t1, t2, t3, d1, d2, tb):
    """(K1, K2, K3, K0, z = sin θ3R) of eq. 49 from the right arm's joints and rates and θb
    (also scalar.h0_terms): H0 = K1 θ̈1R + K2 θ̈2R + K3 θ̈3R + K0 = a2 a3 F0 z."""
    d12 = d1 + d2
    c2 = math.cos(t2)
    _, I12, I2 = arm_inertia(a1, b1, b2, m1, m2, c2)
    B2 = arm_rows(a1, b1, b2, m1, m2, g, math.cos(t1), math.sin(t2), c2, math.cos(t1 + t2),
                d1, d2, 0.0, 0.0)[1]  # fmt: skip
    c3, z = math.cos(t3), math.sin(t3)
    c23, s23 = math.cos(t2 + t3), math.sin(t2 + t3)
    K1 = a3 * c3 * I12 + a2 * m3 * b3 * (a1 * c23 + a2 * c3 + b3) - a2 * I3
    K2 = a3 * c3 * I2 + a2 * m3 * b3 * (a2 * c3 + b3) - a2 * I3
    K3 = a2 * (m3 * b3 * b3 - I3)
    K0 = a3 * c3 * B2 + a2 * m3 * b3 * (a1 * d1 * d1 * s23 + a2 * d12 * d12 * z - g * math.cos(tb))
    return K1, K2, K3, K0, z
