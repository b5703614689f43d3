r"""Compiled torques of a redundant set (method "redundant", and "none" on 4-6 joints;
controller/methods/redundant.py, controller.actuation.solve_torques) (numba; numpy only).

At the chain state in the buffer (q, q̇, and q̈ of the PD command, no deviation), with
b = M q̈ + h, the weighted minimum-norm torques

    τ_S = argmin Σ w_j τ_j²   subject to   B_S τ_S + Φ_qᵀ λ = b

by the null-space method: a Householder QR of Φ_qᵀ = [Q1 N] [R; 0] (9 x 6) gives N, an
orthonormal basis of the feasible motions (the complement of the range of Φ_qᵀ); projected on
it λ drops out,

    C τ_S = Nᵀ b,   C = Nᵀ B_S (3 x n),   τ_S = W⁻¹ Cᵀ (C W⁻¹ Cᵀ)⁻¹ Nᵀ b,

and R λ = Q1ᵀ (b − B_S τ_S). The same solution as the Python route (a pseudo-inverse of the
projected equations; any orthonormal basis gives the same τ). Decisions: not the 3 x 3 route
through the chain's velocity map V (also a basis, but not orthonormal: V ~ 1/sin θ2L near arm
L's own singularity, 5e-9 relative there against 1e-16 here, both checked against a 40-digit
KKT solve), and not the (n + 15)-row KKT solve (as accurate, 2.5x the time). F0 is the axial
force of λR along link 2R. Table in the tail of p at p[_OMETH]: the n actuated joints' rows of q,
then w_j.
"""

from __future__ import annotations

import math

from controller.compiled.chain import (
    _NTAU,
    _OMETH,
    BUF_LAM,
    BUF_Q,
    BUF_TAU,
    BUF_WORK,
    STATUS_FALLBACK,
    STATUS_OK,
    _axial,
    _rows_jac,
    _solve_sym3,
    jit_all,
)

__all__ = ["redundant_torques", "axial_force"]

_QR = BUF_WORK + 63
"""Scratch after h and Φ_qᵀ: Φ_qᵀ becoming R (54), the reflections (54), Qᵀ of the n unit
vectors of the motors and of b (at most 7 x 9)."""


def redundant_torques(p, buf):
    """τ_S (p[_NTAU] slots), λ and F0 into buf from the chain state in it; STATUS_OK, or
    STATUS_FALLBACK where C W⁻¹ Cᵀ or R is singular (τ or λ not finite)."""
    n, o = int(p[_NTAU]), int(p[_OMETH])
    W = BUF_WORK
    b, JT = buf[W:W + 9], buf[W + 9:W + 63]
    _rows_jac(p, buf, b, JT)
    A, V, E = buf[_QR:_QR + 54], buf[_QR + 54:_QR + 108], buf[_QR + 108:_QR + 171]
    for i in range(54):
        A[i] = JT[i]  # Φ_qᵀ, 9 x 6 row-major, becomes R (rows 0..5) by Householder
    for k in range(6):  # reflection k: v (rows k..8) into V[9 k:], H = I − 2 v vᵀ / vᵀv
        nx = 0.0
        for r in range(k, 9):
            nx += A[6 * r + k] * A[6 * r + k]
        nx = math.sqrt(nx)
        alpha = -nx if A[6 * k + k] >= 0.0 else nx
        vv = 0.0
        for r in range(9):
            v = 0.0 if r < k else A[6 * r + k] - (alpha if r == k else 0.0)
            V[9 * k + r] = v
            vv += v * v
        if vv == 0.0:
            continue
        for c in range(k, 6):
            d = 0.0
            for r in range(k, 9):
                d += V[9 * k + r] * A[6 * r + c]
            d *= 2.0 / vv
            for r in range(k, 9):
                A[6 * r + c] -= d * V[9 * k + r]
    # Qᵀ b and Qᵀ e_a of the actuated rows (E: n + 1 columns of 9)
    for j in range(n + 1):
        for r in range(9):
            E[9 * j + r] = b[r] if j == n else (1.0 if r == int(p[o + j]) else 0.0)
        _reflect(V, E, 9 * j)
    # C = Nᵀ B (3 x n: rows 6..8 of Qᵀ e_a), r = Nᵀ b; N = C W⁻¹ Cᵀ (3 x 3)
    qb = 9 * n
    r0, r1, r2 = E[qb + 6], E[qb + 7], E[qb + 8]
    n00 = n01 = n02 = n11 = n12 = n22 = 0.0
    for j in range(n):
        wi = 1.0 / p[o + n + j]
        c0, c1, c2 = E[9 * j + 6], E[9 * j + 7], E[9 * j + 8]
        n00 += wi * c0 * c0
        n01 += wi * c0 * c1
        n02 += wi * c0 * c2
        n11 += wi * c1 * c1
        n12 += wi * c1 * c2
        n22 += wi * c2 * c2
    y0, y1, y2 = _solve_sym3(n00, n01, n02, n11, n12, n22, r0, r1, r2)
    for j in range(n):
        tau = (E[9 * j + 6] * y0 + E[9 * j + 7] * y1 + E[9 * j + 8] * y2) / p[o + n + j]
        if not math.isfinite(tau):
            return STATUS_FALLBACK
        buf[BUF_TAU + j] = tau
        for r in range(6):  # Q1ᵀ (b − B_S τ_S)
            E[qb + r] -= tau * E[9 * j + r]
    for c in range(5, -1, -1):  # R λ = Q1ᵀ (b − B_S τ_S)
        acc = E[qb + c]
        for d in range(c + 1, 6):
            acc -= A[6 * c + d] * buf[BUF_LAM + d]
        lam = acc / A[6 * c + c]
        if not math.isfinite(lam):
            return STATUS_FALLBACK
        buf[BUF_LAM + c] = lam
    return STATUS_OK


def _reflect(V, x, off):
    """x[off:off + 9] ← Qᵀ x = H5 ... H0 x with the reflections in V."""
    for k in range(6):
        vv = 0.0
        d = 0.0
        for r in range(k, 9):
            vv += V[9 * k + r] * V[9 * k + r]
            d += V[9 * k + r] * x[off + r]
        if vv == 0.0:
            continue
        d *= 2.0 / vv
        for r in range(k, 9):
            x[off + r] -= d * V[9 * k + r]


def axial_force(buf):
    """F0 = λR · (cos θ12R, sin θ12R), N (the F0 of eqs. 47-48 read off λ, any set)."""
    return _axial(buf[BUF_Q + 3] + buf[BUF_Q + 4], buf[BUF_LAM + 3], buf[BUF_LAM + 4])



jit_all(globals(), "axial_force _reflect redundant_torques")
