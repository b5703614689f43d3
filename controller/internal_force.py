r"""The internal force of any non-redundant actuation set, its bound and its torques (section 7,
generalised from L1-L2-R1 to the 20 sets of three joints).

The paper derives its method for L1-L2-R1 (eqs. 47-58). This module derives it for any set S
of three actuated joints; :class:`controller.law.ASCLaw` uses it for every set but L1-L2-R1,
where it reproduces the paper's law to 1e-12 (tests/test_internal_force.py).

**The reduced system.** With τ_S eliminated, the 9 equations [B_S | Φ_qᵀ][τ_S; λ] = b,
b = M q̈ + h, split into the three rows A of the actuated joints, τ_S = b_A − (Φ_qᵀ λ)_A, and
the six rows P of the passive joints and of the object (x_p, y_p, θb):

    G λ = b_P,    G = (Φ_qᵀ)_P  (6 x 6),    det G = ± det [B_S | Φ_qᵀ].

At an ASC of S (its three passive joints on one line ℓ, section 6) G loses rank: a
self-stress λ_v with G λ_v = 0 exists. It is one force F along ℓ carried round the closed
loop (ground, arm L, object, arm R, ground): every cut transmits F, its moment about each
passive joint is zero because the joint lies on ℓ, and the actuators balance its moments.
That force is the unbounded part of the solution.

**The internal force** f = gᵀ λ, g = (0, 0, 0, uₓ, u_y, 0): the force of the object side on
arm R at its wrist D along u, the unit vector between two passive joints of S (the first two
of R3, R2, R1, L1, L2, L3 that are passive, :func:`force_pair`, from the second to the
first). At the ASC both lie on ℓ, so u = ±u_ℓ and f = ±F. For L1-L2-R1 (passive L3, R2, R3)
u runs from R2 to R3 along link 2R, and f is the paper's F0 = λR · (cos θ12R, sin θ12R)
(eqs. 47-48). Table of f per set: docs/methods.md.

**The consistency condition** (eq. 49 in general). Write λ = P_g μ + g f, with P_g an
orthonormal basis of g's complement (6 x 5, a Householder reflection). Let w be the unit left
null vector of C = G P_g (6 x 5, rank 5 near the ASC, QR of C): wᵀ C = 0. Then wᵀ G λ = wᵀ b_P
reads

    H := wᵀ b_P = s f,    s := wᵀ G g,                                             (eq. 49')

H is affine in the independent accelerations θ̈R, H(α) = H(0) + K · α with
K_i = wᵀ (M ∂q̈/∂θ̈R_i)_P, and s → 0 at the ASC (s = ± det G / det of C's R factor): f = H / s
(eq. 57') is unbounded there. w is fixed up to its sign, and f, the bound below and the
deviations do not depend on it. For L1-L2-R1, (H, s) ∝ (H0, a2 a3 sin θ3R) of eq. 49.

**The bound and the deviation** (eqs. 58, 51, 56 in general). Inside a neighbourhood

    f_b = H s / (s² + z0²),   z0 = H / (2 F*),    |f_b| ≤ F*,                         (eq. 58')
    E = s f_b − H,   α̂ = Ŵ⁻¹ K E / (Kᵀ Ŵ⁻¹ K),                                   (eqs. 51', 56')

so H(α + α̂) = s f_b: the accelerations of θR deviate by the weighted minimum norm that makes
them consistent with the bounded force. f_b = f / (1 + (f / 2F*)²) depends on f alone, so
the bound is the same whatever w's scale. With f fixed, μ solves the five unknowns of
C μ = b_P − G g f (six equations, consistent: R μ = (Qᵀ(b_P − G g f))[:5]), λ = P_g μ + g f,
and τ_S = b_A − (Φ_qᵀ λ)_A: finite at the ASC.

Outside a neighbourhood f = H / s and the same λ: the unique solution of G λ = b_P.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from controller.actuation import ActuationSet
from controller.dynamics import bias, constraint_jacobian, mass_matrix
from controller.errors import ActuationError
from controller.kinematics import joint_positions
from controller.params import JOINTS, Scenario, SystemParams
from controller.trajectory import PlannedMotion

__all__ = [
    "PAIR_ORDER", "force_pair", "force_direction", "reduced_rows", "complement",
    "Consistency", "consistency", "bounded_force", "force_torques", "planned_internal_force",
]

PAIR_ORDER = ("R3", "R2", "R1", "L1", "L2", "L3")
"""The joints searched for the two passive joints that give f's direction u."""


def force_pair(S: ActuationSet) -> tuple[str, str]:
    """(to, from): the passive joints whose line carries the internal force f of S."""
    if S.redundant:
        raise ActuationError(f"the internal force is defined for 3-joint sets, got {S.name}")
    passive = [j for j in PAIR_ORDER if j in S.unactuated]
    return passive[0], passive[1]


def force_direction(sys: SystemParams, S: ActuationSet, q: npt.ArrayLike) -> np.ndarray:
    """g (..., 6): f = g · λ, the force of the object side on arm R at D along u (from
    :func:`force_pair`'s second joint to its first), dimensionless.

    Raises:
        ActuationError: the two joints coincide (u undefined).
    """
    to, frm = force_pair(S)
    pos = joint_positions(sys, q)
    d = pos[to] - pos[frm]
    n = np.linalg.norm(d, axis=-1, keepdims=True)
    if np.any(n < 1e-12):
        raise ActuationError(f"{to} and {frm} coincide: the direction of f of {S.name} is not "
                             "defined")  # fmt: skip
    g = np.zeros(np.shape(q)[:-1] + (6,))
    g[..., 3:5] = d / n
    return g


def reduced_rows(S: ActuationSet) -> tuple[list[int], list[int]]:
    """(P, A): rows of q of the passive joints and the object (6), of the motors (3)."""
    return [JOINTS.index(j) for j in S.unactuated] + [6, 7, 8], list(S.indices)


def complement(g: np.ndarray) -> np.ndarray:
    """P_g: an orthonormal basis (6 x 5) of the complement of the unit vector g (columns 2-6 of
    the Householder reflection I − v vᵀ / (vᵀv), v = g ± e1, which maps g to ∓e1)."""
    v = np.array(g, dtype=float)
    v[0] += 1.0 if v[0] >= 0.0 else -1.0
    return (np.eye(6) - np.outer(v, v) / (0.5 * (v @ v)))[:, 1:]


class Consistency:
    """The terms of eq. 49' at one configuration: G, g, P_g, the QR of C = G P_g, w and s.

    Args:
        sys: the model.
        S: a non-redundant set.
        q: (9,) configuration.
    """

    def __init__(self, sys: SystemParams, S: ActuationSet, q: npt.ArrayLike):
        q = np.asarray(q, dtype=float)
        self.P, self.A = reduced_rows(S)
        self.PhiT = constraint_jacobian(sys, q).T
        """Φ_qᵀ (9 x 6)."""
        self.G = self.PhiT[self.P, :]
        """The reduced matrix (6 x 6)."""
        self.g = force_direction(sys, S, q)
        self.Pg = complement(self.g)
        self.Q, self.R = np.linalg.qr(self.G @ self.Pg, mode="complete")
        self.w = self.Q[:, 5]
        """The unit left null vector of C = G P_g."""
        self.Gg = self.G @ self.g
        self.s = float(self.w @ self.Gg)
        """s of eq. 49' (0 at the ASC), N per N of f."""

    def H(self, b: np.ndarray) -> float:
        """H = wᵀ b_P of eq. 49' for b = M q̈ + h (9,)."""
        return float(self.w @ np.asarray(b)[self.P])

    def lam(self, b: np.ndarray, f: float) -> np.ndarray:
        """λ (6,) = P_g μ + g f with C μ = b_P − G g f solved in the least-squares sense."""
        r = self.Q.T @ (np.asarray(b)[self.P] - self.Gg * f)
        mu = np.linalg.solve(self.R[:5], r[:5])
        return self.Pg @ mu + self.g * f

    def torques(self, b: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """τ_S = b_A − (Φ_qᵀ λ)_A, N m (order of S)."""
        return np.asarray(b)[self.A] - (self.PhiT @ lam)[self.A]


def consistency(sys: SystemParams, S: ActuationSet, q: npt.ArrayLike) -> Consistency:
    """The :class:`Consistency` terms of S at q."""
    return Consistency(sys, S, q)


def bounded_force(H: float, s: float, F_max: float) -> float:
    """f_b = H s / (s² + z0²), z0 = H / (2 F*) (eq. 58'), N; 0 where H = s = 0."""
    z0 = H / (2.0 * F_max)
    den = s * s + z0 * z0
    return H * s / den if den > 0.0 else 0.0


def force_torques(sys: SystemParams, S: ActuationSet, q, dq, ddq) -> tuple[np.ndarray, float]:
    """(τ_S (3,), f) of the plain solve at one state, f = H / s (±inf at an ASC).

    Raises:
        ActuationError: exactly at an ASC (s = 0), where no finite torques exist.
    """
    c = Consistency(sys, S, q)
    b = mass_matrix(sys, np.asarray(q)) @ np.asarray(ddq) + bias(sys, q, dq)
    H = c.H(b)
    if c.s == 0.0:
        raise ActuationError(f"torque solve of {S.name} is singular (an ASC)")
    f = H / c.s
    return c.torques(b, c.lam(b, f)), f


def planned_internal_force(scenario: Scenario, S: ActuationSet, t: npt.ArrayLike) -> np.ndarray:
    """f of eq. 57' on the planned motion (θ̈R = θ̈R*), N, at times t: the solve G λ = b_P,
    f = g · λ (±inf where G is exactly singular)."""
    sys = scenario.system
    plan = PlannedMotion(sys, scenario.trajectory)
    q, dq, ddq = plan.joints(np.atleast_1d(np.asarray(t, dtype=float)))
    P, _ = reduced_rows(S)
    b = np.einsum("...ij,...j->...i", mass_matrix(sys, q), ddq) + bias(sys, q, dq)
    G = np.swapaxes(constraint_jacobian(sys, q), -1, -2)[..., P, :]
    g = force_direction(sys, S, q)
    out = np.empty(len(q))
    for i in range(len(q)):
        try:
            out[i] = g[i] @ np.linalg.solve(G[i], b[i, P])
        except np.linalg.LinAlgError:
            out[i] = math.inf
    return out
