"""The MuJoCo model: loading, generator = checked-in file, paper conventions, inertia, welds, λ."""

from __future__ import annotations

import dataclasses
import re

import mujoco
import numpy as np
import pytest

from controller.actuation import ActuationSet, solve_torques
from controller.dynamics import bias, constraint_jacobian, mass_matrix
from controller.errors import ScenarioError
from controller.kinematics import joint_positions
from controller.params import JOINTS, ControlParams, Scenario, SystemParams
from experiments.sim.model import (
    MEASURED_SIM,
    PAPER_MODEL_PATH,
    POINT_MASS_INERTIA,
    QPOS_NAMES,
    SCENE_PATH,
    build_model,
    build_spec,
    home_state,
    set_state,
    to_xml,
    weld_violation,
)
from experiments.sim.wrench import wrist_lambda, wrist_lambda_cfrc
from experiments.studies.weld_study import Setting, run_case

SYS = SystemParams()
WELDED = ("L_link3", "R_link3", "object")


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(PAPER_MODEL_PATH))


def _home(model: mujoco.MjModel) -> mujoco.MjData:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    return data


@pytest.mark.parametrize("path", [PAPER_MODEL_PATH, SCENE_PATH], ids=["model", "scene"])
def test_loads_and_steps_without_warnings(path):
    m = mujoco.MjModel.from_xml_path(str(path))
    d = _home(m)
    assert [m.joint(i).name for i in range(m.njnt)] == list(QPOS_NAMES)
    assert (m.nq, m.nv, m.neq, m.nu) == (9, 9, 2, 3)
    for _ in range(500):
        mujoco.mj_step(m, d)
    np.testing.assert_array_equal(d.warning.number, 0, err_msg=f"warnings in {path.name}")
    assert d.ncon == 0  # contacts are disabled


# numpy's vectorised arctan2, sin and cos (SVML on AVX-512 CPUs, its own loops elsewhere) differ
# by up to a few units in the last place between CPUs, so the keyframe that the generator solves
# by inverse kinematics can differ from the checked-in one by that much on another machine
# (measured: 2 ulp on an AVX-512 EPYC). Numbers are compared within MAX_ULP, the rest exactly.
MAX_ULP = 4
_NUMBER = re.compile(r"-?\d+\.?\d*(?:[eE][-+]?\d+)?")


def test_checked_in_model_equals_generator(model):
    checked_in, generated = PAPER_MODEL_PATH.read_text(), to_xml(Scenario())
    stale = "mjcf/two_arm_3r.xml is stale: run python -m experiments.sim.model"
    assert _NUMBER.sub("#", checked_in) == _NUMBER.sub("#", generated), stale
    np.testing.assert_array_max_ulp(
        np.array(_NUMBER.findall(checked_in), dtype=float),
        np.array(_NUMBER.findall(generated), dtype=float),
        maxulp=MAX_ULP,
    )
    fresh = build_model(Scenario())
    for field in ("body_mass", "body_inertia", "body_ipos", "body_pos", "site_pos", "site_quat",
                  "key_qpos", "key_qvel", "eq_solref", "eq_solimp", "eq_data", "opt.gravity",
                  "opt.timestep", "opt.tolerance"):  # fmt: skip
        a, b = fresh, model
        for part in field.split("."):
            a, b = getattr(a, part), getattr(b, part)
        np.testing.assert_allclose(a, b, rtol=MAX_ULP * np.finfo(float).eps, atol=0,
                                   err_msg=field)  # within MAX_ULP, naming the field; fmt: skip


def test_options_match_sim_params(model):
    sim = Scenario().sim
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert model.opt.timestep == sim.timestep
    np.testing.assert_array_equal(model.eq_solref, [sim.solref] * 2)
    np.testing.assert_array_equal(model.eq_solimp[:, :3], [sim.solimp] * 2)
    np.testing.assert_allclose(model.opt.gravity, [0.0, -SYS.g, 0.0], rtol=0, atol=0)
    assert model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert sim.solref[0] >= 2 * sim.timestep  # refsafe would silently raise it otherwise
    assert np.all(model.geom_contype == 0) and np.all(model.geom_conaffinity == 0)


def test_keyframe_satisfies_welds_and_kinematics(model):
    d = _home(model)
    q, qd = home_state()
    np.testing.assert_array_max_ulp(d.qpos, q, maxulp=MAX_ULP)  # the file's, solved here again
    np.testing.assert_array_max_ulp(d.qvel, qd, maxulp=MAX_ULP)
    pos, rot = weld_violation(model, d)
    assert pos < 1e-10 and rot < 1e-10, (pos, rot)
    np.testing.assert_allclose(d.efc_pos, 0.0, atol=1e-10)
    jp = joint_positions(SYS, q)
    for site, key in (("B", "L3"), ("D", "R3"), ("L_elbow", "L2"), ("R_elbow", "R2"), ("P", "P")):
        np.testing.assert_allclose(d.site(site).xpos[:2], jp[key], atol=1e-12, err_msg=site)
    # link3L has the object's orientation, link3R is turned by π (θ123R = θb + π)
    tb = q[8]
    for body, angle in (("L_link3", tb), ("R_link3", tb + np.pi), ("object", tb)):
        R = d.body(body).xmat.reshape(3, 3)
        np.testing.assert_allclose(R[:2, 0], [np.cos(angle), np.sin(angle)], atol=1e-12)
        np.testing.assert_allclose(R[:, 2], [0, 0, 1], atol=1e-12)
    for k in (0, 3):  # θ123j - θj = 0 modulo 2π
        err = q[k : k + 3].sum() - tb - (np.pi if k else 0.0)
        np.testing.assert_allclose(np.sin(err), 0.0, atol=1e-12)
        np.testing.assert_allclose(np.cos(err), 1.0, atol=1e-12)


def test_weld_violation_detects_offsets(model):
    d = _home(model)
    q, _ = home_state()
    for idx, expect in ((6, (1e-4, 0.0)), (8, (0.0, 1e-4))):  # θb turns the object about P
        dq = np.zeros(9)
        dq[idx] = 1e-4
        set_state(model, d, q + dq)
        pos, rot = weld_violation(model, d)
        np.testing.assert_allclose([pos, rot], expect, rtol=1e-6, atol=1e-12)


def test_inertia_of_the_welded_group(model):
    d = _home(model)
    ids = [model.body(b).id for b in WELDED]
    mass = model.body_mass[ids]
    np.testing.assert_allclose(
        model.body_subtreemass[0], 2 * (SYS.m1 + SYS.m2) + SYS.m3, rtol=1e-14
    )
    np.testing.assert_allclose(mass.sum(), SYS.m3, rtol=1e-14)
    com = (mass[:, None] * d.xipos[ids]).sum(0) / mass.sum()
    np.testing.assert_allclose(com, d.site("P").xpos, atol=1e-14)
    izz = 0.0
    for i, b in enumerate(ids):  # world inertia of each body about P: R I Rᵀ + m (|r|² 1 - r rᵀ)
        R = d.ximat[b].reshape(3, 3)
        r = d.xipos[b] - d.site("P").xpos
        Iw = R @ np.diag(model.body_inertia[b]) @ R.T + mass[i] * (
            r @ r * np.eye(3) - np.outer(r, r)
        )
        izz += Iw[2, 2]
        assert model.body_inertia[b].min() > 1e-4, "realistic (not tiny) inertia on welded bodies"
    np.testing.assert_allclose(izz, SYS.inertia3, rtol=1e-12)
    for side in "LR":
        for link, m_, b_ in ((1, SYS.m1, SYS.b1), (2, SYS.m2, SYS.b2)):
            bid = model.body(f"{side}_link{link}").id
            np.testing.assert_allclose(model.body_mass[bid], m_, rtol=0)
            np.testing.assert_allclose(model.body_ipos[bid], [b_, 0, 0], atol=0)
            np.testing.assert_allclose(model.body_inertia[bid], POINT_MASS_INERTIA, rtol=0)


def _closed_form_2link(th2: float) -> np.ndarray:
    s = SYS
    I1 = s.m1 * s.b1**2 + s.m2 * (s.a1**2 + 2 * s.a1 * s.b2 * np.cos(th2) + s.b2**2)
    I12 = s.m2 * s.b2 * (s.a1 * np.cos(th2) + s.b2)
    return np.array([[I1, I12], [I12, s.m2 * s.b2**2]])


def test_mass_matrix_rows_of_links_1_2():
    # Make the object side (link 3 + object) negligible so the arm rows are links 1-2 only.
    spec = build_spec()
    for b in WELDED:
        spec.body(b).mass, spec.body(b).inertia = 1e-12, [1e-12] * 3
    m = spec.compile()
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    for _ in range(5):
        d.qpos[:] = rng.uniform(-np.pi, np.pi, 9)
        mujoco.mj_forward(m, d)
        M = np.zeros((9, 9))
        mujoco.mj_fullM(m, d, M)
        for k in (0, 3):
            # the 1e-12 kg m² point-mass inertias and 1e-12 kg object side: ~2e-12 kg m²,
            # 5e-10 of the smallest paper term m2 b2² = 4e-3 kg m²
            np.testing.assert_allclose(M[k : k + 2, k : k + 2], _closed_form_2link(d.qpos[k + 1]),
                                       rtol=1e-10, atol=1e-11)  # fmt: skip


def test_constrained_dynamics_match_the_analytic_model(model):
    """On the constraint manifold MuJoCo's M and gravity equal the analytic ones (N spans
    the admissible velocities, null(Φ_q)): Nᵀ M N and Nᵀ h agree."""
    d = _home(model)
    q = d.qpos.copy()
    _, _, vt = np.linalg.svd(constraint_jacobian(SYS, q))
    N = vt[6:].T
    M = np.zeros((9, 9))
    mujoco.mj_fullM(model, d, M)
    np.testing.assert_allclose(N.T @ M @ N, N.T @ mass_matrix(SYS, q) @ N, rtol=1e-9, atol=1e-12)
    d.qvel[:] = 0
    mujoco.mj_forward(model, d)
    np.testing.assert_allclose(
        N.T @ d.qfrc_bias, N.T @ bias(SYS, q, np.zeros(9)), rtol=1e-9, atol=1e-12
    )


@pytest.mark.parametrize("actuated", [("L1", "L2", "R1"), ("L3", "R2", "R3"),
                                      ("L1", "L2", "L3", "R1"), JOINTS])  # fmt: skip
def test_actuators_only_on_actuated_joints(actuated):
    m = build_model(Scenario(control=ControlParams(actuated=actuated)))
    assert [m.actuator(i).name for i in range(m.nu)] == [j for j in JOINTS if j in actuated]
    for i in range(m.nu):
        assert m.joint(m.actuator_trnid[i, 0]).name == m.actuator(i).name
    np.testing.assert_array_equal(m.actuator_gear[:, 0], 1.0)
    np.testing.assert_array_equal(m.actuator_ctrllimited, 0)
    d = mujoco.MjData(m)
    d.ctrl[:] = np.arange(1.0, m.nu + 1)
    mujoco.mj_forward(m, d)
    expect = np.zeros(9)
    expect[[JOINTS.index(j) for j in actuated if j in JOINTS]] = np.arange(1.0, m.nu + 1)
    np.testing.assert_allclose(d.qfrc_actuator, expect, atol=0)  # ctrl = torque, N m


@pytest.mark.parametrize(("actuated", "match"), [(("L1", "X9", "R1"), "actuated joints"),
                                                 (("L1", "L1", "R1"), "each once")])  # fmt: skip
def test_bad_actuation_sets_raise(actuated, match):
    with pytest.raises(ScenarioError, match=match):
        to_xml(Scenario(control=ControlParams(actuated=actuated)))


def test_unknown_integrator_raises():
    sc = Scenario()
    sc = dataclasses.replace(sc, sim=dataclasses.replace(sc.sim, integrator="leapfrog"))
    with pytest.raises(ScenarioError, match="unknown integrator 'leapfrog'"):
        to_xml(sc)


def test_default_sim_params_are_the_measured_choice():
    assert Scenario().sim == MEASURED_SIM, (
        "controller.params.SimParams defaults differ from experiments.sim.model.MEASURED_SIM, the "
        "settings measured in mjcf/README.md; update one of them "
        "(then python -m experiments.sim.model)"
    )


def test_passive_fall_keeps_the_welds():
    """Released from the keyframe with zero torques (joint rates reach 75 rad/s in 1 s)."""
    model = build_model(Scenario(sim=MEASURED_SIM))
    d = _home(model)
    worst = np.zeros(2)
    for _ in range(int(round(1.0 / model.opt.timestep))):
        mujoco.mj_step(model, d)
        worst = np.maximum(worst, weld_violation(model, d))
    assert np.all(worst < 1e-6), worst  # measured 1.8e-7 m, 3.9e-7 rad (mjcf/README.md)
    assert np.abs(d.qvel).max() > 1.0  # it really moved


def test_wrist_lambda_static_equals_analytic(model):
    """Hold the analytic static torques from rest; once the soft welds have settled (10 ms)
    the sensed λ equals the analytic static λ at the current q."""
    sc = Scenario()
    S = ActuationSet(sc.control.actuated)
    d = _home(model)
    q, _ = home_state(sc)
    set_state(model, d, q)
    tau, _ = solve_torques(SYS, S, q, np.zeros(9), np.zeros(9))
    d.ctrl[:] = tau
    for _ in range(20):
        mujoco.mj_step(model, d)
    mujoco.mj_forward(model, d)
    _, lam = solve_torques(SYS, S, d.qpos, np.zeros(9), np.zeros(9))
    sensed = wrist_lambda(model, d)
    # measured 1e-7 relative (at the first instant, before the welds settle: 7e-4)
    np.testing.assert_allclose(sensed, lam, rtol=0, atol=1e-5 * np.abs(lam).max())
    np.testing.assert_allclose(wrist_lambda_cfrc(model, d), sensed, rtol=0, atol=1e-12)


@pytest.mark.parametrize("actuated", [("L1", "L2", "R1"), ("L2", "L3", "R1", "R3")])
def test_wrist_lambda_dynamic_two_paths(actuated):
    """Moving state with arbitrary torques. (1) Each arm's own rows of M q̈ + h = τ + Φ_qᵀ λ,
    with MuJoCo's q̈, give that arm's λ exactly (sign and frame check, independent of the
    soft welds); (2) the full analytic solve with MuJoCo's q̈ gives back the applied torques
    and λ (up to the welds' softness, ~1e-4)."""
    sc = Scenario(control=ControlParams(actuated=actuated, method="none"))
    m = build_model(sc)
    d = mujoco.MjData(m)
    q, qd = home_state(sc)
    set_state(m, d, q, 3 * qd)
    d.ctrl[:] = np.linspace(-2.0, 2.0, m.nu)
    mujoco.mj_forward(m, d)
    sensed = wrist_lambda(m, d)
    tau = np.zeros(9)
    tau[[JOINTS.index(j) for j in actuated]] = d.ctrl
    lhs = mass_matrix(SYS, d.qpos) @ d.qacc + bias(SYS, d.qpos, d.qvel) - tau
    J = constraint_jacobian(SYS, d.qpos)
    for r, k in ((0, 0), (3, 3)):  # arm rows k..k+2 involve only that arm's λ (r..r+2)
        lam_arm = np.linalg.solve(J[r : r + 3, k : k + 3].T, lhs[k : k + 3])
        np.testing.assert_allclose(sensed[r : r + 3], lam_arm, rtol=0, atol=1e-8)
    if len(actuated) > 3:
        return  # redundant: the analytic minimum-norm τ is not the applied one
    tau_an, lam_an = solve_torques(SYS, ActuationSet(actuated), d.qpos, d.qvel, d.qacc)
    np.testing.assert_allclose(tau_an, d.ctrl, rtol=0, atol=2e-4 * np.abs(d.ctrl).max())
    np.testing.assert_allclose(lam_an, sensed, rtol=0, atol=2e-4 * np.abs(sensed).max())
    np.testing.assert_allclose(wrist_lambda_cfrc(m, d), sensed, rtol=0, atol=1e-12)


@pytest.mark.parametrize("case", ["passive", "sine", "gravcomp", "paper"])
def test_weld_study_smoke(case):
    res = run_case(Setting(), case, duration=0.05)
    assert not res["diverged"]
    assert res["pos"] < 1e-6 and res["rot"] < 1e-6, res
    assert res["us"] > 0


def test_visual_geoms_do_not_change_the_simulation():
    """mjcf/README.md: the visuals (group 2, no contact, no mass) leave the dynamics alone:
    the model with every geom removed gives bit-identical states over 0.5 s of the paper run."""
    from controller.law import ASCLaw

    scn = Scenario()
    law = ASCLaw(scn)
    full = build_spec(scn)
    bare = build_spec(scn)
    for g in list(bare.geoms):
        bare.delete(g)
    states = []
    for spec in (full, bare):
        m = spec.compile()
        d = mujoco.MjData(m)
        q0, dq0, _ = law.plan.joints(np.asarray(0.0))
        set_state(m, d, q0, dq0)
        act = [m.actuator(j).id for j in law.S.joints]

        def cb(mm, dd, act=act):
            dd.ctrl[act] = law.evaluate(dd.time, dd.qpos[3:6], dd.qvel[3:6]).tau

        mujoco.set_mjcb_control(cb)
        try:
            for _ in range(2000):
                mujoco.mj_step(m, d)
        finally:
            mujoco.set_mjcb_control(None)
        states.append((m.ngeom, d.qpos.copy(), d.qvel.copy()))
    assert states[0][0] == 19 and states[1][0] == 0  # 2 bases + 2 x 8 on the arms + object
    np.testing.assert_array_equal(states[0][1], states[1][1])
    np.testing.assert_array_equal(states[0][2], states[1][2])
