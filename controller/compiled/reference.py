r"""The methods' references in the compiled kernel: what ``consistent`` and ``optimal`` change in
the plan, and the reference force of ``optimal`` (numba; numpy only, no MuJoCo).

Every table lives in the tail of the parameter vector p (after its N_PARAMS scalars, layout of
:mod:`controller.compiled.chain`), so that the kernel, the native callback, the discrete
controller and the compiled planner take them with no new argument.

* **Corrections** (method "consistent", controller/methods/consistent.py): p[_NCOR] rows of
  5 floats from p[_OCOR]: t_c, W, the amplitude (3). Inside the first window |s| < 1,
  s = (t − t_c)/W, the planned θR gains δ = a b(s), δ̇ = a b'(s)/W, δ̈ = a b''(s)/W²,
  b(s) = (1 − s²)³ (:func:`correction_offsets`; ``Correction.scalar_offsets``).
* **Passages** (method "optimal", controller/methods/optimal.py): p[_NPAS] headers of
  PAS_SIZE floats from p[_OPAS]: t0, t1, N, the offset of the nodes (N + 1 rows: t, θR, θ̇R,
  θ̈R), the offset and length of the reference force table (times, then f*), μ. In
  [t0, t1] (the first passage that holds t) the planned θR, θ̇R, θ̈R are the cubic Hermite
  interpolants of the nodes (:func:`passage_sample`; ``Passage.sample``), and
  :func:`reference_force` gives (f*(t), μ) by linear interpolation (``np.interp``).

:func:`pack` builds the tail from a law (the Python side: each law class writes its own
method and tables, ``kernel_pack``, so this module knows no law class); the readers are
compiled.
"""

from __future__ import annotations

import numpy as np

from controller.compiled.chain import (
    _LQH,
    _LQN,
    _LQO,
    _NCOR,
    _NPAS,
    _OCOR,
    _OPAS,
    N_PARAMS,
    jit_all,
)

__all__ = ["COR_SIZE", "PAS_SIZE", "NODE_SIZE", "RULE_EQ58", "RULE_CLIP", "RULE_DAMPED",
           "KIND_PD", "KIND_LQR", "KIND_REDUNDANT", "KIND_SWITCH", "pack", "correction_offsets",
           "passage_index", "passage_sample", "reference_force"]  # fmt: skip

COR_SIZE = 5
"""Floats per correction: t_c, W, amplitude (3)."""
PAS_SIZE = 7
"""Floats per passage header: t0, t1, N, node offset, force-table offset, its length, μ."""
NODE_SIZE = 10
"""Floats per node: t, θR (3), θ̇R (3), θ̈R (3)."""
RULE_EQ58, RULE_CLIP, RULE_DAMPED = 0.0, 1.0, 2.0
"""p[_RULE]: the force in a neighbourhood (eq. 58; the clip of "consistent"; the damped force
of "optimal")."""
KIND_PD, KIND_LQR, KIND_REDUNDANT, KIND_SWITCH = 0.0, 1.0, 2.0, 3.0
"""p[_KIND]: the law (PD plus computed torque; the LQR; minimum-norm torques of a redundant
set; the hand-over between sets)."""


def pack(law, p: np.ndarray) -> np.ndarray:
    """p (N_PARAMS,) with the law's method written into it and its reference appended, by the
    law itself: ``law.kernel_pack(p, put)`` sets p's method entries (p[_KIND], p[_RULE], the
    tables' counts) and hands each table to ``put(array) -> offset`` (its offset in the
    returned vector; the array is kept and read when the vector is assembled, so a table may
    be filled after it is put, its size fixed). The corrections of method "consistent", the
    passages and force tables of "optimal", the tables of "lqr" (x*, τ*, K on its grid), the
    sets of "switch", the weights of a redundant set; the PD law of a 3-joint set leaves p as
    it is (each law's module, controller/law.py and controller/methods/)."""
    p = np.array(p[:N_PARAMS], dtype=float)
    tail: list[np.ndarray] = []
    size = [N_PARAMS]

    def put(a) -> int:
        a = np.asarray(a, dtype=float)
        off = size[0]
        size[0] += a.size
        tail.append(a)
        return off

    law.kernel_pack(p, put)
    return np.concatenate([p, *(np.ravel(a) for a in tail)])


def correction_offsets(t, p):
    """(found, δ (3), δ̇ (3), δ̈ (3)) of the first correction whose window holds t."""
    for i in range(int(p[_NCOR])):
        o = int(p[_OCOR]) + COR_SIZE * i
        W = p[o + 1]
        s = (t - p[o]) / W
        if -1.0 < s < 1.0:
            u = 1.0 - s * s
            b, b1, b2 = u**3, -6.0 * s * u * u / W, u * (30.0 * s * s - 6.0) / W**2
            a0, a1, a2 = p[o + 2], p[o + 3], p[o + 4]
            return (True, b * a0, b * a1, b * a2, b1 * a0, b1 * a1, b1 * a2,
                    b2 * a0, b2 * a1, b2 * a2)  # fmt: skip
    return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0


def passage_index(t, p):
    """The first passage whose [t0, t1] holds t, or −1."""
    for i in range(int(p[_NPAS])):
        o = int(p[_OPAS]) + PAS_SIZE * i
        if p[o] <= t <= p[o + 1]:
            return i
    return -1


def passage_sample(t, p, i):
    """(θR (3), θ̇R (3), θ̈R (3)) of passage i at t: the cubic Hermite interpolants of its
    nodes (Passage.sample)."""
    o = int(p[_OPAS]) + PAS_SIZE * i
    t0, t1, n, nd = p[o], p[o + 1], int(p[o + 2]), int(p[o + 3])
    h = (t1 - t0) / n
    k = min(max(int((t - t0) / h), 0), n - 1)
    r0, r1 = nd + NODE_SIZE * k, nd + NODE_SIZE * (k + 1)
    s = (t - p[r0]) / h
    s2, s3 = s * s, s * s * s
    h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
    d00, d10, d01, d11 = 6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s
    return (_h(h00, h10, h01, h11, h, p, r0, r1, 1, 4),
            _h(h00, h10, h01, h11, h, p, r0, r1, 2, 5),
            _h(h00, h10, h01, h11, h, p, r0, r1, 3, 6),
            _h(h00, h10, h01, h11, h, p, r0, r1, 4, 7),
            _h(h00, h10, h01, h11, h, p, r0, r1, 5, 8),
            _h(h00, h10, h01, h11, h, p, r0, r1, 6, 9),
            _h(d00, d10, d01, d11, h, p, r0, r1, 4, 7) / h,
            _h(d00, d10, d01, d11, h, p, r0, r1, 5, 8) / h,
            _h(d00, d10, d01, d11, h, p, r0, r1, 6, 9) / h)  # fmt: skip


def _h(c00, c10, c01, c11, h, p, r0, r1, iy, idy):
    """c00 y0 + c10 h y0' + c01 y1 + c11 h y1' of the node columns iy (value), idy (slope)."""
    return c00 * p[r0 + iy] + c10 * h * p[r0 + idy] + c01 * p[r1 + iy] + c11 * h * p[r1 + idy]


def reference_force(t, p):
    """(f*(t), μ) of the first passage whose force table holds t, else (0, 0): np.interp on
    the table's times (N, unit of s)."""
    for i in range(int(p[_NPAS])):
        o = int(p[_OPAS]) + PAS_SIZE * i
        off, m = int(p[o + 4]), int(p[o + 5])
        t0, t1 = p[off], p[off + m - 1]
        if not (t0 <= t <= t1):
            continue
        mu = p[o + 6]
        if t == t1:
            return p[off + 2 * m - 1], mu
        j = min(max(int((t - t0) / ((t1 - t0) / (m - 1))), 0), m - 2)
        while j > 0 and p[off + j] > t:
            j -= 1
        while j < m - 2 and p[off + j + 1] <= t:
            j += 1
        x0, x1 = p[off + j], p[off + j + 1]
        f0, f1 = p[off + m + j], p[off + m + j + 1]
        return (f1 - f0) / (x1 - x0) * (t - x0) + f0, mu
    return 0.0, 0.0


def lqr_tables(p):
    """(n, h, offset) of the LQR's tables: x* (n x 6), then τ* (n x 3), then K (n x 3 x 6)."""
    return int(p[_LQN]), p[_LQH], int(p[_LQO])


jit_all(globals(), "correction_offsets passage_index _h passage_sample reference_force lqr_tables")
