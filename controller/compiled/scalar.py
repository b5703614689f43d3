"""Scalar fast path of the per-step kinematics and the L12-R1 torque route.

The same formulas as :mod:`controller.kinematics`, :mod:`controller.f0` and
:func:`controller.law.paper_route_torques`, on floats so that one evaluation of the law costs
microseconds, not the overhead of a hundred small numpy calls. The formulas are the kernels'
own building blocks (controller/formulas.py: one arm's IK, the object from θR, the rows of
M q̈ + h, eq. 49's K terms, the L12-R1 route), called here as plain Python. The vectorised
modules stay the independent reference: tests/test_kinematics.py compares the two to 1e-12.
"""

from __future__ import annotations

import math

from controller import formulas
from controller.errors import KinematicsError
from controller.formulas import arm_rows
from controller.kinematics import SINGULAR_SIN_THETA2
from controller.params import SystemParams

__all__ = ["arm_ik", "chain_from_right", "h0_terms", "paper_route"]


def arm_ik(
    sys: SystemParams, x, y, phi, vx, vy, vphi, ax, ay, aphi, sigma: int, arm: str, t: float
):
    """One arm's inverse position/velocity/acceleration; returns 9 floats (θ1..3, θ̇1..3, θ̈1..3).

    The formulas are the kernel's building block (controller.formulas.arm_ik); this
    raises its KinematicsError where that one returns status 1 (out of reach) or 2 (singular).
    """
    st, *out = formulas.arm_ik(
        sys.a1, sys.a2, SINGULAR_SIN_THETA2, x, y, phi, vx, vy, vphi, ax, ay, aphi, sigma
    )
    if st != 0:
        where = "is out of reach" if st == 1 else "is singular"
        raise KinematicsError(
            f"arm {arm} {where} at t = {t:.4f} s (wrist at ({x:.4f}, {y:.4f}) m from its base)",
            arm=arm,
            t=t,
        )
    return tuple(out)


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
    """(q, q̇, q̈) as 9-lists from the right arm's joints (scalar twin of right_arm_to_chain;
    the kernel's blocks formulas.object_from_right and formulas.arm_ik)."""
    t1, t2, t3 = thR
    d1, d2, d3 = dthR
    e1, e2, e3 = ddthR
    d123, e123 = d1 + d2 + d3, e1 + e2 + e3
    xp, yp, tb, vx, vy, ax, ay, bx, by, bvx, bvy, bax, bay = formulas.object_from_right(
        sys.a0, sys.a1, sys.a2, sys.b3, t1, t2, t3, d1, d2, d3, e1, e2, e3
    )
    L = arm_ik(sys, bx, by, tb, bvx, bvy, d123, bax, bay, e123, sigma_L, "L", t)
    q = [L[0], L[1], L[2], t1, t2, t3, xp, yp, tb]
    dq = [L[3], L[4], L[5], d1, d2, d3, vx, vy, d123]
    ddq = [L[6], L[7], L[8], e1, e2, e3, ax, ay, e123]
    return q, dq, ddq


def h0_terms(sys: SystemParams, q, dq):
    """(K1, K2, K3, K0, z) of eq. (49), derived form (scalar twin of h0_coefficients; the
    kernel's block formulas.h0_terms)."""
    return formulas.h0_terms(
        sys.a1, sys.a2, sys.a3, sys.b1, sys.b2, sys.b3, sys.m1, sys.m2, sys.m3, sys.inertia3,
        sys.g, q[3], q[4], q[5], dq[3], dq[4], q[8]
    )  # fmt: skip


def _arm_rows(sys: SystemParams, th1, th2, d1, d2, e1, e2):
    """(M q̈ + h) rows of joints 1 and 2 of one arm (controller.formulas.arm_rows)."""
    return arm_rows(
        sys.a1, sys.b1, sys.b2, sys.m1, sys.m2, sys.g, math.cos(th1), math.sin(th2),
        math.cos(th2), math.cos(th1 + th2), d1, d2, e1, e2
    )  # fmt: skip


def paper_route(sys: SystemParams, q, dq, ddq, F0: float):
    """(T1L, T2L, T1R) and λ of L12-R1 for a given F0 (scalar twin of paper_route_torques; the
    kernel's block formulas.l12r1_route)."""
    bL1, bL2 = _arm_rows(sys, q[0], q[1], dq[0], dq[1], ddq[0], ddq[1])
    bR1, bR2 = _arm_rows(sys, q[3], q[4], dq[3], dq[4], ddq[3], ddq[4])
    T1L, T2L, T1R, lL1, lL2, lR1, lR2 = formulas.l12r1_route(
        sys.a1, sys.a2, sys.m3, sys.g, q[0], q[1], q[3], q[4], bL1, bL2, bR1, bR2, ddq[6],
        ddq[7], F0
    )  # fmt: skip
    return (T1L, T2L, T1R), (lL1, lL2, 0.0, lR1, lR2, 0.0)
