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

:func:`pack` builds the tail from a law (the Python side); the readers are compiled.
"""

from __future__ import annotations

import numpy as np

from controller.compiled.chain import (
    _KIND,
    _LQH,
    _LQN,
    _LQO,
    _NCOR,
    _NPAS,
    _OCOR,
    _OMETH,
    _OPAS,
    _RULE,
    AVAILABLE,
    N_PARAMS,
    _jit,
)

__all__ = ["PAS_SIZE", "NODE_SIZE", "pack", "correction_offsets", "passage_index",
           "passage_sample", "reference_force"]  # fmt: skip

COR_SIZE = 5
"""Floats per correction: t_c, W, amplitude (3)."""
PAS_SIZE = 7
"""Floats per passage header: t0, t1, N, node offset, force-table offset, its length, μ."""
NODE_SIZE = 10
"""Floats per node: t, θR (3), θ̇R (3), θ̈R (3)."""
RULE_EQ58, RULE_CLIP, RULE_DAMPED = 0.0, 1.0, 2.0
KIND_PD, KIND_LQR, KIND_REDUNDANT, KIND_SWITCH = 0.0, 1.0, 2.0, 3.0


def pack(law, p: np.ndarray) -> np.ndarray:
    """p (N_PARAMS,) with the law's method written into it and its reference appended: the
    corrections of a ConsistentLaw, the passages and force tables of an OptimalLaw, the
    tables of an LqrLaw (x*, τ*, K on its grid); a plain law leaves p as it is."""
    from controller.law import PAPER_SET
    from controller.methods.consistent import ConsistentLaw
    from controller.methods.lqr import LqrLaw
    from controller.methods.optimal import OptimalLaw
    from controller.methods.redundant import RedundantLaw
    from controller.methods.switching import SwitchLaw

    p = np.array(p[:N_PARAMS], dtype=float)
    tail: list[np.ndarray] = []

    def put(a) -> int:
        off = N_PARAMS + sum(x.size for x in tail)
        tail.append(np.ascontiguousarray(a, dtype=float).ravel())
        return off

    if type(law) is ConsistentLaw:
        p[_RULE] = RULE_CLIP
        rows = [(c.t_c, c.W, *c.amplitude) for c in law.corrections]
        p[_NCOR] = len(rows)
        p[_OCOR] = put(np.array(rows, dtype=float).reshape(-1, COR_SIZE))
    elif type(law) is OptimalLaw:
        p[_RULE] = RULE_DAMPED
        heads = np.zeros((len(law.passages), PAS_SIZE))
        p[_NPAS] = len(law.passages)
        p[_OPAS] = put(heads)  # filled below (the array in tail is a copy: rewrite it)
        for i, (ps, (ts, f, mu)) in enumerate(zip(law.passages, law._tables, strict=True)):
            nodes = np.column_stack([ps.t, ps.X, ps.A])
            heads[i] = (ps.t0, ps.t1, len(ps.t) - 1, put(nodes), put(np.r_[ts, f]), len(ts), mu)
        tail[0] = heads.ravel()
    elif type(law) is SwitchLaw:
        p[_KIND] = KIND_SWITCH
        rows = [(*S.indices, *(law._col[j] for j in S.joints), 1.0 if S == PAPER_SET else 0.0)
                for S in (law.nominal, *law.candidates)]  # fmt: skip
        p[_OMETH] = put(np.r_[len(rows), law.c_off, law.c_on, np.ravel(rows)])
    elif law.S.redundant:  # RedundantLaw, or "none" on a redundant set (all weights 1)
        p[_KIND] = KIND_REDUNDANT
        w = law.torque_weights if type(law) is RedundantLaw else np.ones(len(law.S.joints))
        p[_OMETH] = put(np.r_[law.S.indices, np.asarray(w, dtype=float)])
    elif type(law) is LqrLaw:
        p[_KIND] = KIND_LQR
        p[_LQN], p[_LQH] = len(law.t_grid), law.t_grid[1] - law.t_grid[0]
        p[_LQO] = put(np.concatenate([law.x_ref.ravel(), law.tau_ref.ravel(), law.K.ravel()]))
    return np.concatenate([p, *tail])


def set_names(law) -> tuple[str, ...]:
    """The names of a SwitchLaw's sets in the kernel's order (the nominal set first)."""
    return tuple(S.name for S in (law.nominal, *law.candidates))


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


if AVAILABLE:
    correction_offsets = _jit(correction_offsets)
    passage_index = _jit(passage_index)
    _h = _jit(_h)
    passage_sample = _jit(passage_sample)
    reference_force = _jit(reference_force)
    lqr_tables = _jit(lqr_tables)
