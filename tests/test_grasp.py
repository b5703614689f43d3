"""The frictional grasp ([grasp] model = "friction"): its formulas against independent
numerics, MuJoCo's slip onset against the closed-form capacity, the creep of a static hold,
and the strong grasp against the weld (docs/grasp.md)."""

from __future__ import annotations

import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from controller.checks import checks_passed, evaluate_checks
from controller.errors import ScenarioError
from controller.grasp import (
    force_capacity,
    grasp_F0_bound,
    moment_capacity,
    pad_slip,
    used_fraction,
)
from controller.params import ChecksParams, GraspParams, SimParams, SystemParams
from controller.scenario import load_scenario
from experiments.sim import gripper
from experiments.sim.model import build_model, start_state, to_xml
from experiments.studies.grasp_study import (
    pull_onset,
    spin_drift,
    static_creep,
    static_scenario,
)

FRICTION = 'grasp.model="friction"'


def _socp(fx, fy, m, normal, mu, a):
    """The used fraction by numbers: min over the x split of the larger pad force over c."""
    c = 0.5 * mu * normal
    yp, ym = 0.5 * (fy + m / a), 0.5 * (fy - m / a)

    def worst(x):
        return max(math.hypot(x, yp), math.hypot(fx - x, ym)) / c

    lo, hi = -abs(fx) - 1.0, abs(fx) + 1.0
    return minimize_scalar(worst, bounds=(lo, hi), method="bounded",
                           options={"xatol": 1e-12}).fun  # fmt: skip


def test_used_fraction_matches_a_numerical_solve():
    rng = np.random.default_rng(7)
    for _ in range(200):
        fx, fy = rng.normal(0.0, 30.0, 2)
        m = rng.normal(0.0, 2.0)
        normal, mu, a = rng.uniform(20, 200), rng.uniform(0.3, 1.5), rng.uniform(0.01, 0.08)
        assert used_fraction(fx, fy, m, normal, mu, a) == pytest.approx(
            _socp(fx, fy, m, normal, mu, a), rel=1e-7)


def test_capacities_are_the_pure_loads_limits():
    F_g, mu, s = 37.0, 0.8, 0.06
    N, a = 2 * F_g, s / 2
    assert force_capacity(F_g, mu) == pytest.approx(2 * mu * F_g, rel=1e-15)
    assert moment_capacity(F_g, mu, s) == pytest.approx(mu * F_g * s, rel=1e-15)
    # a pure force at the capacity in any direction, a pure moment at its capacity: u = 1
    for ang in np.linspace(0, 2 * np.pi, 7):
        F = force_capacity(F_g, mu)
        assert used_fraction(F * np.cos(ang), F * np.sin(ang), 0.0, N, mu, a) == \
            pytest.approx(1.0, rel=1e-12)
    assert used_fraction(0.0, 0.0, -moment_capacity(F_g, mu, s), N, mu, a) == \
        pytest.approx(1.0, rel=1e-12)


def test_pad_slip_of_a_rigid_motion_is_zero_and_of_a_shift_is_the_shift():
    # both frames moved together (rotation 0.3 rad about the origin): no slip
    g0, p0 = (0.1, 0.05, 0.2), (0.0, 0.0, 0.2)
    c, s_ = math.cos(0.3), math.sin(0.3)

    def turn(x, y):
        return c * x - s_ * y, s_ * x + c * y

    g1 = (*turn(*g0[:2]), g0[2] + 0.3)
    p1 = (*turn(*p0[:2]), p0[2] + 0.3)
    assert pad_slip(*g0, *p0, *g1, *p1, 0.04) == pytest.approx(0.0, abs=1e-15)
    # the gripper shifted 2 mm along the object: both pads slip 2 mm
    g2 = (g0[0] + 0.002 * math.cos(0.2), g0[1] + 0.002 * math.sin(0.2), g0[2])
    assert pad_slip(*g0, *p0, *g2, *p0, 0.04) == pytest.approx(0.002, rel=1e-9)


def test_grasp_rule_for_F0_and_its_errors():
    sys_ = SystemParams()
    g = GraspParams(model="friction", grip_force_N=30.0, friction=1.0, safety_factor=2.0)
    W = sys_.m3 / 3 * sys_.g / 2
    assert grasp_F0_bound(sys_, g) == pytest.approx(math.sqrt(60.0**2 - W**2) / 2.0, rel=1e-12)
    sc = load_scenario(overrides=[FRICTION, "grasp.grip_force_N=30", 'control.F0_max="grasp"'])
    assert sc.control.F0_max == pytest.approx(math.sqrt(3600 - W**2) / 2.0, rel=1e-12)
    with pytest.raises(ScenarioError, match='needs \\[grasp\\] model = "friction"'):
        load_scenario(overrides=['control.F0_max="grasp"'])
    with pytest.raises(ScenarioError, match="does not carry the object's weight"):
        load_scenario(overrides=[FRICTION, "grasp.grip_force_N=0.1", "grasp.friction=0.1",
                                 'control.F0_max="grasp"'])  # fmt: skip
    with pytest.raises(ScenarioError, match=r"pad_separation_m = 0.3 must lie in \(0, b3 = 0.2\)"):
        load_scenario(overrides=[FRICTION, "grasp.pad_separation_m=0.3"])
    with pytest.raises(ScenarioError, match="must be one of weld, friction"):
        load_scenario(overrides=['grasp.model="glue"'])


def test_friction_model_defaults_and_the_weld_model_is_unchanged():
    sc = load_scenario(overrides=[FRICTION])
    assert sc.sim.timestep == 0.0001 and sc.sim.integrator == "RK4"
    # a [sim] key the scenario sets is kept
    assert load_scenario(overrides=[FRICTION, "sim.timestep=0.0002",
                                    "grasp.pad_solref=[0.0004, 1]"]).sim.timestep == 0.0002
    weld = to_xml(load_scenario())
    assert "finger" not in weld and 'contact="disable"' in weld
    fr = to_xml(sc)
    assert "<weld" not in fr and 'contact="disable"' not in fr and fr.count("_pad_") == 8


def test_a_scenario_built_in_python_keeps_its_sim_and_is_told_so():
    """The friction model's [sim] comes from load_scenario; a Scenario built in Python with
    the weld model's 0.25 ms cannot take the pads' 0.2 ms timeconst: one clear error."""
    from controller.params import Scenario

    with pytest.raises(ScenarioError, match="below 2 timesteps"):
        to_xml(Scenario(grasp=GraspParams(model="friction")))
    sc = Scenario(sim=SimParams(timestep=0.0001, solref=(0.0002, 1.0)),
                  grasp=GraspParams(model="friction"))  # fmt: skip
    assert to_xml(sc) == to_xml(load_scenario(overrides=[FRICTION]))


def test_hand_with_fingers_keeps_the_model_mass_centre_and_inertia():
    sc = load_scenario(overrides=[FRICTION, "grasp.finger_mass_kg=0.02"])
    model = build_model(sc)
    s = sc.plant_system
    for side in ("L", "R"):
        ids = [model.body(f"{side}_link3").id] + [model.body(f"{side}_finger_{f}").id
                                                  for f in gripper.FINGERS]  # fmt: skip
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        m = model.body_mass[ids]
        assert m.sum() == pytest.approx(s.m3 / 3, rel=1e-12)
        # centre and Izz about P in the hand frame (x along link 3): MuJoCo's own numbers
        frame = model.body(f"{side}_link3").id
        R = data.xmat[frame].reshape(3, 3)
        xs = np.array([(R.T @ (data.xipos[i] - data.xpos[frame]))[:2] for i in ids])
        centre = (m[:, None] * xs).sum(axis=0) / m.sum()
        assert centre == pytest.approx([s.b3, 0.0], abs=1e-12)
        izz = sum(model.body_inertia[i][2] + m[k] * np.sum((xs[k] - [s.b3, 0]) ** 2)
                  for k, i in enumerate(ids))  # fmt: skip
        assert izz == pytest.approx(s.inertia3 / 3, rel=1e-9)


def test_static_hold_carries_the_weight_and_creeps_below_its_bound():
    sc = load_scenario(overrides=[FRICTION, "trajectory.velocity=[0, 0, 0]",
                                  'control.method="none"', "trajectory.duration=2"])  # fmt: skip
    model = build_model(sc)
    data = mujoco.MjData(model)
    start_state(model, data, sc)
    mon = gripper.GraspMonitor(model, sc, 1)
    mon.start(data)
    mon.judge(0.0, data)
    # Newton on the object (MuJoCo's own acceleration of it, motors off in this forward):
    # the grippers' forces (world) are m_o (a + g ŷ), m_o = m3/3
    total = np.zeros(2)
    for j, side in enumerate(("L", "R")):
        x = data.sensor(f"G_{side}_xaxis").data
        c, s_ = x[0], x[1]
        fx, fy = mon.cur[j, gripper.C_FX], mon.cur[j, gripper.C_FY]
        total += [c * fx - s_ * fy, s_ * fx + c * fy]
        assert mon.cur[j, gripper.C_N] == pytest.approx(4 * 0.5 * sc.grasp.grip_force_N,
                                                        rel=1e-6)  # fmt: skip
    acc = [data.joint(n).qacc[0] for n in ("obj_x", "obj_y")]
    m_o, g = sc.plant_system.m3 / 3, sc.plant_system.g
    assert total == pytest.approx([m_o * acc[0], m_o * (acc[1] + g)], rel=1e-6, abs=1e-9)
    # creep: a 10 s run must stay below 1 % of the slip tolerance (10 µm): < 1 µm/s
    creep, _ = static_creep(static_scenario(sc.grasp, sc.sim, 2.0))
    assert 0.0 <= creep < 1.0


@pytest.mark.parametrize("kind", ["force", "moment"])
@pytest.mark.parametrize("overrides", [[], ["grasp.grip_force_N=30", "grasp.friction=0.6",
                                            "grasp.pad_separation_m=0.05"]])
def test_slip_onset_of_a_rising_internal_load_is_the_capacity(kind, overrides):
    sc = load_scenario(overrides=[FRICTION, *overrides])
    onset, cap = pull_onset(sc, kind)
    g = sc.grasp
    expected = (2 * g.friction * g.grip_force_N if kind == "force"
                else g.friction * g.grip_force_N * g.pad_separation_m)  # fmt: skip
    assert cap == pytest.approx(expected, rel=1e-12)
    assert onset == pytest.approx(cap, rel=0.02)


@pytest.mark.parametrize("omega, timeconst", [(0.5, 0.0002), (2.0, 0.0002), (1.0, 0.001)])
def test_a_turning_grasp_drifts_as_the_missing_jdot_qdot_predicts(omega, timeconst):
    """MuJoCo's friction holds J q̇ = 0 at the acceleration level without J̇q̇: a grasp turning
    as one rigid body slides at ω² ℓ d t_c / 2 (docs/grasp.md), whatever impratio."""
    sc = load_scenario(overrides=[FRICTION, f"grasp.pad_solref=[{timeconst}, 1]",
                                  "grasp.impratio=10"])  # fmt: skip
    measured, predicted = spin_drift(sc, omega, 1.0)
    assert predicted == pytest.approx(omega**2 * 0.2 * 0.9999 * timeconst / 2, rel=1e-12)
    assert measured == pytest.approx(predicted, rel=0.01)


def test_slip_measure_equals_the_kinematics_of_the_recorded_state():
    from experiments.sim.simulate import run_mujoco

    sc = load_scenario(overrides=[FRICTION, "trajectory.duration=1", "grasp.grip_force_N=20"])
    r = run_mujoco(sc, record_dt=0.01)
    s, q = sc.plant_system, r.q
    d, a = gripper.gripper_centre(sc), 0.5 * sc.grasp.pad_separation_m
    for side, base, i in (("L", 0.0, 0), ("R", s.a0, 3)):
        t1, t12, t123 = q[:, i], q[:, i] + q[:, i + 1], q[:, i:i + 3].sum(axis=1)
        gx = base + s.a1 * np.cos(t1) + s.a2 * np.cos(t12) + d * np.cos(t123)
        gy = s.a1 * np.sin(t1) + s.a2 * np.sin(t12) + d * np.sin(t123)
        ref = [pad_slip(gx[0], gy[0], t123[0], *q[0, 6:9], gx[k], gy[k], t123[k], *q[k, 6:9], a)
               for k in range(len(q))]  # fmt: skip
        np.testing.assert_allclose(r.extra[f"grasp_slip_{side}_m"], ref, rtol=0, atol=1e-12)


def test_strong_grasp_gives_the_weld_run():
    """At 2000 N the grasp holds with margin 0.98; what remains is MuJoCo's velocity-level
    drift (0.8 mm in the passage, docs/grasp.md), which moves the path by ~1 %: 2 %. The
    motion's first 3.6 s: the passage, where every peak of the 10 s run falls (measured: the
    same peaks, margin and ratios to the last digit, 2026-12-25)."""
    from experiments.sim.simulate import run_mujoco

    short = "trajectory.duration=3.6"
    weld = run_mujoco(load_scenario(overrides=["sim.timestep=0.0001", "sim.solref=[0.0002, 1]",
                                               short])).summary()  # fmt: skip
    fr = run_mujoco(load_scenario(overrides=[FRICTION, "grasp.grip_force_N=2000",
                                             short])).summary()  # fmt: skip
    assert fr["completed"] and fr["min_grasp_margin"] > 0.9 and not fr["slipped"]
    for j, v in weld["max_abs_torque_Nm"].items():
        assert fr["max_abs_torque_Nm"][j] == pytest.approx(v, rel=0.02)
    assert fr["max_abs_F0_N"] == pytest.approx(weld["max_abs_F0_N"], rel=1e-6)
    assert fr["max_path_deviation_m"] == pytest.approx(weld["max_path_deviation_m"], rel=0.02)


def test_weak_grasp_slips_then_drops_and_the_checks_see_it():
    from experiments.sim.simulate import run_mujoco

    # the paper's method at F0* = 50 N on a grasp of 60 N capacity: the passage's other loads
    # (the moment at G, the weight share, the feedback) take the rest, and it slips
    ov = [FRICTION, "grasp.grip_force_N=30", "trajectory.duration=3.3",
          "checks.max_slip_m=0.001", "checks.min_grasp_margin=0.1"]
    sc = load_scenario(overrides=ov)
    r = run_mujoco(sc, record_dt=0.01)
    s = r.summary()
    assert s["slipped"] and s["max_slip_m"] > 0.005 and s["min_grasp_margin"] < 0.0
    assert 2.9 < s["slip_onset_s"] < 3.2 and s["slip_gripper"] in ("L", "R")
    checks = evaluate_checks(sc.checks, s, mujoco=True)
    assert {c["name"]: c["passed"] for c in checks}["max_slip_m"] is False
    assert {c["name"]: c["passed"] for c in checks}["min_grasp_margin"] is False
    assert not checks_passed(checks)
    # beyond drop_slip_m the object counts as dropped: the run ends there, with the error
    r = run_mujoco(load_scenario(overrides=[*ov, "grasp.drop_slip_m=0.003"]), record_dt=0.01)
    s = r.summary()
    assert not r.completed and s["dropped"] and "gripper dropped the object" in r.error
    assert s["drop_s"] > s["slip_onset_s"] and r.t[-1] == pytest.approx(s["drop_s"], abs=0.011)
    # a weld run has no grasp: the grasp checks do not apply
    assert evaluate_checks(ChecksParams(max_slip_m=1e-3), {"completed": True},
                           mujoco=False)[0]["passed"] is None  # fmt: skip


def test_a_contract_controller_runs_with_the_friction_grasp():
    from experiments.sim.dispatch import run_scenario

    sc = load_scenario(overrides=[FRICTION, 'control.method="pd"', "trajectory.duration=1"])
    r = run_scenario(sc)
    s = r.summary()
    assert r.completed and s["grasp_model"] == "friction" and not s["slipped"]
    assert 0.0 < s["min_grasp_margin"] < 1.0 and s["max_weld_violation_m"] is None
    assert np.all(np.isfinite(r.extra["grasp_margin_L"]))


def test_rig_has_no_gravity_by_default():
    sc = load_scenario(overrides=[FRICTION])
    m = mujoco.MjModel.from_xml_string(gripper.rig_xml(sc))
    assert np.all(m.opt.gravity == 0.0)
    assert replace(sc.sim, timestep=1.0).timestep == 1.0 and isinstance(sc.sim, SimParams)


def test_tables_recording_and_run_line_carry_the_grasp(tmp_path):
    """compare, sweep and robustness rows, the run's line and the recording show the grasp
    (values read back equal the run's columns)."""
    from rerun.chunk import RrdReader

    from experiments.commands import compare, robustness, sweep
    from experiments.output.record import RECORDING_NAME, grasp_line, write_recording
    from experiments.sim.simulate import run_mujoco

    r = run_mujoco(load_scenario(overrides=[FRICTION, "trajectory.duration=0.2"]))
    s = r.summary()
    row = compare.table_row("paper", r)
    assert row["max_slip_m"] == s["max_slip_m"] and row["dropped"] is False
    assert "slip mm" in compare.format_table([row]) and "margin" in compare.format_table([row])
    assert "slip mm" not in compare.format_table([compare.table_row(
        "paper", run_mujoco(load_scenario(overrides=["trajectory.duration=0.05"])))])
    srow = {**{k: None for k in sweep.ROW_COLUMNS}, "name": "a", "completed": True,
            "max_slip_m": 0.002, "min_grasp_margin": 0.5, "slip_onset_s": 1.0,
            "dropped": False}  # fmt: skip
    table = sweep.format_table([srow])
    assert table.count("max_slip_m") == 0 and "slip mm" in table and "2.000" in table
    rows = [{"method": "paper", "level": 0.1, "completed": True, "max_abs_torque_Nm": 1.0,
             "max_path_deviation_m": 0.1, "energy_J": 1.0, "max_slip_m": x,
             "slipped": x > 1e-3} for x in (1e-4, 5e-3, 2e-4, 3e-4)]  # fmt: skip
    summ = robustness.summarise(rows, [])
    assert summ[0]["held_rate"] == pytest.approx(0.75, abs=1e-15)
    assert "held" in robustness.format_table(summ, [])
    assert grasp_line(s).startswith("grasp held: max slip")
    p = write_recording(r, tmp_path / RECORDING_NAME, {"grip_force_N": 50.0})
    chunks = RrdReader(p).stream().to_chunks()
    entities = {c.entity_path for c in chunks if not c.is_static}
    assert {"/grasp/slip/L", "/grasp/slip/R", "/grasp/margin/L", "/grasp/force/R"} <= entities


def test_the_grasp_docs_study_files_resolve():
    """docs/grasp.md's study files (examples/grasp/) resolve to the studies it describes: the
    F0* sweep on two 30 N grippers (6 widths) and the 50 runs of the robustness study (5
    methods x the model and 4 drawn plants x 2 grip forces, friction, 1 kHz)."""
    from pathlib import Path

    from experiments.commands.robustness import load_robustness
    from experiments.commands.sweep_spec import load_sweep

    here = Path(__file__).resolve().parents[1] / "examples" / "grasp"
    sw = load_sweep(here / "f0sweep.toml")
    assert [r.scenario.control.F0_max for r in sw.runs] == [10, 15, 20, 30, 40, 50]
    assert {(r.scenario.grasp.model, r.scenario.grasp.grip_force_N) for r in sw.runs} == {
        ("friction", 30.0)}
    st = load_robustness(here / "robust.toml")
    assert len(st.runs) == 50 and not [r.error for r in st.runs if r.error]
    assert {r.scenario.grasp.grip_force_N for r in st.runs} == {30.0, 100.0}
    assert {(r.scenario.grasp.model, r.scenario.control.rate_hz) for r in st.runs} == {
        ("friction", 1000.0)}


def test_a_motion_that_ends_in_the_neighbourhood_keeps_its_last_step_in_it():
    """The paper motion cut at 3.0 s ends inside its neighbourhood [2.842, 3.0] s. At 0.1 ms
    the simulated clock (a sum of 30,000 steps) ends 1.9e-12 s past 3.0: a window closed at T
    exactly left the final state outside it, and its unbounded F0 (373 N, 57 N m, a margin of
    -0.018 on a grasp that held) was the run's peak (a stranger's report). The window now
    closes controller.law.END_MARGIN_S past the plan's end."""
    from controller.law import END_MARGIN_S
    from experiments.sim.simulate import run_mujoco

    sc = load_scenario(overrides=[FRICTION, "trajectory.duration=3.0"])
    r = run_mujoco(sc)
    (w0, w1), = r.windows
    assert w1 == pytest.approx(3.0 + END_MARGIN_S, abs=1e-12) and r.t[-1] > 3.0  # (its clock)
    assert r.completed and bool(r.in_window[-1])
    s = r.summary()
    assert s["max_abs_F0_N"] <= 50.0 * (1 + 1e-9)  # bounded at every law call
    assert max(s["max_abs_torque_Nm"].values()) < 15.0 and s["min_grasp_margin"] > 0.3
