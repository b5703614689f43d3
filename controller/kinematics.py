"""Closed-form kinematics of the two arms and the object (paper eqs. 1-9 and their derivatives).

Conventions (paper, section 4): θ1j is measured from the x axis, θ2j and θ3j are relative
angles, θ12j = θ1j + θ2j, θ123j = θ12j + θ3j. Arm L has its base at the origin, arm R at
(a0, 0). The wrists are B = P - b3 e_b (arm L) and D = P + b3 e_b (arm R), with
e_b = (cos θb, sin θb); the arms' last links point along θ123L = θb and θ123R = θb + π.

The generalized coordinates are q = [θ1L θ2L θ3L θ1R θ2R θ3R x_p y_p θb] (paper, section 5.3).

All functions broadcast over leading array dimensions, so a whole trajectory is one call.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from controller.errors import KinematicsError
from controller.formulas import wrap_array
from controller.params import SystemParams

__all__ = [
    "SINGULAR_SIN_THETA2",
    "wrist_motion",
    "arm_inverse",
    "arm_forward",
    "object_to_joints",
    "right_arm_to_chain",
    "joint_positions",
]

SINGULAR_SIN_THETA2 = 1e-6
"""|sin θ2j| below this is reported as a kinematic singularity (the arm stretched or folded)."""


def _rot90(v: np.ndarray) -> np.ndarray:
    """Rotate planar vectors stored on the last axis by +90°."""
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def wrist_motion(
    sys: SystemParams, pose: npt.ArrayLike, dpose: npt.ArrayLike, ddpose: npt.ArrayLike
) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Wrist targets of both arms, relative to each arm's base, from the object's motion.

    Args:
        sys: system parameters.
        pose, dpose, ddpose: (..., 3) arrays of (x_p, y_p, θb) and its first two time
            derivatives, in m, rad and per s, per s².

    Returns:
        {"L": (w, dw, ddw), "R": (w, dw, ddw)} where w is (..., 3) = (x_j, y_j, θj) as defined
        below eqs. (1)-(3): x_L = x_p - b3 cos θb, ..., θ_R = θb + π.
    """
    pose, dpose, ddpose = (np.asarray(a, dtype=float) for a in (pose, dpose, ddpose))
    P, dP, ddP = pose[..., :2], dpose[..., :2], ddpose[..., :2]
    th, dth, ddth = pose[..., 2], dpose[..., 2], ddpose[..., 2]
    e = np.stack([np.cos(th), np.sin(th)], axis=-1)
    n = _rot90(e)
    base_R = np.array([sys.a0, 0.0])
    out = {}
    for arm, s in (("L", -1.0), ("R", 1.0)):
        w = P + s * sys.b3 * e - (base_R if arm == "R" else 0.0)
        dw = dP + s * sys.b3 * dth[..., None] * n
        ddw = ddP + s * sys.b3 * (ddth[..., None] * n - dth[..., None] ** 2 * e)
        phi = th + (np.pi if arm == "R" else 0.0)
        out[arm] = (
            np.concatenate([w, phi[..., None]], axis=-1),
            np.concatenate([dw, dth[..., None]], axis=-1),
            np.concatenate([ddw, ddth[..., None]], axis=-1),
        )
    return out


def arm_inverse(
    sys: SystemParams,
    w: npt.ArrayLike,
    dw: npt.ArrayLike,
    ddw: npt.ArrayLike,
    sigma: int,
    arm: str = "?",
    t: npt.ArrayLike | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inverse position, velocity and acceleration of one 3R arm (eqs. 4-9 and derivatives).

    Position (eq. 4, read as θ2 = σ atan2(√(1 - c2²), c2); eq. 5; eq. 6). Velocity and
    acceleration solve the 2x2 wrist Jacobian J(θ1, θ2), det J = a1 a2 sin θ2, in closed form;
    θ̇3 = θ̇j - θ̇1 - θ̇2 (equivalent to eqs. 7-9 with Ek A).

    Written apart from the compiled IK (controller.compiled.chain._arm_ik, which the scalar law
    calls) on purpose: kept as the independent reference of tests/test_kinematics.py
    (test_scalar_twins_match_the_vectorised_reference) and, through it, of the kernels.

    Args:
        sys: system parameters (a1, a2).
        w, dw, ddw: (..., 3) wrist target (x_j, y_j, θj) relative to the arm base and its
            derivatives.
        sigma: elbow sign σ2j = ±1 (sign of sin θ2j).
        arm: arm name for error messages.
        t: optional (...,) times for error messages.

    Returns:
        (θ, θ̇, θ̈), each (..., 3) = joints 1, 2, 3 of the arm, rad, rad/s, rad/s².

    Raises:
        KinematicsError: the wrist is out of reach (|c2| > 1) or the arm is singular
            (|sin θ2| < SINGULAR_SIN_THETA2), naming the arm and the first time.
    """
    w, dw, ddw = (np.asarray(a, dtype=float) for a in (w, dw, ddw))
    a1, a2 = sys.a1, sys.a2
    x, y, phi = w[..., 0], w[..., 1], w[..., 2]
    c2 = (x * x + y * y - a1 * a1 - a2 * a2) / (2.0 * a1 * a2)
    s2sq = 1.0 - c2 * c2
    bad_reach = ~(s2sq >= 0.0)
    bad_sing = np.sqrt(np.where(bad_reach, 0.0, s2sq)) < SINGULAR_SIN_THETA2
    for bad, what in ((bad_reach, "out of reach"), (bad_sing & ~bad_reach, "singular")):
        if np.any(bad):
            _raise(bad, what, arm, t, w)
    s2 = sigma * np.sqrt(s2sq)
    th2 = np.arctan2(s2, c2)
    A = (a1 + a2 * c2) * x + a2 * s2 * y
    B = (a1 + a2 * c2) * y - a2 * s2 * x
    th1 = np.arctan2(B, A)
    th3 = phi - th1 - th2
    th3 = np.arctan2(np.sin(th3), np.cos(th3))
    s1, c1 = np.sin(th1), np.cos(th1)
    s12, c12 = np.sin(th1 + th2), np.cos(th1 + th2)
    det = a1 * a2 * s2
    # J = [[-a1 s1 - a2 s12, -a2 s12], [a1 c1 + a2 c12, a2 c12]];  J^-1 = adj(J) / det
    j11, j12 = -a1 * s1 - a2 * s12, -a2 * s12
    j21, j22 = a1 * c1 + a2 * c12, a2 * c12

    def solve(vx: np.ndarray, vy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return (j22 * vx - j12 * vy) / det, (-j21 * vx + j11 * vy) / det

    dth1, dth2 = solve(dw[..., 0], dw[..., 1])
    dth3 = dw[..., 2] - dth1 - dth2
    dth12 = dth1 + dth2
    # J θ̈ = a - J̇ θ̇, with J̇ θ̇ = -(a1 e1 θ̇1² + a2 e12 θ̇12²)
    ax = ddw[..., 0] + a1 * c1 * dth1**2 + a2 * c12 * dth12**2
    ay = ddw[..., 1] + a1 * s1 * dth1**2 + a2 * s12 * dth12**2
    ddth1, ddth2 = solve(ax, ay)
    ddth3 = ddw[..., 2] - ddth1 - ddth2
    return (
        np.stack([th1, th2, th3], axis=-1),
        np.stack([dth1, dth2, dth3], axis=-1),
        np.stack([ddth1, ddth2, ddth3], axis=-1),
    )


def _raise(bad: np.ndarray, what: str, arm: str, t, w: np.ndarray) -> None:
    idx = np.unravel_index(int(np.argmax(bad)), bad.shape) if bad.ndim else ()
    wx, wy = (float(v) for v in w[idx][:2])
    if t is not None and np.ndim(t) > 0:
        tt = float(np.asarray(t)[idx])
        raise KinematicsError(
            f"arm {arm} is {what} at t = {tt:.4f} s (wrist at ({wx:.4f}, {wy:.4f}) m "
            f"from its base)",
            arm=arm,
            t=tt,
        )
    tt = None if t is None else float(t)
    when = "" if tt is None else f" at t = {tt:.4f} s"
    raise KinematicsError(
        f"arm {arm} is {what}{when} (wrist at ({wx:.4f}, {wy:.4f}) m from its base)",
        arm=arm,
        t=tt,
    )


def arm_forward(
    sys: SystemParams, th: npt.ArrayLike, dth: npt.ArrayLike, ddth: npt.ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forward kinematics of one arm: wrist (x, y, θ123) relative to its base (eqs. 1-3).

    Args:
        th, dth, ddth: (..., 3) joint angles, rates and accelerations.

    Returns:
        (w, dw, ddw), each (..., 3).
    """
    th, dth, ddth = (np.asarray(a, dtype=float) for a in (th, dth, ddth))
    a1, a2 = sys.a1, sys.a2
    t1, t12 = th[..., 0], th[..., 0] + th[..., 1]
    d1, d12 = dth[..., 0], dth[..., 0] + dth[..., 1]
    dd1, dd12 = ddth[..., 0], ddth[..., 0] + ddth[..., 1]
    c1, s1, c12, s12 = np.cos(t1), np.sin(t1), np.cos(t12), np.sin(t12)
    x = a1 * c1 + a2 * c12
    y = a1 * s1 + a2 * s12
    dx = -a1 * s1 * d1 - a2 * s12 * d12
    dy = a1 * c1 * d1 + a2 * c12 * d12
    ddx = -a1 * (s1 * dd1 + c1 * d1**2) - a2 * (s12 * dd12 + c12 * d12**2)
    ddy = a1 * (c1 * dd1 - s1 * d1**2) + a2 * (c12 * dd12 - s12 * d12**2)
    phi = th.sum(axis=-1)
    return (
        np.stack([x, y, phi], axis=-1),
        np.stack([dx, dy, dth.sum(axis=-1)], axis=-1),
        np.stack([ddx, ddy, ddth.sum(axis=-1)], axis=-1),
    )


def object_to_joints(
    sys: SystemParams,
    pose: npt.ArrayLike,
    dpose: npt.ArrayLike | None = None,
    ddpose: npt.ArrayLike | None = None,
    elbows: tuple[int, int] = (1, 1),
    t: npt.ArrayLike | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Full generalized coordinates and derivatives from the object's motion (inverse kinematics).

    Args:
        pose, dpose, ddpose: (..., 3) (x_p, y_p, θb) and derivatives; None means zero.
        elbows: (σL, σR).
        t: optional times, only for error messages.

    Returns:
        (q, q̇, q̈), each (..., 9) in the order of :data:`controller.params.JOINTS` + (x_p, y_p, θb).
    """
    pose = np.asarray(pose, dtype=float)
    dpose = np.zeros_like(pose) if dpose is None else np.asarray(dpose, dtype=float)
    ddpose = np.zeros_like(pose) if ddpose is None else np.asarray(ddpose, dtype=float)
    wm = wrist_motion(sys, pose, dpose, ddpose)
    parts = [
        arm_inverse(sys, *wm[arm], sigma=s, arm=arm, t=t)
        for arm, s in zip("LR", elbows, strict=True)
    ]
    q, dq, ddq = (
        np.concatenate([parts[0][k], parts[1][k], src], axis=-1)
        for k, src in enumerate((pose, dpose, ddpose))
    )
    return q, dq, ddq


def right_arm_to_chain(
    sys: SystemParams,
    thR: npt.ArrayLike,
    dthR: npt.ArrayLike,
    ddthR: npt.ArrayLike,
    sigma_L: int,
    t: npt.ArrayLike | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The closed chain's full state from its three independent coordinates θR (right arm).

    The object follows from the right arm's forward kinematics, θb = θ123R - π,
    P = D + b3 (cos θ123R, sin θ123R); the left arm from its inverse kinematics.

    Returns:
        (q, q̇, q̈), each (..., 9).
    """
    wR, dwR, ddwR = arm_forward(sys, thR, dthR, ddthR)
    base_R = np.array([sys.a0, 0.0])
    th = wrap_array(wR[..., 2] - np.pi)
    e = np.stack([np.cos(th), np.sin(th)], axis=-1)
    n = _rot90(e)
    dth, ddth = dwR[..., 2], ddwR[..., 2]
    P = wR[..., :2] + base_R - sys.b3 * e
    dP = dwR[..., :2] - sys.b3 * dth[..., None] * n
    ddP = ddwR[..., :2] - sys.b3 * (ddth[..., None] * n - dth[..., None] ** 2 * e)
    pose = np.concatenate([P, th[..., None]], axis=-1)
    dpose = np.concatenate([dP, dth[..., None]], axis=-1)
    ddpose = np.concatenate([ddP, ddth[..., None]], axis=-1)
    wL = wrist_motion(sys, pose, dpose, ddpose)["L"]
    thL, dthL, ddthL = arm_inverse(sys, *wL, sigma=sigma_L, arm="L", t=t)
    thR, dthR, ddthR = (np.asarray(a, dtype=float) for a in (thR, dthR, ddthR))
    return (
        np.concatenate([thL, thR, pose], axis=-1),
        np.concatenate([dthL, dthR, dpose], axis=-1),
        np.concatenate([ddthL, ddthR, ddpose], axis=-1),
    )


def joint_positions(sys: SystemParams, q: npt.ArrayLike) -> dict[str, np.ndarray]:
    """World positions (..., 2) of the joint axes, the wrists and P, from q.

    Keys: "L1", "L2", "L3" (= wrist B), "R1", "R2", "R3" (= wrist D), "P". Joint 3 positions
    come from each arm's own chain, so a small closure error shows up as B, D off the object.
    """
    q = np.asarray(q, dtype=float)
    out = {}
    for arm, k, base in (("L", 0, (0.0, 0.0)), ("R", 3, (sys.a0, 0.0))):
        t1 = q[..., k]
        t12 = t1 + q[..., k + 1]
        b = np.broadcast_to(np.asarray(base), q.shape[:-1] + (2,))
        elbow = b + sys.a1 * np.stack([np.cos(t1), np.sin(t1)], axis=-1)
        out[f"{arm}1"] = b
        out[f"{arm}2"] = elbow
        out[f"{arm}3"] = elbow + sys.a2 * np.stack([np.cos(t12), np.sin(t12)], axis=-1)
    out["P"] = q[..., 6:8]
    return out
