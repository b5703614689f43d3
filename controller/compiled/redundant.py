r"""Compiled torques of a redundant set (method "redundant", and "none" on 4-6 joints;
controller/methods/redundant.py, controller.actuation.solve_torques) (numba; numpy only).

At the chain state in the buffer (q, q̇, and q̈ of the PD command, no deviation), with
b = M q̈ + h, the weighted minimum-norm torques

    τ_S = argmin ½ Σ w_j τ_j²   subject to   B_S τ_S + Φ_qᵀ λ = b

are the solution of the KKT system (unknowns τ_S, λ and the multipliers ν of the 9 equations)

    [ W    0    B_Sᵀ ] [τ_S]   [0]
    [ 0    0    Φ_q  ] [ λ ] = [0]          (n + 15 rows),
    [ B_S  Φ_qᵀ 0    ] [ ν ]   [b]

by Gaussian elimination with partial pivoting (chain._solve): the solution the Python route
finds with a pseudo-inverse of the projected equations. Decision: not the smaller 3 x 3
route through the chain's velocity map V (τ = W⁻¹Cᵀ(CW⁻¹Cᵀ)⁻¹Vᵀb, C = VᵀB_S), which loses
digits where arm L nears its own singularity (V ~ 1/sin θ2L: 5e-9 relative at sin θ2L = 0.025
against 1e-16 for the KKT route, both checked against a 40-digit solve). F0 is the axial force
of λR along link 2R. Table in the tail of p at p[_OMETH]: the n actuated joints' rows of q,
then w_j.
"""

from __future__ import annotations

import math

from controller.compiled.chain import (
    _NTAU,
    _OMETH,
    AVAILABLE,
    BUF_LAM,
    BUF_Q,
    BUF_TAU,
    BUF_WORK,
    STATUS_FALLBACK,
    STATUS_OK,
    _jit,
    _rows_jac,
    _solve,
)

__all__ = ["redundant_torques", "axial_force"]

_KKT = BUF_WORK + 63
"""Scratch of the KKT system (at most 21 x 21) and its right-hand side, after h and Φ_qᵀ."""


def redundant_torques(p, buf):
    """τ_S (p[_NTAU] slots), λ and F0 into buf from the chain state in it; STATUS_OK, or
    STATUS_FALLBACK where the KKT system is singular (τ not finite)."""
    n, o = int(p[_NTAU]), int(p[_OMETH])
    W = BUF_WORK
    b, JT = buf[W:W + 9], buf[W + 9:W + 63]
    _rows_jac(p, buf, b, JT)
    N = n + 15
    K, r = buf[_KKT:_KKT + N * N], buf[_KKT + N * N:_KKT + N * N + N]
    for i in range(N * N):
        K[i] = 0.0
    for i in range(N):
        r[i] = 0.0
    nu = n + 6
    for j in range(n):
        a = int(p[o + j])
        K[N * j + j] = p[o + n + j]  # w_j
        K[N * j + nu + a] = 1.0  # B_Sᵀ
        K[N * (nu + a) + j] = 1.0  # B_S
    for a in range(9):
        for c in range(6):
            K[N * (n + c) + nu + a] = JT[6 * a + c]  # Φ_q
            K[N * (nu + a) + n + c] = JT[6 * a + c]  # Φ_qᵀ
        r[nu + a] = b[a]
    _solve(K, r, N)
    for j in range(n):
        if not math.isfinite(r[j]):
            return STATUS_FALLBACK
        buf[BUF_TAU + j] = r[j]
    for c in range(6):
        buf[BUF_LAM + c] = r[n + c]
    return STATUS_OK


def axial_force(buf):
    """F0 = λR · (cos θ12R, sin θ12R), N (the F0 of eqs. 47-48 read off λ, any set)."""
    t12 = buf[BUF_Q + 3] + buf[BUF_Q + 4]
    return math.cos(t12) * buf[BUF_LAM + 3] + math.sin(t12) * buf[BUF_LAM + 4]



if AVAILABLE:
    axial_force = _jit(axial_force)
    redundant_torques = _jit(redundant_torques)
