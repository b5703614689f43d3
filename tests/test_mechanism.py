"""The numerical route for a mechanism from an MJCF file (experiments/mechanism/,
docs/mechanisms.md): the paper's pair against its analytic route, the five-bar against its
closed-form singularity, and one error line for each part a file lacks."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy.optimize import brentq

from controller.actuation import ActuationSet
from controller.errors import KinematicsError, ScenarioError
from controller.params import Scenario
from controller.planner import planned_asc_times
from experiments.mechanism.model import load_mechanism
from experiments.mechanism.route import Plan, crossings, solve_ik

MJCF = Path(__file__).resolve().parents[1] / "mjcf"


def test_paper_pair_through_the_numerical_route_has_the_analytic_asc_times():
    mech = load_mechanism(MJCF / "two_arm_3r.xml", task_site="P")
    assert mech.actuated == ("L1", "L2", "R1") and mech.n_task == 3
    for start in ((0.1582, 0.0498, 0.0), (0.12, 0.06, 0.1)):  # the paper's and another pose
        sc = Scenario()
        tr = sc.trajectory
        from dataclasses import replace

        sc = replace(sc, trajectory=replace(tr, start=start))
        ref = planned_asc_times(sc, (ActuationSet(("L1", "L2", "R1")),))["L1-L2-R1"]
        num = crossings(mech, Plan(start, tr.velocity, tr.duration), dt=0.01)
        assert len(num) == len(ref)
        np.testing.assert_allclose(num, ref, rtol=0, atol=1e-9)


def _roots(g, duration: float) -> list[float]:
    """The sign changes of a closed-form singularity function g(t) on [0, duration], each
    refined by brentq to 1e-14 s (the reference crossing times)."""
    ts = np.linspace(0.0, duration, 401)
    vals = np.array([g(t) for t in ts])
    return [brentq(g, ts[k], ts[k + 1], xtol=1e-14)
            for k in np.flatnonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) < 0)]  # fmt: skip


# the five-bar of mjcf/five_bar.xml, independently: each leg's closed-form inverse kinematics
D, L1, L2 = 0.2, 0.15, 0.2


def _leg(base, c, sign):
    r = math.hypot(c[0] - base[0], c[1] - base[1])
    phi = math.atan2(c[1] - base[1], c[0] - base[0])
    t1 = phi + sign * math.acos((L1 * L1 + r * r - L2 * L2) / (2 * L1 * r))
    return base[0] + L1 * math.cos(t1), base[1] + L1 * math.sin(t1)


def _collinear(c):
    """(C - B1) x (C - B2): zero where the passive elbows and C are in line (type 2)."""
    b1, b2 = _leg((0.0, 0.0), c, +1.0), _leg((D, 0.0), c, -1.0)
    return (c[0] - b1[0]) * (c[1] - b2[1]) - (c[1] - b1[1]) * (c[0] - b2[0])


@pytest.mark.parametrize("start, velocity", [((0.06, 0.05), (0.02, 0.05)),
                                             ((0.06, 0.05), (0.0, 0.05))])
def test_five_bar_singularity_crossing_matches_its_closed_form(start, velocity):
    mech = load_mechanism(MJCF / "five_bar.xml")
    assert mech.actuated == ("A1", "A2") and mech.passive == ("B1", "B2")
    plan = Plan(start, velocity, 2.0)

    ref = _roots(lambda t: _collinear(np.asarray(start) + np.asarray(velocity) * t), 2.0)
    assert len(ref) == 1
    np.testing.assert_allclose(crossings(mech, plan, dt=0.01), ref, rtol=0, atol=1e-9)


def test_ik_closes_the_loop_and_reaches_the_task():
    mech = load_mechanism(MJCF / "five_bar.xml")
    data = mujoco.MjData(mech.model)
    q = solve_ik(mech, data, np.array([0.09, 0.12]), mech.home)
    mujoco.mj_kinematics(mech.model, data)
    a, b = data.site("task").xpos, data.site("tip_right").xpos
    np.testing.assert_allclose(a[:2], [0.09, 0.12], rtol=0, atol=1e-12)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    # against the closed form of the left leg
    t1 = math.atan2(*(np.array(_leg((0.0, 0.0), (0.09, 0.12), +1.0)))[::-1])
    assert q[0] == pytest.approx(t1, abs=1e-10)
    with pytest.raises(KinematicsError, match="cannot reach the planned task pose"):
        solve_ik(mech, data, np.array([0.9, 0.9]), mech.home, t=1.5)


BASE = """<mujoco><worldbody>
  <body name="a"><joint name="j1" type="{kind}" axis="0 0 1"/>
    <inertial pos="0.1 0 0" mass="1" diaginertia="1e-3 1e-3 1e-3"/>
    <body name="b" pos="0.2 0 0"><joint name="j2" axis="0 0 1"/>
      <inertial pos="0.1 0 0" mass="1" diaginertia="1e-3 1e-3 1e-3"/>
      <site name="{site}" pos="0.2 0 0"/><site name="s2" pos="0.1 0 0"/></body></body>
  <body name="c" pos="0.3 0 0"><joint name="j3" axis="0 0 1"/>
    <inertial pos="0.1 0 0" mass="1" diaginertia="1e-3 1e-3 1e-3"/>
    <site name="tip" pos="0.1 0.1 0"/></body>
</worldbody>{equality}{actuator}</mujoco>"""
EQ = '<equality><connect site1="{a}" site2="{b}"/></equality>'
ACT = '<actuator><motor joint="j1"/><motor joint="j3"/></actuator>'


@pytest.mark.parametrize("kind, site, equality, actuator, message", [
    ("hinge", "task", "", ACT, "no equality constraint closes a loop"),
    ("hinge", "task", EQ.format(a="task", b="tip"), "", "no motor"),
    ("hinge", "other", EQ.format(a="other", b="tip"), ACT, "no site named 'task'"),
    ("ball", "task", EQ.format(a="task", b="tip"), ACT, "joint 'j1' is a ball joint"),
    ("hinge", "task", EQ.format(a="task", b="s2"), ACT, "both its sides are on body 'b'"),
])  # fmt: skip
def test_a_file_that_lacks_a_part_gets_one_line(tmp_path, kind, site, equality, actuator,
                                                message):  # fmt: skip
    p = tmp_path / "m.xml"
    p.write_text(BASE.format(kind=kind, site=site, equality=equality, actuator=actuator))
    with pytest.raises(ScenarioError, match=message) as exc:
        load_mechanism(p)
    assert "\n" not in str(exc.value) and str(p) in str(exc.value)
    with pytest.raises(ScenarioError, match="no such mechanism file"):
        load_mechanism(tmp_path / "missing.xml")


# the 3-RRR of mjcf/three_rrr.xml, independently: each leg's closed-form inverse kinematics
BASES = ((0.0, 0.0), (0.4, 0.0), (0.2, 0.35))
ATTACH = tuple(math.radians(a) for a in (210.0, 330.0, 90.0))
ELBOWS = (-1.0, 1.0, 1.0)
RP, LP, LD = 0.05, 0.15, 0.15


def _rrr_leg(k, c):
    ax, ay = BASES[k]
    r = math.hypot(c[0] - ax, c[1] - ay)
    phi = math.atan2(c[1] - ay, c[0] - ax)
    t1 = phi + ELBOWS[k] * math.acos((LP * LP + r * r - LD * LD) / (2 * LP * r))
    return ax + LP * math.cos(t1), ay + LP * math.sin(t1)


def _concurrency(pose):
    """det of the three distal links' lines [n_i, n_i·B_i]: zero where they meet in one point
    (the 3-RRR's type-2 singularity)."""
    x, y, phi = pose
    rows = []
    for k in range(3):
        c = (x + RP * math.cos(phi + ATTACH[k]), y + RP * math.sin(phi + ATTACH[k]))
        b = _rrr_leg(k, c)
        n = (c[1] - b[1], -(c[0] - b[0]))
        rows.append([n[0], n[1], n[0] * b[0] + n[1] * b[1]])
    return float(np.linalg.det(np.array(rows)))


@pytest.mark.parametrize("velocity", [(0.005, 0.0, 0.6), (0.01, 0.005, 0.7)])
def test_three_rrr_singularity_crossing_matches_its_closed_form(velocity):
    mech = load_mechanism(MJCF / "three_rrr.xml")
    assert mech.actuated == ("A1", "A2", "A3") and mech.passive == ("B1", "C1", "B2", "B3")
    start = (0.2, 0.13, 0.0)

    ref = _roots(lambda t: _concurrency(np.asarray(start) + np.asarray(velocity) * t), 2.0)
    assert len(ref) == 1
    np.testing.assert_allclose(crossings(mech, Plan(start, velocity, 2.0), dt=0.01), ref,
                               rtol=0, atol=1e-9)  # fmt: skip


def test_numerical_computed_torque_on_the_plan_equals_the_analytic_route():
    """The paper pair's torques from MuJoCo's M, bias and constraint Jacobians (finite
    differences for Φ̇_q q̇) against controller.actuation's closed forms on the planned motion
    (away from the ASC): 1e-9 relative."""
    from controller.actuation import solve_torques
    from controller.trajectory import PlannedMotion
    from experiments.mechanism.law import dynamics, evaluate

    sc = Scenario()
    mech = load_mechanism(MJCF / "two_arm_3r.xml", task_site="P")
    data = mujoco.MjData(mech.model)
    plan = PlannedMotion(sc.system, sc.trajectory)
    S = ActuationSet(("L1", "L2", "R1"))
    for t in (0.0, 1.0, 2.5, 2.9, 3.5, 7.0):
        q, qd, qdd = plan.joints(np.asarray(t))
        out = evaluate(mech, dynamics(mech, data, q, qd), np.zeros(3))  # ẍ* = 0: the plan
        ref, _ = solve_torques(sc.system, S, q, qd, qdd)
        np.testing.assert_allclose(out.tau, ref, rtol=0, atol=1e-9 * np.max(np.abs(ref)))
        np.testing.assert_allclose(out.qdd, qdd, rtol=0, atol=1e-8)


def test_mujoco_runs_of_the_paper_pair_by_the_numerical_route():
    """method "none" fails at the ASC with diverging torques; the paper's method in numerical
    form passes it with |F0| <= F0* and bounded torques, and returns to the plan."""
    from experiments.mechanism.run import run_mechanism

    mech = load_mechanism(MJCF / "two_arm_3r.xml", task_site="P")
    tr = Scenario().trajectory
    # the paper motion from t = 2.5 s (its ASC at 3.038 s: 0.538 s into this plan) to 4.0 s
    start = tuple(np.asarray(tr.start) + 2.5 * np.asarray(tr.velocity))
    plan = Plan(start, tr.velocity, 1.5)
    none = run_mechanism(mech, plan, "none")
    assert not none.completed and "crossed the ASC of L1-L2-R1" in none.error
    assert none.crossings[0] == pytest.approx(0.538, abs=0.01) and none.max_abs_tau > 1e3
    paper = run_mechanism(mech, plan, "paper", F0_max=50.0)
    assert paper.completed and len(paper.crossings) >= 1
    assert paper.max_abs_F0 <= 50.0 * (1 + 1e-12) and paper.max_abs_tau < 20.0
    assert paper.deviation[-1] < 1e-3  # back on the plan after the passage


def test_five_bar_method_none_fails_at_its_singularity_and_paper_bounds_the_torques():
    from experiments.mechanism.run import run_mechanism

    mech = load_mechanism(MJCF / "five_bar.xml")
    plan = Plan((0.06, 0.05), (0.02, 0.05), 2.0)
    none = run_mechanism(mech, plan, "none")
    # the closed-form crossing of the plan is 1.2039 s; the tracked motion lags it by ~5 ms
    assert not none.completed and none.crossings[0] == pytest.approx(1.2039, abs=0.02)
    assert none.max_abs_tau > 1e3
    paper = run_mechanism(mech, plan, "paper", F0_max=20.0)
    assert paper.completed and paper.max_abs_F0 <= 20.0 * (1 + 1e-12)
    assert paper.max_abs_tau < 5.0


def test_three_rrr_passes_its_singularity_with_the_paper_method_and_not_without():
    from experiments.mechanism.run import run_mechanism

    mech = load_mechanism(MJCF / "three_rrr.xml")
    v = np.array([0.005, 0.0, 0.6])
    # the plan from t = 1.0 s of (0.2, 0.13, 0) + v t: its closed-form crossing 1.4583 s is
    # 0.4583 s in; 0.9 s long
    plan = Plan(tuple(np.array([0.2, 0.13, 0.0]) + 1.0 * v), tuple(v), 0.9)
    none = run_mechanism(mech, plan, "none")
    assert not none.completed and none.crossings[0] == pytest.approx(0.4583, abs=0.02)
    paper = run_mechanism(mech, plan, "paper", F0_max=20.0)
    assert paper.completed and len(paper.crossings) == 1
    assert paper.max_abs_F0 <= 20.0 * (1 + 1e-12) and paper.max_abs_tau < 10.0


ROOT = Path(__file__).resolve().parents[1]


def test_commands_asc_and_run_take_a_mechanism_and_the_others_refuse_it(tmp_path, capsys):
    import json

    from experiments.cli import main

    scn = ROOT / "examples" / "three-rrr" / "scenario.toml"
    assert main(["asc", str(scn), "--json"]) == 0
    times = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(times["A1-A2-A3"], [1.458293204], rtol=0, atol=1e-9)
    out = tmp_path / "run"
    # method none: fails at the crossing (exit 1), the folder holds the result
    assert main(["run", str(scn), "--set", 'control.method="none"', "--set",
                 "trajectory.duration=1.6", "--out", str(out)]) == 1  # fmt: skip
    s = json.loads((out / "summary.json").read_text())
    assert s["completed"] is False and s["asc_crossings_s"][0] == pytest.approx(1.458, abs=0.02)
    head = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert head[:2] == ["t", "q_A1"] and "tau_A3" in head
    assert head[-2:] == ["dev_task_m", "closure_residual"] and s["max_closure_residual"] >= 0
    capsys.readouterr()
    # (plan, sweep, compare and map take a mechanism: tests/test_mechanism_commands.py)
    for cmd in (["sets", str(scn), "--out", str(tmp_path / "p")],):
        assert main(cmd) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "does not take a mechanism of your own yet" in err[0]
        assert not (tmp_path / cmd[-1]).exists()
    # the default sweep of the five-bar has the paper's motion, out of its reach: one line
    assert main(["sweep", "--set", f"system.mjcf={ROOT / 'mjcf' / 'five_bar.xml'}",
                 "--out", str(tmp_path / "s")]) == 2  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "the planned motion is not feasible" in err[0]
    assert not (tmp_path / "s").exists()
    # a plan out of reach: one line, exit 2, nothing written
    assert main(["run", str(scn), "--set", "trajectory.velocity=[0.5, 0.5, 0]",
                 "--out", str(tmp_path / "far")]) == 2  # fmt: skip
    assert "the planned motion is not feasible" in capsys.readouterr().err
    assert not (tmp_path / "far").exists()


def test_a_strangers_stumbles_motor_names_dof_and_the_start_guess(tmp_path):
    """Found by a stranger writing a mechanism from docs/mechanisms.md: motors named unlike
    their joints run; three motors on a two-degree-of-freedom chain and a missing start guess
    get lines that say so."""
    from experiments.mechanism.run import run_mechanism

    text = (MJCF / "five_bar.xml").read_text()
    renamed = tmp_path / "renamed.xml"
    renamed.write_text(text.replace('<motor name="A1"', '<motor name="mA1"')
                       .replace('<motor name="A2"', '<motor name="mA2"'))  # fmt: skip
    r = run_mechanism(load_mechanism(renamed), Plan((0.06, 0.05), (0.02, 0.05), 0.05))
    assert r.completed and r.tau.shape[1] == 2
    three = tmp_path / "three.xml"
    three.write_text(text.replace('<motor name="A2" joint="A2"/>',
                                  '<motor name="A2" joint="A2"/><motor joint="B1"/>'))
    from experiments.mechanism.model import check_method  # (redundant: method "redundant")

    with pytest.raises(ScenarioError, match="3 motors .* on a chain of 2 degrees of freedom"):
        check_method(load_mechanism(three), "paper")
    # without a keyframe the start guess is qpos0 (here all links straight: the rows that are
    # zero there are kept); a start that fails names the guess
    bare = tmp_path / "nohome.xml"
    bare.write_text(text[:text.index("<keyframe>")] + "</mujoco>\n")
    mech = load_mechanism(bare)
    assert mech.home == pytest.approx(np.zeros(4), abs=0.0)
    data = mujoco.MjData(mech.model)
    with pytest.raises(KinematicsError, match='the start guess is the keyframe "home"'):
        solve_ik(mech, data, np.array([0.9, 0.9]), mech.home, 0.0)


@pytest.mark.parametrize("name", ["two_arm_3r", "five_bar", "five_bar_redundant", "three_rrr",
                                  "five_bar_limited"])  # fmt: skip
def test_the_equality_rows_are_mujocos_first_rows(name):
    """route._equality_rows takes the closure's rows as MuJoCo's first data.ne constraint rows
    (its order: equality, friction, limits, contacts): against efc_type at seeded poses, with
    a joint limit active beside the equality rows (five_bar_limited: B1's range ±1 mrad)."""
    from experiments.mechanism.route import _equality_rows

    xml = (MJCF / f"{name.removesuffix('_limited')}.xml").read_text()
    if name.endswith("_limited"):
        assert '<joint name="B1"/>' in xml
        xml = xml.replace('<joint name="B1"/>', '<joint name="B1" range="-0.001 0.001"/>')
    model = mujoco.MjModel.from_xml_string(xml) if name.endswith("_limited") else (
        mujoco.MjModel.from_xml_path(str(MJCF / f"{name}.xml")))  # fmt: skip
    data = mujoco.MjData(model)
    rng = np.random.default_rng(3)
    types = set()
    for _ in range(20):
        data.qpos[:] = model.qpos0 + rng.normal(0.0, 0.5, model.nq)
        rows = _equality_rows(model, data)
        eq = np.flatnonzero(data.efc_type[: data.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
        np.testing.assert_array_equal(np.arange(data.nefc)[rows], eq)
        assert eq.size > 0
        types |= set(data.efc_type[: data.nefc].tolist())
    if name.endswith("_limited"):  # the limit's rows were there, after the equality rows
        assert int(mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT) in types
