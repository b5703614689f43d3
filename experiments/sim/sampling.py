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

__all__ = ["SampleBuffer"]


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

    def record(self, law_row: np.ndarray | None = None) -> int:
        """Copy the current (forwarded) state; law_row: the kernel buffer, if any. Returns
        the sample's index."""
        k, d = self.n, self.data
        self.t[k] = d.time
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
