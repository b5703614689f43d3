"""Recording the samples of a MuJoCo run into preallocated columns (off the hot path).

Per sample only raw copies into arrays allocated once per run: time, qpos/qvel of the nine
coordinates, the wrist sensors (force/torque at B and D, site frames), the site frames of
the wrists and welds, and the law's kernel buffer (its BUF_OUT output floats) when the
compiled law produced the sample. λ from MuJoCo's sensors and the weld violation are
computed once per run, vectorised, by the same formulas as
:func:`experiments.sim.wrench.wrist_lambda` and :func:`experiments.sim.model.weld_violation`
(tests/test_sampling.py compares them per sample).
"""

from __future__ import annotations

import numpy as np

from experiments.sim.model import WELDS
from experiments.sim.wrench import WRIST_SITES

__all__ = ["SampleBuffer", "copy_sample"]


def copy_sample(k, qpos, qvel, sens, xpos, xmat, ctrl, qadr, vadr, sadr, sid, act,
                Q, DQ, S, XP, XM, C, row, L):  # fmt: skip
    """Row k of every column from MuJoCo's arrays (the np.take of each), and the law row."""
    for i in range(qadr.shape[0]):
        Q[k, i] = qpos[qadr[i]]
    for i in range(vadr.shape[0]):
        DQ[k, i] = qvel[vadr[i]]
    for i in range(sadr.shape[0]):
        S[k, i] = sens[sadr[i]]
    for i in range(sid.shape[0]):
        for j in range(3):
            XP[k, i, j] = xpos[sid[i], j]
        for j in range(9):
            XM[k, i, j] = xmat[sid[i], j]
    for i in range(act.shape[0]):
        C[k, i] = ctrl[act[i]]
    for i in range(row.shape[0]):
        L[k, i] = row[i]


try:
    from controller.compiled.chain import AVAILABLE as _NUMBA
    from controller.compiled.chain import _jit

    _copy = _jit(copy_sample) if _NUMBA else None
except ImportError:  # pragma: no cover
    _copy = None


class SampleBuffer:
    """Columns for up to n samples of one run.

    Args:
        model, data: the run's MuJoCo model and data.
        n: maximum number of samples.
        qadr, vadr: qpos/qvel addresses of the nine coordinates (QPOS_NAMES order).
        law_width: width of a law-buffer row (controller.compiled.fast.BUF_OUT).
        act: actuator ids of the run's motors, whose applied controls are recorded.
    """

    def __init__(self, model, data, n: int, qadr, vadr, law_width: int, act=()):
        self.data = data
        self.n = 0
        self.qadr = np.asarray(qadr, dtype=np.int64)
        self.vadr = np.asarray(vadr, dtype=np.int64)
        names = [f"{s}_{k}" for s in WRIST_SITES for k in ("force", "torque")]
        self.sadr = np.concatenate(
            [np.arange(3) + int(model.sensor(nm).adr[0]) for nm in names]
        ).astype(np.int64)
        sites = list(WRIST_SITES) + [s for pair in WELDS for s in pair]
        self.site_ids = np.array([model.site(s).id for s in sites], dtype=np.int64)
        self.t = np.empty(n)
        self.q = np.empty((n, 9))
        self.dq = np.empty((n, 9))
        self.sens = np.empty((n, self.sadr.size))
        self.xpos = np.empty((n, self.site_ids.size, 3))
        self.xmat = np.empty((n, self.site_ids.size, 9))
        self.law = np.empty((n, law_width))
        self.act = np.asarray(act, dtype=np.int64)
        self.ctrl = np.empty((n, self.act.size))
        """The applied controls of the motors act at each sample, N m."""

        d = data  # views of MjData's arrays (stable for its lifetime), taken once
        self._src = (d.qpos, d.qvel, d.sensordata, d.site_xpos, d.site_xmat, d.ctrl)
        self._adr = (self.qadr, self.vadr, self.sadr, self.site_ids, self.act)
        self._dst = (self.q, self.dq, self.sens, self.xpos, self.xmat, self.ctrl)
        self._none = np.zeros(0)

    def record(self, law_row: np.ndarray | None = None) -> int:
        """Copy the current (forwarded) state; law_row: the kernel buffer, if any. Returns
        the sample's index. One compiled call (:func:`copy_sample`), the same copies as
        np.take of each column."""
        k = self.n
        self.t[k] = self.data.time
        row = self._none if law_row is None else law_row
        if _copy is not None and self.law.shape[1] >= row.shape[0]:
            _copy(k, *self._src, *self._adr, *self._dst, row, self.law)
        else:  # no numba: the same copies with numpy
            d = self.data
            np.take(d.qpos, self.qadr, out=self.q[k])
            np.take(d.qvel, self.vadr, out=self.dq[k])
            np.take(d.sensordata, self.sadr, out=self.sens[k])
            np.take(d.site_xpos, self.site_ids, axis=0, out=self.xpos[k])
            np.take(d.site_xmat, self.site_ids, axis=0, out=self.xmat[k])
            if law_row is not None:
                self.law[k] = law_row
            if self.act.size:
                np.take(d.ctrl, self.act, out=self.ctrl[k])
        self.n = k + 1
        return k

    def wrist_lambda(self) -> np.ndarray:
        """λ (n, 6) in N, N, N m from the wrist sensors (wrench.wrist_lambda, vectorised)."""
        n = self.n
        out = np.empty((n, 6))
        for j in range(len(WRIST_SITES)):
            R = self.xmat[:n, j].reshape(n, 3, 3)
            f = np.einsum("nij,nj->ni", R, self.sens[:n, 6 * j : 6 * j + 3])
            tq = np.einsum("nij,nj->ni", R, self.sens[:n, 6 * j + 3 : 6 * j + 6])
            out[:, 3 * j], out[:, 3 * j + 1], out[:, 3 * j + 2] = -f[:, 0], -f[:, 1], -tq[:, 2]
        return out

    def weld_violation(self) -> np.ndarray:
        """(n, 2): largest position (m) and rotation (rad) mismatch of the welds.

        The rotation angle of R_rel = R_handᵀ R_obj as atan2(|vee(R_rel - R_relᵀ)| / 2,
        (tr R_rel - 1) / 2), accurate for the small angles of a weld (the quaternion route of
        model.weld_violation gives the same angle).
        """
        n = self.n
        out = np.zeros((n, 2))
        w0 = len(WRIST_SITES)
        for i in range(len(WELDS)):
            a, b = w0 + 2 * i, w0 + 2 * i + 1
            pos = np.linalg.norm(self.xpos[:n, a] - self.xpos[:n, b], axis=1)
            Ra = self.xmat[:n, a].reshape(n, 3, 3)
            Rb = self.xmat[:n, b].reshape(n, 3, 3)
            Rr = np.einsum("nji,njk->nik", Ra, Rb)
            v = np.stack(
                [Rr[:, 2, 1] - Rr[:, 1, 2], Rr[:, 0, 2] - Rr[:, 2, 0], Rr[:, 1, 0] - Rr[:, 0, 1]],
                axis=1,
            )
            s = 0.5 * np.linalg.norm(v, axis=1)
            c = 0.5 * (Rr[:, 0, 0] + Rr[:, 1, 1] + Rr[:, 2, 2] - 1.0)
            rot = np.arctan2(s, c)
            out[:, 0] = np.maximum(out[:, 0], pos)
            out[:, 1] = np.maximum(out[:, 1], rot)
        return out
