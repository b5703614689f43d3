"""The per-run vectorised sample columns against the per-sample MuJoCo readers."""

from __future__ import annotations

import mujoco
import numpy as np

from controller.params import Scenario
from controller.trajectory import PlannedMotion
from experiments.sim.model import QPOS_NAMES, build_model, set_state, weld_violation
from experiments.sim.sampling import SampleBuffer
from experiments.sim.wrench import wrist_lambda


def test_sample_columns_match_wrist_lambda_and_weld_violation():
    scn = Scenario()
    model = build_model(scn)
    data = mujoco.MjData(model)
    qadr = [int(model.joint(n).qposadr[0]) for n in QPOS_NAMES]
    vadr = [int(model.joint(n).dofadr[0]) for n in QPOS_NAMES]
    buf = SampleBuffer(model, data, 12, qadr, vadr, law_width=4)
    plan = PlannedMotion(scn.system, scn.trajectory)
    rng = np.random.default_rng(3)
    ref_lam, ref_weld = [], []
    for i, t in enumerate(np.linspace(0.0, 9.0, 12)):
        q, dq, _ = plan.joints(np.asarray(t))
        # off the weld manifold (violations 1e-6..1e-2 m, rad) and with random torques
        q = q + rng.normal(0.0, 10.0 ** rng.uniform(-6, -2), 9)
        set_state(model, data, q, dq + rng.normal(0.0, 0.5, 9))
        data.ctrl[:] = rng.normal(0.0, 2.0, model.nu)
        data.time = t
        mujoco.mj_forward(model, data)
        buf.record(np.full(4, float(i)))
        ref_lam.append(wrist_lambda(model, data))
        ref_weld.append(weld_violation(model, data, update=False))
    ref_lam, ref_weld = np.array(ref_lam), np.array(ref_weld)
    assert buf.n == 12
    np.testing.assert_allclose(buf.wrist_lambda(), ref_lam, rtol=1e-12, atol=1e-12)  # N
    w = buf.weld_violation()
    assert ref_weld.min() > 1e-7  # the states really violate the welds
    np.testing.assert_allclose(w[:, 0], ref_weld[:, 0], rtol=1e-12)  # m
    # rad: matrix and quaternion routes agree to round-off of entries ~1 (measured 1.7e-11
    # relative at angles ≥ 3e-6 rad, i.e. ~1e-16 rad absolute)
    np.testing.assert_allclose(w[:, 1], ref_weld[:, 1], rtol=1e-9, atol=1e-15)
    np.testing.assert_array_equal(buf.t, np.linspace(0.0, 9.0, 12))
    np.testing.assert_array_equal(buf.law[:, 0], np.arange(12.0))
