"""Actuation sets and the torque/wrist-force solve (paper, sections 5.4 and 6, eq. 33).

For an actuation set S (3 to 6 of the joints L1..R3) the 9 equations of motion

    [B_S | Φ_qᵀ] [τ_S; λ] = M q̈ + h                                            (*)

have n_S + 6 unknowns. For the 20 non-redundant sets (n_S = 3) the 9x9 matrix is square and
singular exactly at the set's actuator related singular configurations (ASCs). For redundant
sets (4-6 joints) the torques are the minimum-norm distribution ‖τ_S‖ → min.

The paper's closed form (eq. 33) eliminates λ by three virtual motions of the chain: the rows
of Ê (3x6, Ek E) are joint velocities of feasible motions, so Ê τ = R with R the virtual power
of the inertia and gravity forces. :func:`paper_torque_matrix` builds it as a cross-check.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np
import numpy.typing as npt

from controller.dynamics import bias, constraint_jacobian, mass_matrix
from controller.errors import ActuationError
from controller.params import JOINTS, SystemParams

__all__ = [
    "ActuationSet",
    "NONREDUNDANT_SETS",
    "selection_matrix",
    "system_matrix",
    "solve_torques",
    "paper_torque_matrix",
    "paper_virtual_velocities",
    "solve_torques_paper",
]


@dataclass(frozen=True)
class ActuationSet:
    """A set of actuated joints, kept in the order L1 L2 L3 R1 R2 R3."""

    joints: tuple[str, ...]

    def __post_init__(self) -> None:
        joints = tuple(self.joints)
        unknown = [j for j in joints if j not in JOINTS]
        if unknown:
            raise ActuationError(
                f"unknown joint(s) {', '.join(map(str, unknown))} in the actuation set; "
                f"joints are {' '.join(JOINTS)}"
            )
        repeated = sorted({j for j in joints if joints.count(j) > 1})
        if repeated:
            raise ActuationError(f"joint(s) {', '.join(repeated)} repeated in the actuation set")
        if len(joints) < 3:
            raise ActuationError(
                f"actuation set {'-'.join(joints) or '(empty)'} has {len(joints)} joint(s); "
                "the chain has 3 degrees of freedom, so at least 3 must be actuated"
            )
        object.__setattr__(self, "joints", tuple(j for j in JOINTS if j in joints))

    @classmethod
    def parse(cls, spec: str | tuple[str, ...] | list[str]) -> ActuationSet:
        """From "L1-L2-R1" or a sequence of joint names."""
        if isinstance(spec, str):
            spec = [s for s in spec.replace(",", "-").replace(" ", "-").split("-") if s]
        return cls(tuple(spec))

    @property
    def name(self) -> str:
        """Key like "L1-L2-R1"."""
        return "-".join(self.joints)

    @property
    def indices(self) -> tuple[int, ...]:
        """Indices of the actuated joints in q."""
        return tuple(JOINTS.index(j) for j in self.joints)

    @property
    def unactuated(self) -> tuple[str, ...]:
        """The passive joints."""
        return tuple(j for j in JOINTS if j not in self.joints)

    @property
    def redundant(self) -> bool:
        """True for 4 to 6 actuated joints."""
        return len(self.joints) > 3

    def __str__(self) -> str:
        return self.name


NONREDUNDANT_SETS: tuple[ActuationSet, ...] = tuple(
    ActuationSet(c) for c in combinations(JOINTS, 3)
)
"""The 20 non-redundant actuation sets, in lexicographic order of L1 L2 L3 R1 R2 R3."""


def selection_matrix(S: ActuationSet) -> np.ndarray:
    """B_S (9 x n_S): column i is the unit vector of the i-th actuated joint."""
    B = np.zeros((9, len(S.joints)))
    for col, idx in enumerate(S.indices):
        B[idx, col] = 1.0
    return B


def system_matrix(sys: SystemParams, S: ActuationSet, q: npt.ArrayLike) -> np.ndarray:
    """A_S = [B_S | Φ_qᵀ], (..., 9, n_S + 6)."""
    PhiT = np.swapaxes(constraint_jacobian(sys, q), -1, -2)
    B = np.broadcast_to(selection_matrix(S), PhiT.shape[:-2] + (9, len(S.joints)))
    return np.concatenate([B, PhiT], axis=-1)


def solve_torques(
    sys: SystemParams,
    S: ActuationSet,
    q: npt.ArrayLike,
    dq: npt.ArrayLike,
    ddq: npt.ArrayLike,
    weights: npt.ArrayLike | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Actuator torques and wrist forces for a state and a consistent acceleration, by (*).

    Args:
        q, dq, ddq: (..., 9) state and acceleration (ddq must satisfy the closure at
            acceleration level; for an inconsistent ddq the result is a least-squares fit).
        weights: (n_S,) positive w_i of a redundant set: τ_S minimises Σ w_i τ_i² (weighted
            minimum norm; None: all 1). Ignored for non-redundant sets (unique solution).

    Returns:
        (τ_S (..., n_S) in N m, λ (..., 6) in N, N, N m).

    Raises:
        ActuationError: the 9x9 matrix of a non-redundant set is exactly singular (an ASC).
    """
    q, dq, ddq = (np.asarray(a, dtype=float) for a in (q, dq, ddq))
    b = np.einsum("...ij,...j->...i", mass_matrix(sys, q), ddq) + bias(sys, q, dq)
    A = system_matrix(sys, S, q)
    n = len(S.joints)
    if n == 3:
        try:
            x = np.linalg.solve(A, b[..., None])[..., 0]
        except np.linalg.LinAlgError as exc:
            raise ActuationError(f"torque solve of {S.name} is singular (an ASC)") from exc
        return x[..., :3], x[..., 3:]
    # Minimum-norm τ: project (*) onto the complement of range(Φ_qᵀ), then λ by least squares.
    # Weighted: τ = u / √w with ‖u‖ → min, i.e. the same solve with columns B_S / √w.
    PhiT = A[..., n:]
    G = np.swapaxes(PhiT, -1, -2) @ PhiT
    proj = np.eye(9) - PhiT @ np.linalg.solve(G, np.swapaxes(PhiT, -1, -2))
    isw = 1.0 if weights is None else 1.0 / np.sqrt(np.asarray(weights, dtype=float))
    u = (np.linalg.pinv(proj @ (A[..., :n] * isw), rcond=1e-12) @ (proj @ b[..., None]))[..., 0]
    tau = u * isw
    rhs = b - (A[..., :n] @ tau[..., None])[..., 0]
    lam = np.linalg.solve(G, (np.swapaxes(PhiT, -1, -2) @ rhs[..., None]))[..., 0]
    return tau, lam


def paper_torque_matrix(sys: SystemParams, q: npt.ArrayLike) -> np.ndarray:
    """The paper's torque coefficient matrix Ê(q), (..., 3, 6) (eq. 33 with Ek E).

    Row i is (up to the factor sin θ2R) the joint velocity vector of one feasible motion of
    the chain: row 1 translates the object with link 2L (θ̇12L = 0), row 2 translates it with
    link 1L fixed, row 3 rotates it about the left wrist B.
    """
    q = np.asarray(q, dtype=float)
    t1L, t12L, t123L = q[..., 0], q[..., 0] + q[..., 1], q[..., 0] + q[..., 1] + q[..., 2]
    t1R, t12R = q[..., 3], q[..., 3] + q[..., 4]
    a1, a2, a3 = sys.a1, sys.a2, sys.a3
    s2R = np.sin(q[..., 4])
    A11 = np.sin(t12R - t1L)  # (a1L / a1R) = 1 for identical arms
    A21 = (a2 / a1) * np.sin(t12R - t12L)
    A31 = (a3 / a1) * np.sin(t12R - t123L)
    A12 = (a1 / a2) * np.sin(t1R - t1L)
    A22 = np.sin(t1R - t12L)
    A32 = (a3 / a2) * np.sin(t1R - t123L)
    z = np.zeros_like(s2R)
    rows = [
        [s2R, -s2R, z, A11, -(A11 + A12), A12],
        [z, s2R, -s2R, A21, -(A21 + A22), A22],
        [z, z, s2R, A31, -(A31 + A32), s2R + A32],
    ]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def paper_virtual_velocities(sys: SystemParams, q: npt.ArrayLike) -> np.ndarray:
    """The three virtual motions behind Ê as full velocity vectors, (..., 3, 9).

    The joint part is Ê; the object part (ẋp, ẏp, θ̇b) follows from the left arm's joint
    rates by its forward velocity kinematics, P = B + b3 e_b.
    """
    q = np.asarray(q, dtype=float)
    E = paper_torque_matrix(sys, q)
    dL = E[..., 0:3]
    t1, t12, tb = q[..., 0, None], (q[..., 0] + q[..., 1])[..., None], q[..., 8, None]
    d1, d12, db = dL[..., 0], dL[..., 0] + dL[..., 1], dL.sum(axis=-1)
    vx = -sys.a1 * np.sin(t1) * d1 - sys.a2 * np.sin(t12) * d12 - sys.b3 * np.sin(tb) * db
    vy = sys.a1 * np.cos(t1) * d1 + sys.a2 * np.cos(t12) * d12 + sys.b3 * np.cos(tb) * db
    return np.concatenate([E, np.stack([vx, vy, db], axis=-1)], axis=-1)


def solve_torques_paper(
    sys: SystemParams,
    S: ActuationSet,
    q: npt.ArrayLike,
    dq: npt.ArrayLike,
    ddq: npt.ArrayLike,
) -> np.ndarray:
    """Torques of a non-redundant set from the reduced closed form Ê' τ_S = R (eq. 33).

    R = V (M q̈ + h) is the virtual power of the inertia and gravity forces along the three
    motions V of :func:`paper_virtual_velocities`; Ê' keeps the columns of S.
    """
    if S.redundant:
        raise ActuationError("the closed form of eq. 33 is for non-redundant sets (3 joints)")
    q, dq, ddq = (np.asarray(a, dtype=float) for a in (q, dq, ddq))
    b = np.einsum("...ij,...j->...i", mass_matrix(sys, q), ddq) + bias(sys, q, dq)
    V = paper_virtual_velocities(sys, q)
    R = np.einsum("...ij,...j->...i", V, b)
    E_red = paper_torque_matrix(sys, q)[..., list(S.indices)]
    return np.linalg.solve(E_red, R[..., None])[..., 0]
