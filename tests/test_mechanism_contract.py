"""Controllers of the contract on a mechanism of system.mjcf, its [plant], [checks] and the
robustness study (experiments/mechanism/{contract,plant,run}.py, docs/mechanisms.md,
docs/your-controller.md "On a mechanism of your own"). Short runs of the five-bar."""

from __future__ import annotations

import csv
import json
import math
import shutil
import subprocess
from pathlib import Path

import mujoco
import numpy as np
import pytest

from controller.scenario import load_scenario
from experiments.cli import main
from experiments.mechanism.law import _S, dynamics, evaluate
from experiments.mechanism.model import load_mechanism
from experiments.mechanism.route import Plan, asc_measure, constraint_rows
from experiments.mechanism.run import mechanism_run, run_mechanism

ROOT = Path(__file__).resolve().parents[1]
FIVE_BAR = ROOT / "mjcf" / "five_bar.xml"
START, VEL = (0.06, 0.05), (0.02, 0.05)
# the five-bar's plan started 1.15 s later: its type-2 singularity 0.0539 s in
NEAR = (START[0] + VEL[0] * 1.15, START[1] + VEL[1] * 1.15)


def _scenario(*sets: str, start=START, duration: float = 0.1):
    text = (f'[system]\nmjcf = "{FIVE_BAR}"\n[trajectory]\nstart = [{start[0]!r}, '
            f"{start[1]!r}, 0.0]\nvelocity = [{VEL[0]}, {VEL[1]}, 0.0]\nduration = {duration}\n"
            "[control]\nF0_max = 20.0\n")  # fmt: skip
    return load_scenario(text, "<test>", list(sets))


class JointPD:
    """A user controller: τ_m = kp (q*_j − q_j) + kd (q̇*_j − q̇_j) at each motor's joint j,
    q*, q̇* from spec.plan (N m/rad, N m s/rad from [control.params])."""

    diagnostics = ("err",)

    def __init__(self, spec):
        self.spec = spec
        self.idx = [spec.joints.index(j) for j in spec.actuated]
        self.kp = float(spec.params.get("kp", 5.0))
        self.kd = float(spec.params.get("kd", 0.05))

    def reset(self, seed):
        pass

    def step(self, obs):
        p = self.spec.plan(obs.t)
        e = p["q"][self.idx] - obs.q[self.idx]
        tau = self.kp * e + self.kd * (p["dq"][self.idx] - obs.dq[self.idx])
        return tau, {"err": float(np.abs(e).max())}


# -- the reference: run_mechanism's loop before the contract (commit 0c64a08), kept verbatim --
def _reference_run(mech, plan, method, F0_max, kp=100.0, kd=20.0, record_every=4,
                   tick_clock=False):  # fmt: skip
    """The law at MuJoCo's data.time (a running sum of timesteps), as the loop was; with
    tick_clock at t = k h, the contract's clock (the one change)."""
    from experiments.mechanism.run import start_state

    model = mech.model
    data = mujoco.MjData(model)
    law_data = mujoco.MjData(model)
    q0, qd0 = start_state(mech, plan)
    data.qpos[:], data.qvel[:] = q0, qd0
    mujoco.mj_forward(model, data)
    n = int(round(plan.duration / model.opt.timestep))
    rows, cross, peak_tau, peak_F0, peak_dev, error = [], [], 0.0, 0.0, 0.0, None
    meas = mujoco.MjData(model)
    m_prev = asc_measure(mech, meas, data.qpos.copy())
    for k in range(n):
        t = k * model.opt.timestep if tick_clock else data.time
        q, qd = data.qpos.copy(), data.qvel.copy()
        dyn = dynamics(mech, law_data, q, qd)
        e = plan.target(t) - dyn.x
        out = evaluate(mech, dyn, kp * e + kd * (np.asarray(plan.velocity) - dyn.J_x @ qd),
                       method, F0_max)  # fmt: skip
        data.ctrl[:] = out.tau
        dev = float(np.linalg.norm((plan.target(data.time) - dyn.x)[:2]))  # the judge's time
        peak_tau = max(peak_tau, float(np.max(np.abs(out.tau))))
        peak_F0, peak_dev = max(peak_F0, abs(out.F0)), max(peak_dev, dev)
        if k % record_every == 0:
            phi, _ = constraint_rows(mech, meas)
            rows.append((data.time, q, out.tau.copy(), out.F0, dev,
                         float(np.max(np.abs(phi)))))  # fmt: skip
        mujoco.mj_step(model, data)
        m = asc_measure(mech, meas, data.qpos.copy())
        if m_prev * m < 0:
            cross.append(float(data.time))
            if method == "none":
                error = "crossed"
                break
        m_prev = m
    fin = mujoco.MjData(model)  # the final state's own forward (RK4 leaves a stage's in data)
    fin.qpos[:] = data.qpos
    mujoco.mj_kinematics(model, fin)
    final_dev = float(np.linalg.norm(plan.target(data.time) - fin.site_xpos[
        model.site(mech.task_site).id, :2]))  # fmt: skip
    cols = [np.array([r[i] for r in rows]) for i in range(6)]
    return cols, cross, peak_tau, peak_F0, max(peak_dev, final_dev), error


@pytest.mark.parametrize("method", ["paper", "none"])
def test_the_builtin_law_through_the_contract_equals_the_loop_it_replaced(method):
    mech = load_mechanism(FIVE_BAR)
    plan = Plan(NEAR, VEL, 0.08)  # through the singularity at 0.0539 s
    (t, q, tau, F0, dev, clo), cross, p_tau, p_F0, p_dev, err = _reference_run(
        mech, plan, method, 20.0, tick_clock=True)
    run = run_mechanism(mech, plan, method=method, F0_max=20.0)
    # at MuJoCo's time (the loop as it was) the law's target moves by an ulp of t: the runs
    # agree to 1e-9 rad, N m through the singularity's neighbourhood
    (_, q_mj, tau_mj, *_), *_ = _reference_run(mech, plan, method, 20.0)
    np.testing.assert_allclose(q_mj, run.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(tau_mj, run.tau, rtol=1e-9, atol=1e-9)
    # none crosses (and fails); the five-bar's paper run stays in its assembly mode
    # (docs/mechanisms.md) with F0 bounded
    assert len(cross) == (method == "none") and cross == run.crossings
    assert (err is None) == run.completed and (method == "none") == (not run.completed)
    for a, b in ((t, run.t), (q, run.q), (tau, run.tau), (F0, run.F0), (dev, run.deviation),
                 (clo, run.closure)):  # fmt: skip
        assert a.shape == b.shape and np.array_equal(a, b)  # bit for bit
    assert (p_tau, p_F0) == (run.max_abs_tau, run.max_abs_F0)
    # the judge also sees the final state (the loop it replaced stopped judging before it)
    assert run.max_deviation == p_dev
    if method == "paper":
        assert run.max_abs_F0 == pytest.approx(20.0, rel=1e-12)  # bounded at the crossing


def test_the_builtin_as_a_python_contract_controller_is_run_mechanism_bit_for_bit():
    mech = load_mechanism(FIVE_BAR)
    ref = run_mechanism(mech, Plan(NEAR, VEL, 0.08), method="paper", F0_max=20.0)
    scn = _scenario('control.controller="asc_testbed.builtin:Builtin"',
                    'control.params={method="paper", F0_max=20.0}', start=NEAR,
                    duration=0.08)  # fmt: skip
    run = mechanism_run(scn)
    assert run.controller == "asc_testbed.builtin:Builtin" and run.completed
    for a, b in ((ref.t, run.t), (ref.q, run.q), (ref.tau, run.tau),
                 (ref.deviation, run.deviation), (ref.closure, run.closure),
                 (ref.F0, run.extra["diag_F0"])):  # fmt: skip
        assert np.array_equal(a, b)
    assert run.crossings == ref.crossings
    # the judge's F0 (MuJoCo's closure forces along the singular direction) against the law's
    # own where it is not bounded: the same force from two sides, the judge's at the sample's
    # state with the torques of the step before (the law's: with its new ones) and through the
    # soft closure: 1 % apart this near the singularity (the closure forces themselves
    # against a KKT solve: test_a_python_pd_on_the_five_bar_and_the_wrench_is_...)
    free = np.abs(ref.F0) < 19.0
    assert 10 < free.sum() < free.size
    np.testing.assert_allclose(np.abs(run.F0[free]), np.abs(ref.F0[free]), rtol=1e-2)


def test_the_spec_of_a_mechanism_and_its_plan():
    from experiments.mechanism.plant import MechanismPlant

    scn = _scenario("control.rate_hz=1000", "control.params={kp=5.0}", duration=0.2)
    mech = load_mechanism(FIVE_BAR)
    spec = MechanismPlant(scn, mech).spec
    assert spec.joints == mech.joints == ("A1", "B1", "A2", "B2")
    assert spec.actuated == ("A1", "A2") and spec.period_s == pytest.approx(1e-3, abs=1e-15)
    assert spec.mjcf == str(FIVE_BAR) and spec.task_site == "task"
    assert spec.system["n_closure_rows"] == 2.0 and spec.system["g"] == pytest.approx(9.81)
    assert spec.system["mass_left_proximal"] == pytest.approx(0.1) and spec.params == {"kp": 5.0}
    assert spec.plan_table.shape == (201, 1 + 3 * 6)
    assert spec.plan_columns[-6:] == ("q_x", "dq_x", "ddq_x", "q_y", "dq_y", "ddq_y")
    assert spec.n_obs == 2 + 8 + 6 + 2 and spec.obs_slices["wrench"] == slice(10, 16)
    d = mujoco.MjData(mech.model)
    for t in (0.0, 0.05, 0.1234567, 0.2):  # a tick, between ticks, the end
        p = spec.plan(t)
        d.qpos[:] = p["q"]
        phi, _ = constraint_rows(mech, d)
        assert np.max(np.abs(phi)) < 1e-12  # closed
        np.testing.assert_allclose(d.site_xpos[mech.model.site("task").id, :2],
                                   np.add(START, np.multiply(VEL, t)), atol=1e-12)  # on the plan
        np.testing.assert_allclose(p["pose"], np.add(START, np.multiply(VEL, t)), atol=1e-15)
        # q̇*, q̈* against central differences of q* and q̇*
        h = 1e-5
        a, b = spec.plan(t + h), spec.plan(t - h) if t >= h else spec.plan(t)
        den = 2 * h if t >= h else h
        np.testing.assert_allclose(p["dq"], (a["q"] - b["q"]) / den, rtol=0, atol=2e-5)
        np.testing.assert_allclose(p["ddq"], (a["dq"] - b["dq"]) / den, rtol=0, atol=2e-3)


def test_a_python_pd_on_the_five_bar_and_the_wrench_is_the_closure_force():
    rec = []

    class Probe(JointPD):
        def step(self, obs):
            rec.append((obs.q.copy(), obs.dq.copy(), obs.wrench.copy(), obs.tau_applied.copy()))
            return super().step(obs)

    run = mechanism_run(_scenario("control.rate_hz=1000", duration=0.2), controller=Probe)
    assert run.completed and run.controller_ticks == 200 and run.crossings == []
    assert 1e-3 < run.max_deviation < 0.02  # a loose PD on the joints: it tracks, roughly
    assert np.isfinite(run.extra["diag_err"]).all()
    # the wrench slots: MuJoCo's closure forces λ; the reference: the rigid closure's KKT
    # solve [M −Φ_qᵀ; Φ_q 0][q̈; λ] = [S τ − c; γ] at the tick's state and applied torques
    mech = load_mechanism(FIVE_BAR)
    d, S = mujoco.MjData(mech.model), _S(mech)
    for q, dq, w, tau in rec[1::25]:
        dyn = dynamics(mech, d, q, dq)
        m = dyn.Phi_q.shape[0]
        K = np.block([[dyn.M, -dyn.Phi_q.T], [dyn.Phi_q, np.zeros((m, m))]])
        lam = np.linalg.solve(K, np.concatenate([S @ tau - dyn.c, dyn.gamma]))[q.size:]
        np.testing.assert_allclose(w[:m], lam, rtol=2e-4, atol=1e-4 * np.abs(lam).max())
        assert np.all(w[m:] == 0.0)  # the slots past n_closure_rows


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler 'cc' on PATH")
def test_c_and_zeromq_controllers_on_the_five_bar_equal_the_python_one(tmp_path, monkeypatch):
    from asc_testbed.scaffold import new_controller

    new_controller(tmp_path / "c", "c")
    new_controller(tmp_path / "py", "python")
    inc = ROOT / "asc_testbed" / "include"
    lib = tmp_path / "c" / "libcontroller.so"
    subprocess.run(["cc", "-O2", "-shared", "-fPIC", "-I", str(inc),
                    str(tmp_path / "c" / "controller.c"), "-o", str(lib), "-lm"], check=True)
    sets = ("control.rate_hz=1000", "control.params={kp=5.0, kd=0.05}")
    py = mechanism_run(_scenario(*sets, f'control.controller="{tmp_path}/py/controller_impl.py'
                                 ':Controller"'))  # fmt: skip
    c = mechanism_run(_scenario(*sets, f'control.controller="{lib}"'))
    monkeypatch.setenv("PYTHONPATH", str(ROOT))  # the launched client imports this checkout
    zmq = mechanism_run(_scenario(
        *sets, 'control.controller="tcp://127.0.0.1:*"',
        f'control.launch=["{{python}}", "-m", "asc_testbed.zmq_client", "{{endpoint}}", '
        f'"{tmp_path}/py/controller_impl.py:Controller"]'))  # fmt: skip
    assert py.completed and c.completed and zmq.completed, (c.error, zmq.error)
    assert py.max_deviation > 1e-3  # the PD tracks loosely (not a vacuous zero run)
    for other in (c, zmq):  # the same law in C, and in another process: bit for bit
        assert np.array_equal(other.q, py.q) and np.array_equal(other.tau, py.tau)


def test_the_builtin_law_served_over_zeromq_reads_the_file_from_the_hello(monkeypatch):
    # the client rebuilds the spec from the hello's JSON (mjcf, task_site, the plan's columns)
    # and asc_testbed.builtin:Builtin loads the mechanism from it: the in-process run's twin
    sets = ("control.rate_hz=1000", 'control.params={method="paper", F0_max=20.0}')
    local = mechanism_run(_scenario(*sets, 'control.controller="asc_testbed.builtin:Builtin"',
                                    start=NEAR, duration=0.06))  # fmt: skip
    monkeypatch.setenv("PYTHONPATH", str(ROOT))
    remote = mechanism_run(_scenario(
        *sets, 'control.controller="tcp://127.0.0.1:*"',
        'control.launch=["{python}", "-m", "asc_testbed.zmq_client", "{endpoint}", '
        '"asc_testbed.builtin:Builtin"]', start=NEAR, duration=0.06))  # fmt: skip
    assert local.completed and remote.completed, remote.error
    assert np.array_equal(local.q, remote.q) and np.array_equal(local.tau, remote.tau)
    assert np.array_equal(local.extra["diag_F0"], remote.extra["diag_F0"])
    assert np.max(np.abs(local.extra["diag_F0"])) == pytest.approx(20.0, rel=1e-12)


def _wrong(kind):
    class Bad(JointPD):
        def step(self, obs):
            if obs.tick == 3:
                if kind == "length":
                    return np.zeros(3)
                if kind == "nan":
                    return np.array([0.0, math.nan])
                raise RuntimeError("boom")
            return super().step(obs)

    return Bad


@pytest.mark.parametrize(("kind", "message"), [
    ("length", "step returned 3 torques of shape (3,), expected 2"),
    ("nan", "step returned a non-finite torque (nan at index 1) at tick 3"),
    ("raise", "step raised RuntimeError: boom (tick 3"),
])  # fmt: skip
def test_a_misbehaving_controller_stops_the_run_with_its_reason(kind, message):
    run = mechanism_run(_scenario("control.rate_hz=1000", duration=0.01), controller=_wrong(kind))
    assert not run.completed and message in run.error and "MuJoCo run stopped at t = 0.0030 s" \
        in run.error
    assert ("controller_traceback.txt" in run.files) == (kind == "raise")


def test_the_plant_is_the_file_with_other_parameters():
    from experiments.mechanism.contract import NumericalLaw, plant_mechanism

    mech = load_mechanism(FIVE_BAR)
    nominal = mechanism_run(_scenario(duration=0.15))
    heavy = mechanism_run(_scenario("plant.mass_scale=1.1", duration=0.15))
    assert nominal.completed and heavy.completed
    # the law keeps the nominal file: on a 10 % heavier plant its task error grows
    assert heavy.max_deviation > 30 * nominal.max_deviation
    # the reference: scaling every mass and inertia by s scales M and c by s (no damping or
    # armature in the file), and MuJoCo's closure is mass-normalised, so the law's torques
    # times s drive the heavy plant along the nominal run (to rounding)
    s = 1.1

    class Scaled(NumericalLaw):
        def __init__(self, spec):
            super().__init__(spec, dict(method="paper", F0_max=20.0))

        def step(self, obs):
            tau, d = super().step(obs)
            return s * tau, d

    scaled = mechanism_run(_scenario("plant.mass_scale=1.1", duration=0.15), controller=Scaled)
    np.testing.assert_allclose(scaled.q, nominal.q, rtol=0, atol=1e-10)
    np.testing.assert_allclose(scaled.tau, s * nominal.tau, rtol=1e-8, atol=1e-12)
    # the plant's model: masses and inertias scaled, M = s M_nominal at a pose
    pm = plant_mechanism(_scenario("plant.mass_scale=1.1", 'plant.joint_damping={B1=0.02}'),
                         mech)  # fmt: skip
    np.testing.assert_allclose(pm.model.body_mass, s * mech.model.body_mass, rtol=1e-15)
    M0, M1 = np.zeros((4, 4)), np.zeros((4, 4))
    for model, M in ((mech.model, M0), (pm.model, M1)):
        d = mujoco.MjData(model)
        d.qpos[:] = mech.home
        mujoco.mj_forward(model, d)
        mujoco.mj_fullM(model, d, M)
    np.testing.assert_allclose(M1, s * M0, rtol=1e-12)
    d = mujoco.MjData(pm.model)
    d.qpos[:], d.qvel[:] = mech.home, [0.0, 3.0, 0.0, 0.0]
    mujoco.mj_forward(pm.model, d)
    assert d.qfrc_passive[1] == pytest.approx(-0.02 * 3.0, rel=1e-12)  # B1's damping
    assert mech.model.dof_damping[1] == 0.0  # the nominal file is untouched


def test_plant_mjcf_another_file_of_the_same_mechanism(tmp_path):
    import re

    # the same five-bar with every link's mass and inertia written 10 % larger: the run on it
    # is the run on plant.mass_scale = 1.1 (the law keeps system.mjcf in both)
    text = FIVE_BAR.read_text()
    scale = lambda m: " ".join(repr(1.1 * float(x)) for x in m.group(2).split())  # noqa: E731
    heavy = re.sub(r'(mass|diaginertia)="([^"]+)"', lambda m: f'{m.group(1)}="{scale(m)}"', text)
    assert heavy != text
    (tmp_path / "heavy.xml").write_text(heavy)
    by_file = mechanism_run(_scenario(f'plant.mjcf="{tmp_path / "heavy.xml"}"', duration=0.05))
    by_scale = mechanism_run(_scenario("plant.mass_scale=1.1", duration=0.05))
    nominal = mechanism_run(_scenario(duration=0.05))
    np.testing.assert_allclose(by_file.q, by_scale.q, rtol=0, atol=1e-12)
    assert np.max(np.abs(by_file.q - nominal.q)) > 1e-6
    assert by_file.summary()["plant"]["mjcf"] == str(tmp_path / "heavy.xml")


def test_torque_limit_clips_the_motors():
    run = mechanism_run(_scenario("plant.torque_limit={A2=0.15}", duration=0.1))
    s = run.summary()
    assert s["max_abs_torque_Nm"]["A2"] == 0.15 < s["max_abs_commanded_torque_Nm"]["A2"]
    assert s["saturated_fraction"]["A2"] > 0.0 and s["saturated_fraction"]["A1"] == 0.0
    assert np.max(np.abs(run.tau[:, 1])) <= 0.15
    assert s["plant"]["torque_limit"] == {"A2": 0.15}


def _run_cli(tmp_path, *sets):
    text = (f'[system]\nmjcf = "{FIVE_BAR}"\n[trajectory]\nstart = [0.06, 0.05, 0.0]\n'
            "velocity = [0.02, 0.05, 0.0]\nduration = 0.05\n[control]\nF0_max = 20.0\n")
    f = tmp_path / "s.toml"
    f.write_text(text)
    out = tmp_path / "out"
    args = ["run", str(f), "--out", str(out), "-q"]
    for x in sets:
        args += ["--set", x]
    return main(args), out


def test_checks_on_a_mechanism_pass_fail_and_exit_status(tmp_path, capsys):
    rc, out = _run_cli(tmp_path, "checks.max_abs_torque_Nm={A1=1.0, A2=1.0}",
                       "checks.max_task_deviation_m=0.01", "checks.max_abs_F0_N=10.0",
                       "checks.max_closure_residual=1e-6")  # fmt: skip
    o = capsys.readouterr()
    assert rc == 0 and "checks: 5 of 5 limits passed" in o.out, o
    s = json.loads((out / "summary.json").read_text())
    assert s["checks_passed"] and [c["name"] for c in s["checks"]][-1] == "require_completed"
    rc, out = _run_cli(tmp_path, "checks.max_abs_torque_Nm=0.01",
                       "checks.max_task_deviation_m=1e-9")  # fmt: skip
    o = capsys.readouterr()
    assert rc == 1 and "checks: 0 of 3 limits passed" in o.out
    assert "check failed: max_task_deviation_m = " in o.err and "> 1e-09 m" in o.err
    assert "check failed: max_abs_torque_Nm A1 = " in o.err


@pytest.mark.parametrize(("sets", "message"), [
    (["plant.m1=0.2"], "plant.m1: the paper pair's key, not for a mechanism"),
    (["checks.max_path_deviation_m=0.1"], "the task point's: checks.max_task_deviation_m"),
    (["plant.torque_limit={L1=2.0}"], "plant.torque_limit names L1, not one of five_bar.xml's "
                                       "motors (A1 A2)"),
    (["checks.max_abs_torque_Nm={B1=2.0}"], "checks.max_abs_torque_Nm names B1"),
    (["plant.joint_damping={Q=0.1}"], "plant.joint_damping names Q, not one of"),
    (["plant.torque_limit=[1.0, 2.0, 3.0]"], "torque_limit has 3 numbers for the 2 motors"),
    (["control.rate_hz=3000"], "1 / control.rate_hz = 0.000333333 s is not a whole number"),
    ([f'plant.mjcf="{ROOT / "mjcf" / "three_rrr.xml"}"'], "the plant must be the same "
                                                          "mechanism"),
    (['control.controller="no_such_mod:X"'], "no module 'no_such_mod'"),
    # the pair's model, which the file sets for a mechanism (a stranger's audit: accepted,
    # recorded in scenario.toml, and not used)
    (["sim.timestep=0.0005"], "sim.timestep: not for a mechanism of system.mjcf, whose file "
                              "sets it: [sim] takes plan_timestep (the file's <option>"),
    (['sim.integrator="Euler"'], "sim.integrator: not for a mechanism"),
    (["system.m1=2.0", "system.a1=5.0"], "system.a1, system.m1: not for a mechanism of "
                                         "system.mjcf, whose file sets them: [system] takes"),
    (['grasp.model="friction"'], "grasp.model: not for a mechanism"),
    (['control.actuated=["L1","L2","R2"]'], "no control.actuated"),
    (['control.actuated=["A1","B1"]'], "a mechanism of system.mjcf is driven by its file's "
                                       "motors"),
])  # fmt: skip
def test_bad_mechanism_keys_are_one_error_line(tmp_path, capsys, sets, message):
    rc, out = _run_cli(tmp_path, *sets)
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("error: ") and len(err.strip().splitlines()) == 1, err
    assert message in err, err
    assert not (out / "summary.json").exists()


def test_a_pair_scenario_refuses_the_mechanism_keys(capsys):
    with pytest.raises(Exception, match="plant.mass_scale: for a mechanism of system.mjcf"):
        load_scenario(None, "<t>", ["plant.mass_scale=1.1"])
    assert load_scenario(None, "<t>", ["plant.mass_scale=1.0"]).plant.mass_scale == 1.0


_CRASH_C = r"""
#include "asc_controller.h"
#include <stdlib.h>
ASC_EXPORT int asc_abi_version(void) { return ASC_ABI_VERSION; }
ASC_EXPORT void* asc_create(const asc_spec* s, char* e, int n) { (void)s; (void)e; (void)n;
    return malloc(1); }
ASC_EXPORT int asc_reset(void* c, uint64_t seed) { (void)c; (void)seed; return 0; }
ASC_EXPORT int asc_step(void* c, const double* o, int no, double* t, int nt, double* d, int nd) {
    (void)c; (void)no; (void)d; (void)nd;
    if (o[0] >= 5.0) { volatile int* p = 0; *p = 1; }   /* tick 5: SIGSEGV */
    for (int i = 0; i < nt; ++i) t[i] = 0.0;
    return 0; }
ASC_EXPORT void asc_destroy(void* c) { free(c); }
"""


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler 'cc' on PATH")
def test_robustness_on_a_mechanism_with_a_crashing_c_library(tmp_path, capsys):
    src = tmp_path / "crash.c"
    src.write_text(_CRASH_C)
    subprocess.run(["cc", "-O2", "-shared", "-fPIC", "-I", str(ROOT / "asc_testbed" / "include"),
                    str(src), "-o", str(tmp_path / "libcrash.so")], check=True)  # fmt: skip
    (tmp_path / "pd.py").write_text(
        "import numpy as np\nclass PD:\n    def __init__(self, spec):\n        self.spec = spec\n"
        "        self.i = [spec.joints.index(j) for j in spec.actuated]\n"
        "    def reset(self, seed):\n        pass\n    def step(self, obs):\n"
        "        p = self.spec.plan(obs.t)\n"
        "        return 5.0 * (p['q'][self.i] - obs.q[self.i])\n")
    (tmp_path / "base.toml").write_text(
        f'[system]\nmjcf = "{FIVE_BAR}"\n[trajectory]\nstart = [0.06, 0.05, 0.0]\n'
        "velocity = [0.02, 0.05, 0.0]\nduration = 0.03\n[control]\nF0_max = 20.0\n")
    (tmp_path / "study.toml").write_text(
        '[robustness]\nscenario = "base.toml"\nlevels = [0.0, 0.1]\nsamples = 1\nseed = 3\n'
        '[robustness.controllers]\npd = "pd.py:PD"\ncrash = "libcrash.so"\n')
    rc = main(["robustness", str(tmp_path / "study.toml"), "--out", str(tmp_path / "out"),
               "--workers", "1", "--no-figures", "--quiet"])  # fmt: skip
    out = capsys.readouterr().out
    assert rc == 0 and "max_task" not in out
    with open(tmp_path / "out" / "runs.csv") as f:
        rows = {r["name"]: r for r in csv.DictReader(f)}
    assert sorted({r["method"] for r in rows.values()}) == ["crash", "none", "paper", "pd"]
    assert len(rows) == 8
    for name, r in rows.items():  # the crash costs its own runs only
        if r["method"] == "crash":
            assert r["completed"] == "false" and "controller crashed: signal 11" in r["error"]
        else:
            assert r["completed"] == "true", (name, r["error"])
            assert float(r["max_task_deviation_m"]) >= 0.0
    s = float(rows["paper__L0.1__s0"]["plant.mass_scale"])
    u = np.random.Generator(np.random.PCG64([3, 0])).uniform(-1.0, 1.0, 1)[0]
    assert s == pytest.approx(1.0 + 0.1 * u, rel=1e-15) and s != 1.0  # ±10 % masses
    # the law keeps the nominal file: the plant with other masses changes its run
    assert rows["paper__L0.1__s0"]["max_task_deviation_m"] != \
        rows["paper__L0__s0"]["max_task_deviation_m"]
    with open(tmp_path / "out" / "robustness.csv") as f:
        head = next(csv.reader(f))
    assert "max_task_deviation_m_p95" in head and "max_path_deviation_m_p95" not in head
