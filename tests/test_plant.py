"""[plant]: the simulated arms apart from the law's model (issue 14.1).

References: the compiled MuJoCo model read back, the closed-form IK of the plant's own
geometry, and the run with the default plant (bit for bit).
"""

from __future__ import annotations

from dataclasses import fields, replace

import mujoco
import numpy as np
import pytest

from controller.kinematics import object_to_joints
from controller.params import JOINTS, PlantParams, Scenario, SystemParams
from controller.scenario import load_scenario, scenario_to_toml
from experiments.sim.model import QPOS_NAMES, build_model, home_state
from experiments.sim.simulate import run_mujoco

PLANT = [
    "plant.a1=0.26", "plant.b2=0.11", "plant.m1=0.55", "plant.m3=0.63", "plant.I3=0.01",
    "plant.damping=[0.01, 0.02, 0.03, 0.04, 0.05, 0.06]",
    "plant.frictionloss=[0.001, 0, 0, 0.002, 0, 0]",
    "plant.armature=[0.0001, 0.0002, 0, 0.0003, 0, 0]",
    "plant.torque_limit={L1 = 15.0, R1 = 4.0}",
]  # fmt: skip


def test_the_compiled_model_holds_the_plant_s_values():
    scn = load_scenario(None, overrides=PLANT)
    m = build_model(scn)
    p = scn.plant_system
    assert (p.a1, p.b2, p.m1, p.m3, p.I3, p.a2, p.m2) == (0.26, 0.11, 0.55, 0.63, 0.01, 0.2, 0.4)
    for side, base in (("L", 0.0), ("R", p.a0)):
        np.testing.assert_allclose(m.body(f"{side}_link1").pos, [base, 0, 0], atol=0)
        np.testing.assert_allclose(m.body(f"{side}_link2").pos, [p.a1, 0, 0], atol=0)
        np.testing.assert_allclose(m.body(f"{side}_link3").pos, [p.a2, 0, 0], atol=0)
        assert m.body(f"{side}_link1").mass[0] == p.m1
        np.testing.assert_allclose(m.body(f"{side}_link2").ipos, [p.b2, 0, 0], atol=0)
    welded = sum(m.body(b).mass[0] for b in ("L_link3", "R_link3", "object"))
    assert welded == pytest.approx(p.m3, rel=1e-15)
    izz = sum(m.body(b).inertia[2] for b in ("L_link3", "R_link3", "object"))
    assert izz == pytest.approx(p.I3, rel=1e-12)
    for i, j in enumerate(JOINTS):
        jt = m.joint(j)
        assert m.dof_damping[jt.dofadr[0]] == scn.plant.damping[i]
        assert m.dof_frictionloss[jt.dofadr[0]] == scn.plant.frictionloss[i]
        assert m.dof_armature[jt.dofadr[0]] == scn.plant.armature[i]
    for j, lim in (("L1", 15.0), ("R1", 4.0)):
        a = m.actuator(j)
        assert a.ctrllimited[0] == 1 and list(a.ctrlrange) == [-lim, lim]
    assert m.actuator("L2").ctrllimited[0] == 0


def test_absent_plant_keys_take_the_system_s_and_I3_is_derived_from_the_plant():
    scn = load_scenario("[system]\nm3 = 0.7\n[plant]\nb3 = 0.21\n")
    p = scn.plant_system
    assert p.m3 == 0.7 and p.b3 == 0.21 and p.I3 is None
    assert p.inertia3 == pytest.approx(0.7 * 0.42**2 / 12, rel=1e-15)  # the plant's a3 = 2 b3
    assert scn.system.inertia3 == pytest.approx(0.7 * 0.4**2 / 12, rel=1e-15)
    given = load_scenario("[system]\nI3 = 0.02\n[plant]\nm3 = 0.5\n").plant_system
    assert given.I3 == 0.02  # given in [system]: taken as it is
    assert load_scenario(scenario_to_toml(scn)) == scn


def test_a_plant_with_other_lengths_starts_from_its_own_configuration():
    scn = load_scenario(None, overrides=["plant.a1=0.255", "plant.a2=0.205"])
    q, dq = home_state(scn)
    tr = scn.trajectory
    ref, dref, _ = object_to_joints(scn.plant_system, tr.start, tr.velocity, None, tr.elbows)
    np.testing.assert_array_equal(q, ref)
    np.testing.assert_array_equal(dq, dref)
    model_q, _, _ = object_to_joints(scn.system, tr.start, tr.velocity, None, tr.elbows)
    assert np.abs(q[:6] - model_q[:6]).max() > 0.01  # other joints, the same object pose
    np.testing.assert_array_equal(q[6:], model_q[6:])
    m = build_model(scn)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    np.testing.assert_array_equal(d.qpos[[m.joint(n).qposadr[0] for n in QPOS_NAMES]], q)


def test_plant_equal_to_the_system_is_bit_identical_to_no_plant():
    """Issue 14.6: [plant] = [system] given key by key, rate 0, exact sensors (another
    seed): the same run, bit for bit, as the scenario without those sections."""
    base = replace(Scenario(), trajectory=replace(Scenario().trajectory, duration=3.3))
    sys_ = base.system
    # every [system] key with a [plant] twin (system.mjcf and task_site name a mechanism
    # file, not the pair's numbers: they have none)
    twins = {f.name for f in fields(PlantParams)}
    sets = [f"plant.{f.name}={getattr(sys_, f.name)!r}" for f in fields(SystemParams)
            if getattr(sys_, f.name) is not None and f.name in twins] + ["sensors.seed=7"]
    explicit = load_scenario(scenario_to_toml(base), "<base>", sets)
    assert explicit.plant != base.plant and explicit.plant_system == sys_
    a, b = run_mujoco(base), run_mujoco(explicit)
    for k in ("t", "q", "dq", "tau", "lam", "F0", "F0_raw"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
    for k in a.extra:
        np.testing.assert_array_equal(a.extra[k], b.extra[k], err_msg=k)
    sa, sb = a.summary(), b.summary()
    assert {k: v for k, v in sa.items()} == {k: v for k, v in sb.items()}


def test_a_heavier_plant_sags_more_than_the_model_plans():
    """The law keeps [system]: a 10 % heavier object makes the PD law work against an
    unmodelled weight (larger deviation before the ASC than the exact model's 0)."""
    scn = replace(Scenario(), trajectory=replace(Scenario().trajectory, duration=2.0))
    heavy = load_scenario(scenario_to_toml(scn), "<s>", ["plant.m3=0.66"])
    r0, r1 = run_mujoco(scn, record_dt=0.01), run_mujoco(heavy, record_dt=0.01)
    d0, d1 = r0.summary()["max_path_deviation_m"], r1.summary()["max_path_deviation_m"]
    assert d0 < 1e-6 < d1 < 0.01  # m: exact model tracks to the weld level, the heavy plant mm
