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


def test_compiled_sample_copy_equals_numpy_take():
    """SampleBuffer.record's one compiled copy against np.take of each column (exactly)."""
    scn = Scenario()
    model = build_model(scn)
    data = mujoco.MjData(model)
    qadr = [int(model.joint(n).qposadr[0]) for n in QPOS_NAMES]
    vadr = [int(model.joint(n).dofadr[0]) for n in QPOS_NAMES]
    act = list(range(model.nu))
    buf = SampleBuffer(model, data, 5, qadr, vadr, law_width=6, act=act)
    rng = np.random.default_rng(4)
    for i in range(5):
        data.qpos[:] = rng.normal(size=model.nq)
        data.qvel[:] = rng.normal(size=model.nv)
        data.ctrl[:] = rng.normal(size=model.nu)
        mujoco.mj_forward(model, data)
        row = rng.normal(size=6)
        buf.record(row)
        np.testing.assert_array_equal(buf.q[i], np.take(data.qpos, qadr))
        np.testing.assert_array_equal(buf.dq[i], np.take(data.qvel, vadr))
        np.testing.assert_array_equal(buf.sens[i], np.take(data.sensordata, buf.sadr))
        np.testing.assert_array_equal(buf.xpos[i], np.take(data.site_xpos, buf.site_ids, axis=0))
        np.testing.assert_array_equal(buf.xmat[i], np.take(data.site_xmat, buf.site_ids, axis=0))
        np.testing.assert_array_equal(buf.ctrl[i], data.ctrl[act])
        np.testing.assert_array_equal(buf.law[i], row)


def test_result_columns_from_kernel_rows_equal_the_law_outputs():
    """The result's law columns sliced from the kernel rows (the fast output path) against
    gathering them from one LawOutput per sample (the path of the Python law): identical."""
    from controller.compiled import fast
    from controller.methods import make_law
    from controller.scenario import load_scenario
    from experiments.sim.simulate import _law_columns, _LazyOutputs

    for spec in ([], ['control.method="switch"']):
        scn = load_scenario("", "t", [*spec, "trajectory.duration=3.2"])
        fl = fast.FastLaw(make_law(scn))
        plan = PlannedMotion(scn.system, scn.trajectory)
        ts = np.linspace(0.0, 3.2, 300)
        rows = []
        for t in ts:
            q, dq, _ = plan.joints(np.asarray(t))
            assert fl.status(t, q[3:6], dq[3:6]) == fast.STATUS_OK
            rows.append(fl.buf[: fast.BUF_OUT].copy())
        rows = np.array(rows)
        nS = len(fl.law.S.joints)
        a = _law_columns(None, rows, len(ts), nS)
        b = _law_columns(list(_LazyOutputs(fl, rows)), None, len(ts), nS)
        assert a.keys() == b.keys()
        for k in a:
            np.testing.assert_array_equal(a[k], b[k])
        assert a["in_window"].any() == (not spec)  # the paper's window is crossed
