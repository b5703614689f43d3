"""Scalar fast path of the per-step kinematics and the L12-R1 torque route.

The same formulas as :mod:`controller.kinematics`, :mod:`controller.f0` and
:func:`controller.law.paper_route_torques`, written with :mod:`math` on floats so that one
evaluation of the law costs microseconds, not the overhead of a hundred small numpy calls.
The vectorised modules stay the reference; ``tests/test_scalar.py`` compares the two to 1e-12.
"""

from __future__ import annotations

import math

from controller.errors import KinematicsError
from controller.kinematics import SINGULAR_SIN_THETA2
from controller.params import SystemParams

__all__ = ["arm_ik", "chain_from_right", "h0_terms", "paper_route"]


def arm_ik(
    sys: SystemParams, x, y, phi, vx, vy, vphi, ax, ay, aphi, sigma: int, arm: str, t: float
):
    """One arm's inverse position/velocity/acceleration; returns 9 floats (θ1..3, θ̇1..3, θ̈1..3)."""
    a1, a2 = sys.a1, sys.a2
    c2 = (x * x + y * y - a1 * a1 - a2 * a2) / (2.0 * a1 * a2)
    s2sq = 1.0 - c2 * c2
    if not s2sq >= 0.0:
        raise KinematicsError(
            f"arm {arm} is out of reach at t = {t:.4f} s (wrist at ({x:.4f}, {y:.4f}) m "
            "from its base)",
            arm=arm,
            t=t,
        )
    s2 = math.sqrt(s2sq)
    if s2 < SINGULAR_SIN_THETA2:
        raise KinematicsError(
            f"arm {arm} is singular at t = {t:.4f} s (wrist at ({x:.4f}, {y:.4f}) m from its base)",
            arm=arm,
            t=t,
        )
    s2 *= sigma
    th2 = math.atan2(s2, c2)
    A = (a1 + a2 * c2) * x + a2 * s2 * y
    B = (a1 + a2 * c2) * y - a2 * s2 * x
    th1 = math.atan2(B, A)
    th3 = phi - th1 - th2
    th3 = math.atan2(math.sin(th3), math.cos(th3))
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
    return th1, th2, th3, d1, d2, vphi - d1 - d2, dd1, dd2, aphi - dd1 - dd2


def object_ik(sys: SystemParams, pose, dpose, ddpose, elbows, t: float):
    """(q, q̇, q̈) as 9-lists from the object's motion (scalar twin of object_to_joints)."""
    xp, yp, tb = pose
    vx, vy, wb = dpose
    ax, ay, ab = ddpose
    c, s = math.cos(tb), math.sin(tb)
    out = []
    for arm, sgn, base, off, sigma in (
        ("L", -1.0, 0.0, 0.0, elbows[0]),
        ("R", 1.0, sys.a0, math.pi, elbows[1]),
    ):
        b3 = sgn * sys.b3
        out.append(
            arm_ik(
                sys,
                xp + b3 * c - base,
                yp + b3 * s,
                tb + off,
                vx - b3 * wb * s,
                vy + b3 * wb * c,
                wb,
                ax - b3 * (ab * s + wb * wb * c),
                ay + b3 * (ab * c - wb * wb * s),
                ab,
                sigma,
                arm,
                t,
            )
        )
    L, R = out
    q = [*L[0:3], *R[0:3], xp, yp, tb]
    dq = [*L[3:6], *R[3:6], vx, vy, wb]
    ddq = [*L[6:9], *R[6:9], ax, ay, ab]
    return q, dq, ddq


def chain_from_right(sys: SystemParams, thR, dthR, ddthR, sigma_L: int, t: float):
    """(q, q̇, q̈) as 9-lists from the right arm's joints (scalar twin of right_arm_to_chain)."""
    a1, a2, b3 = sys.a1, sys.a2, sys.b3
    t1, t2, t3 = thR
    d1, d2, d3 = dthR
    e1, e2, e3 = ddthR
    t12, t123 = t1 + t2, t1 + t2 + t3
    d12, d123 = d1 + d2, d1 + d2 + d3
    e12, e123 = e1 + e2, e1 + e2 + e3
    c1, s1, c12, s12 = math.cos(t1), math.sin(t1), math.cos(t12), math.sin(t12)
    c123, s123 = math.cos(t123), math.sin(t123)
    # P = base_R + a1 e(θ1) + a2 e(θ12) + b3 e(θ123)
    xp = sys.a0 + a1 * c1 + a2 * c12 + b3 * c123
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
    tb = t123 - math.pi
    tb = math.atan2(math.sin(tb), math.cos(tb))
    c, s = math.cos(tb), math.sin(tb)
    L = arm_ik(
        sys,
        xp - b3 * c,
        yp - b3 * s,
        tb,
        vx + b3 * d123 * s,
        vy - b3 * d123 * c,
        d123,
        ax + b3 * (e123 * s + d123 * d123 * c),
        ay - b3 * (e123 * c - d123 * d123 * s),
        e123,
        sigma_L,
        "L",
        t,
    )
    q = [L[0], L[1], L[2], t1, t2, t3, xp, yp, tb]
    dq = [L[3], L[4], L[5], d1, d2, d3, vx, vy, d123]
    ddq = [L[6], L[7], L[8], e1, e2, e3, ax, ay, e123]
    return q, dq, ddq


def h0_terms(sys: SystemParams, q, dq):
    """(K1, K2, K3, K0, z) of eq. (49), derived form (scalar twin of h0_coefficients)."""
    a1, a2, a3, b3, m3, I3 = sys.a1, sys.a2, sys.a3, sys.b3, sys.m3, sys.inertia3
    t1, t2, t3 = q[3], q[4], q[5]
    d1, d12 = dq[3], dq[3] + dq[4]
    I12 = sys.m2 * sys.b2 * (a1 * math.cos(t2) + sys.b2)
    I2 = sys.m2 * sys.b2 * sys.b2
    B2 = sys.m2 * a1 * sys.b2 * math.sin(t2) * d1 * d1 + sys.m2 * sys.g * sys.b2 * math.cos(t1 + t2)
    c3, s3 = math.cos(t3), math.sin(t3)
    c23, s23 = math.cos(t2 + t3), math.sin(t2 + t3)
    K1 = a3 * c3 * I12 + a2 * m3 * b3 * (a1 * c23 + a2 * c3 + b3) - a2 * I3
    K2 = a3 * c3 * I2 + a2 * m3 * b3 * (a2 * c3 + b3) - a2 * I3
    K3 = a2 * (m3 * b3 * b3 - I3)
    K0 = a3 * c3 * B2 + a2 * m3 * b3 * (
        a1 * d1 * d1 * s23 + a2 * d12 * d12 * s3 - sys.g * math.cos(q[8])
    )
    return K1, K2, K3, K0, s3


def _arm_rows(sys: SystemParams, th1, th2, d1, d2, e1, e2):
    """(M q̈ + h) rows of joints 1 and 2 of one arm."""
    a1, b1, b2, m1, m2 = sys.a1, sys.b1, sys.b2, sys.m1, sys.m2
    c2, s2 = math.cos(th2), math.sin(th2)
    I1 = m1 * b1 * b1 + m2 * (a1 * a1 + 2 * a1 * b2 * c2 + b2 * b2)
    I12 = m2 * b2 * (a1 * c2 + b2)
    I2 = m2 * b2 * b2
    G1 = sys.g * (m1 * b1 + m2 * a1)
    G12c = m2 * sys.g * b2 * math.cos(th1 + th2)
    mab = m2 * a1 * b2 * s2
    r1 = I1 * e1 + I12 * e2 - mab * d2 * (2 * d1 + d2) + G1 * math.cos(th1) + G12c
    r2 = I12 * e1 + I2 * e2 + mab * d1 * d1 + G12c
    return r1, r2


def paper_route(sys: SystemParams, q, dq, ddq, F0: float):
    """(T1L, T2L, T1R) and λ of L12-R1 for a given F0 (scalar twin of paper_route_torques)."""
    a1, a2 = sys.a1, sys.a2
    bL1, bL2 = _arm_rows(sys, q[0], q[1], dq[0], dq[1], ddq[0], ddq[1])
    bR1, bR2 = _arm_rows(sys, q[3], q[4], dq[3], dq[4], ddq[3], ddq[4])
    t12 = q[3] + q[4]
    c12, s12 = math.cos(t12), math.sin(t12)
    F2R = bR2 / a2
    lR1, lR2 = -F2R * s12 + F0 * c12, F2R * c12 + F0 * s12
    lL1 = -(lR1 + sys.m3 * ddq[6])
    lL2 = -(lR2 + sys.m3 * ddq[7] + sys.m3 * sys.g)
    tL1 = q[0]
    tL12 = q[0] + q[1]
    sL1, cL1, sL12, cL12 = math.sin(tL1), math.cos(tL1), math.sin(tL12), math.cos(tL12)
    T1L = bL1 - (-(a1 * sL1 + a2 * sL12) * lL1 + (a1 * cL1 + a2 * cL12) * lL2)
    T2L = bL2 - (-a2 * sL12 * lL1 + a2 * cL12 * lL2)
    s1R, c1R = math.sin(q[3]), math.cos(q[3])
    T1R = bR1 - (-(a1 * s1R + a2 * s12) * lR1 + (a1 * c1R + a2 * c12) * lR2)
    return (T1L, T2L, T1R), (lL1, lL2, 0.0, lR1, lR2, 0.0)
