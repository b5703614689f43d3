"""Actuator related singular configurations (paper, section 6).

Two independent tests of an ASC of a non-redundant set S:

* algebraic: det [B_S | Φ_qᵀ] = 0 (the 9x9 matrix of the torque solve). It is proportional to
  det Ê'_S of the paper with a factor that is the same for all sets at a given q;
* geometric: the three unactuated joints lie on one line ("common normal"), measured by the
  signed area of their triangle, ½ (p2 - p1) × (p3 - p1), m².

:func:`crossing_times` finds the sign changes of the determinant along a trajectory.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from controller.actuation import NONREDUNDANT_SETS, ActuationSet, system_matrix
from controller.kinematics import joint_positions
from controller.params import SystemParams

__all__ = [
    "asc_measure", "asc_sine", "collinearity", "smallest_singular_value", "crossing_times",
    "all_crossings", "planned_crossings", "reachable", "workspace_sine",
]


def asc_measure(sys: SystemParams, S: ActuationSet, q: npt.ArrayLike) -> np.ndarray:
    """det [B_S | Φ_qᵀ](q), (...,): changes sign at the ASCs of the non-redundant set S.

    Units: m³ (the three force columns of Φ_qᵀ that survive carry a length each).
    """
    if S.redundant:
        raise ValueError("the ASC determinant is defined for non-redundant (3-joint) sets")
    return np.linalg.det(system_matrix(sys, S, q))


def smallest_singular_value(sys: SystemParams, S: ActuationSet, q: npt.ArrayLike) -> np.ndarray:
    """Smallest singular value of [B_S | Φ_qᵀ](q): the distance to rank loss, (...,)."""
    return np.linalg.svd(system_matrix(sys, S, q), compute_uv=False)[..., -1]


def collinearity(sys: SystemParams, S: ActuationSet, q: npt.ArrayLike) -> np.ndarray:
    """Signed area of the triangle of the three unactuated joints of S, m² (section 6)."""
    if len(S.unactuated) != 3:
        raise ValueError("the collinearity criterion needs exactly three unactuated joints")
    pos = joint_positions(sys, q)
    p1, p2, p3 = (pos[j] for j in S.unactuated)
    u, v = p2 - p1, p3 - p1
    return 0.5 * (u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0])


def asc_sine(sys: SystemParams, S: ActuationSet, q: npt.ArrayLike) -> np.ndarray:
    """Signed, dimensionless ASC measure of a non-redundant set S, (...,).

    The sine of the largest angle of the triangle of the three unactuated joints p1, p2, p3
    (in the order L1..R3), signed by the triangle's orientation:

        s_S = (p2 - p1) × (p3 - p1) / (d_a d_b),

    with d_a, d_b the two shorter sides (they enclose the largest angle, so |s_S| ≤ 1). It is 0
    exactly when the three joints are collinear (the ASC, section 6) and changes sign there,
    like det [B_S | Φ_qᵀ]. For L1-L2-R1 (unactuated L3 = B, R2, R3 = D) the largest angle is the
    one at D whenever the elbow-to-B side is the longest, and then |s_S| = |sin θ3R|, the
    paper's measure of eq. 58; in particular near its ASC (tests/test_asc.py).
    """
    if S.redundant:
        raise ValueError("the ASC measure is defined for non-redundant (3-joint) sets")
    pos = joint_positions(sys, q)
    p1, p2, p3 = (pos[j] for j in S.unactuated)
    u, v, w = p2 - p1, p3 - p1, p3 - p2
    cross = u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
    d = np.sort(np.stack([np.hypot(*u.T[:2]), np.hypot(*v.T[:2]), np.hypot(*w.T[:2])], -1), -1)
    den = d[..., 0] * d[..., 1]
    return np.where(den > 0.0, cross / np.where(den > 0.0, den, 1.0), 0.0)


def crossing_times(
    t: npt.ArrayLike,
    measure: npt.ArrayLike,
    refine: Callable[[float], float] | None = None,
    xtol: float = 1e-9,
) -> list[float]:
    """Times where a sampled measure changes sign (or is exactly zero), in s.

    Args:
        t: (N,) sample times.
        measure: (N,) values.
        refine: optional continuous measure m(t); each bracket is then refined by bisection to
            xtol, otherwise by linear interpolation.
    """
    t = np.asarray(t, dtype=float)
    m = np.asarray(measure, dtype=float)
    out: list[float] = []
    zero = np.flatnonzero(m == 0.0)
    for i in zero:
        if not out or t[i] != out[-1]:
            out.append(float(t[i]))
    sgn = np.sign(m)
    idx = np.flatnonzero(sgn[:-1] * sgn[1:] < 0)
    for i in idx:
        lo, hi = float(t[i]), float(t[i + 1])
        if refine is None:
            root = lo + (hi - lo) * m[i] / (m[i] - m[i + 1])
        else:
            mlo = m[i]
            while hi - lo > xtol:
                mid = 0.5 * (lo + hi)
                mm = refine(mid)
                if mm == 0.0:
                    lo = hi = mid
                    break
                if np.sign(mm) == np.sign(mlo):
                    lo, mlo = mid, mm
                else:
                    hi = mid
            root = 0.5 * (lo + hi)
        out.append(float(root))
    return sorted(out)


def all_crossings(
    sys: SystemParams,
    t: npt.ArrayLike,
    q_of_t: Callable[[np.ndarray], np.ndarray],
    sets: tuple[ActuationSet, ...] = NONREDUNDANT_SETS,
) -> dict[str, list[float]]:
    """ASC crossing times of every set along q(t), refined by bisection on the determinant."""
    t = np.asarray(t, dtype=float)
    q = q_of_t(t)
    out = {}
    for S in sets:
        m = asc_measure(sys, S, q)
        out[S.name] = crossing_times(
            t, m, refine=lambda tt, S=S: float(asc_measure(sys, S, q_of_t(np.array([tt])))[0])
        )
    return out


def planned_crossings(
    system: SystemParams, trajectory, dt: float, sets: tuple[ActuationSet, ...] = NONREDUNDANT_SETS
) -> dict[str, list[float]]:
    """ASC crossing times of each set on the planned motion (controller.trajectory), sampled
    every dt s and refined by bisection (:func:`all_crossings`). Computed once per process for
    each (system, trajectory, dt, sets): a study's runs on random plants share the plan."""
    found = _planned_crossings(system, trajectory, float(dt), tuple(S.joints for S in sets))
    return {name: list(ts) for name, ts in found}


@functools.lru_cache(maxsize=64)
def _planned_crossings(system, trajectory, dt: float, sets: tuple[tuple[str, ...], ...]):
    from controller.trajectory import PlannedMotion

    plan = PlannedMotion(system, trajectory)
    found = all_crossings(system, plan.times(dt), lambda tt: plan.joints(tt)[0],
                          tuple(ActuationSet(j) for j in sets))  # fmt: skip
    return tuple((name, tuple(ts)) for name, ts in found.items())


def reachable(sys: SystemParams, pose: npt.ArrayLike) -> np.ndarray:
    """(...,) True where both arms reach the object pose (x_p, y_p, θb) and neither is singular
    (|sin θ2j| ≥ SINGULAR_SIN_THETA2, controller.kinematics)."""
    from controller.kinematics import SINGULAR_SIN_THETA2, wrist_motion

    pose = np.asarray(pose, dtype=float)
    zero = np.zeros_like(pose)
    ok = np.ones(pose.shape[:-1], dtype=bool)
    for w, _, _ in wrist_motion(sys, pose, zero, zero).values():
        c2 = (w[..., 0] ** 2 + w[..., 1] ** 2 - sys.a1**2 - sys.a2**2) / (2.0 * sys.a1 * sys.a2)
        s2sq = 1.0 - c2 * c2
        ok &= s2sq >= SINGULAR_SIN_THETA2**2
    return ok


def workspace_sine(sys: SystemParams, S: ActuationSet, pose: npt.ArrayLike,
                   elbows: tuple[int, int]) -> np.ndarray:  # fmt: skip
    """s_S (:func:`asc_sine`) at object poses (..., 3) with the elbow signs (σL, σR); NaN where
    the pose is not :func:`reachable`. Its zero set at fixed θb is the ASC locus of S in
    (x_p, y_p)."""
    from controller.kinematics import object_to_joints

    pose = np.asarray(pose, dtype=float)
    ok = reachable(sys, pose)
    out = np.full(pose.shape[:-1], np.nan)
    if np.any(ok):
        q = object_to_joints(sys, pose[ok], elbows=elbows)[0]
        out[ok] = asc_sine(sys, S, q)
    return out
