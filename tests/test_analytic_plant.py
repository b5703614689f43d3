"""The analytic plant of a controller of the contract (experiments/sim/analytic_plant.py).

References, none of them the plant's own code: the vectorised reduced dynamics
(controller/reduced.py) and the 15 x 15 multiplier system built from controller/dynamics.py
for the right-hand side and λ; MuJoCo (run_contract, run_mujoco) for whole runs, wrist
wrenches and the clock; the work-energy balance with K and U from the joint positions and the
point masses alone; the built-in analytic planner for the paper's law; hand-written tick
arithmetic for the clock, the delay and the motors' clip.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.actuation import ActuationSet
from controller.compiled.fast import FastLaw
from controller.contract import Observation
from controller.dynamics import bias, constraint_bias, constraint_jacobian, mass_matrix
from controller.errors import ControllerLoadError, ScenarioError
from controller.internal_force import force_direction
from controller.kinematics import joint_positions, right_arm_to_chain
from controller.law import ASCLaw
from controller.params import JOINTS
from controller.planner import simulate
from controller.reduced import forward_dynamics
from controller.scenario import load_scenario
from experiments.plugins.base import open_controller
from experiments.sim.analytic_plant import (
    AnalyticPlant,
    accelerations,
    run_analytic,
    wrist_lambda,
)
from experiments.sim.contract_run import drive, run_contract
from experiments.sim.simulate import run_mujoco
from tests.conftest import random_states

# a plant that is not the law's model, so that the wrong parameters cannot pass
PLANT = ("plant.m1=0.55", "plant.m2=0.35", "plant.m3=0.7", "plant.g=9.0", "plant.I3=0.01")


def scn(*overrides):
    return load_scenario(overrides=list(overrides))


def wrapped(a):
    return np.abs(np.arctan2(np.sin(a), np.cos(a)))


class Zero:
    def __init__(self, spec):
        self.n = spec.n_actuated

    def reset(self, seed):
        pass

    def step(self, obs):
        return np.zeros(self.n)


class PD:
    """PD of the actuated joints about the plan, plus an optional sine (N m, Hz); gains low
    enough for a 1 kHz zero-order hold on the chain's lightest direction (~5e-3 kg m²)."""

    amp, freq = 0.0, 2.0

    def __init__(self, spec):
        self.spec = spec
        self.idx = [spec.joints.index(j) for j in spec.actuated]

    def reset(self, seed):
        pass

    def step(self, obs):
        pl = self.spec.plan(obs.t)
        tau = 30.0 * (pl["q"][self.idx] - obs.q[self.idx]) + 3.0 * (
            pl["dq"][self.idx] - obs.dq[self.idx])
        return tau + self.amp * np.sin(2 * np.pi * self.freq * obs.t + np.arange(len(tau)))


class PDSine(PD):
    amp = 0.5


def paper_adapter(scenario, compiled=True):
    """The built-in law of the scenario as a contract controller: ASCLaw(scenario).evaluate
    on the observed θR, θ̇R (compiled: its kernel twin FastLaw, equal to 1e-12 by
    tests/test_fast.py, for the tests' time budget)."""

    class Paper:
        diagnostics = ("active",)

        def __init__(self, spec):
            self.law = ASCLaw(scenario)

        def reset(self, seed):
            self.law.reset()
            self.f = FastLaw(self.law).evaluate if compiled else self.law.evaluate

        def step(self, obs):
            out = self.f(obs.t, obs.q[3:6], obs.dq[3:6])
            return out.tau, {"active": float(out.in_window)}

    return Paper


def kkt(sys, q, dq, tau9, damping=(0.0,) * 6, armature=(0.0,) * 6):
    """(q̈, λ) of [[M̄, −Φ_qᵀ], [Φ_q, 0]] [q̈; λ] = [τ − h − D q̇; −Φ̇_q q̇] (controller.dynamics)."""
    M = mass_matrix(sys, q) + np.diag(np.concatenate([armature, np.zeros(3)]))
    h = bias(sys, q, dq) + np.concatenate([damping, np.zeros(3)]) * dq
    Phi = constraint_jacobian(sys, q)
    A = np.block([[M, -Phi.T], [Phi, np.zeros((6, 6))]])
    x = np.linalg.solve(A, np.concatenate([tau9 - h, -constraint_bias(sys, q, dq)]))
    return x[:9], x[9:]


def full_torques(joints, tau):
    out = np.zeros(9)
    out[[JOINTS.index(j) for j in joints]] = tau
    return out


# -- the right-hand side and λ -----------------------------------------------------------------
@pytest.mark.parametrize("joints", [("L1", "L2", "R1"), ("L3", "R2", "R3"),
                                    ("L1", "L2", "R1", "R3")])  # fmt: skip
def test_accelerations_equal_reduced_dynamics(joints):
    method = "redundant" if len(joints) > 3 else "paper"
    s = scn(*PLANT, f"control.actuated={list(joints)}", f"control.method={method}")
    sysp, S = s.plant_system, ActuationSet(joints)
    rng = np.random.default_rng(1)
    worst = moved = 0.0
    for q, dq, _, _ in random_states(sysp, 12, seed=3, elbows=(1, 1)):
        tau = rng.normal(0.0, 2.0, len(joints))
        ref = forward_dynamics(sysp, S, q[3:6], dq[3:6], tau, 1)
        got = accelerations(s, q[3:6], dq[3:6], tau)
        worst = max(worst, np.max(np.abs(got - ref)) / (1.0 + np.max(np.abs(ref))))
        model = forward_dynamics(s.system, S, q[3:6], dq[3:6], tau, 1)
        moved = max(moved, np.max(np.abs(model - ref)))
    assert worst < 1e-10
    assert moved > 1e-2  # the plant's parameters matter at this tolerance


def test_damping_armature_and_lambda_equal_multiplier_system():
    damp, arm = [0.02, 0.01, 0.005, 0.03, 0.01, 0.004], [1e-3, 2e-3, 5e-4, 1e-3, 3e-3, 1e-4]
    s = scn(*PLANT, f"plant.damping={damp}", f"plant.armature={arm}")
    sysp, joints = s.plant_system, tuple(s.control.actuated)
    rng = np.random.default_rng(2)
    for q, dq, _, _ in random_states(sysp, 10, seed=5, elbows=(1, 1)):
        tau = rng.normal(0.0, 2.0, 3)
        ddq, lam = kkt(sysp, q, dq, full_torques(joints, tau), np.array(damp), np.array(arm))
        np.testing.assert_allclose(accelerations(s, q[3:6], dq[3:6], tau), ddq[3:6],
                                   rtol=1e-9, atol=1e-9)  # fmt: skip
        qc, dqc, lam_got = wrist_lambda(s, q[3:6], dq[3:6], tau)
        np.testing.assert_allclose(qc, q, atol=1e-12)
        np.testing.assert_allclose(dqc, dq, atol=1e-10)
        np.testing.assert_allclose(lam_got, lam, rtol=1e-9, atol=1e-9 * np.max(np.abs(lam)))


# -- whole runs against MuJoCo -----------------------------------------------------------------
@pytest.fixture(scope="module")
def mujoco_pairs():
    """(analytic, MuJoCo) runs of a falling chain (zero torque, 0.1 s: arm L reaches its
    folded pose at 0.124 s, which the analytic plant cannot pass) and of a PD about the plan
    (1 s), both at 1 kHz."""
    out = {}
    for name, ctrl, T in (("zero", Zero, 0.1), ("pd", PD, 1.0)):
        s = scn("control.rate_hz=1000")
        out[name] = (run_analytic(s, ctrl, t_end=T), run_contract(s, ctrl, t_end=T))
    return out


@pytest.mark.parametrize("name", ["zero", "pd"])
def test_state_matches_mujoco(mujoco_pairs, name):
    """Measured: 1.6e-8 rad (both runs), rates 5e-6 of their peak. MuJoCo's weld lets the
    chain open by 1.2e-8 rad and 1.5e-9 m here, and the analytic plant at 1 ms agrees with
    itself at 0.25 ms to < 1e-9 rad: 1e-7 rad is the weld's softness with a margin, far below
    the effect of a wrong term (the plant's m3 off by 1 g moves q by 6e-5 rad)."""
    ra, rm = mujoco_pairs[name]
    assert ra.completed and rm.completed, (ra.error, rm.error)
    np.testing.assert_allclose(ra.t, rm.t, atol=1e-12)
    assert np.max(wrapped(ra.q - rm.q)) < 1e-7
    assert np.max(np.abs(ra.dq - rm.dq)) < 2e-5 * np.max(np.abs(rm.dq))
    np.testing.assert_allclose(ra.tau, rm.tau, atol=1e-5)
    assert np.ptp(ra.q[:, 3]) > 0.2  # the runs move


@pytest.mark.parametrize("name, tail", [("zero", 1e-3), ("pd", 1e-4)])
def test_lambda_matches_mujoco_wrist_sensors(mujoco_pairs, name, tail):
    """λ of each sample (state k, torques of step k) against MuJoCo's wrist sensors, relative
    to the run's largest |λ|: 1e-3 everywhere, 1e-4 after 5 ms for the slow PD run. MuJoCo's
    weld is soft (solimp dmax = 0.9999 leaves 1e-4 of the unconstrained acceleration): at the
    analytic state itself, with no weld violation, MuJoCo's sensors differ from λ by 8e-4; in
    its own trajectory the violation's spring takes over after a transient (measured: 4e-4 at
    t = 0 in both runs, 3.5e-4 in the falling chain at 8 rad/s, 2e-5 in the PD run after
    5 ms). F0 likewise."""
    ra, rm = mujoco_pairs[name]
    scale = np.max(np.abs(rm.lam))
    assert scale > 1.0
    d = np.abs(ra.lam - rm.lam)
    assert np.max(d) < 1e-3 * scale
    assert np.max(d[ra.t >= 0.005]) < tail * scale
    assert np.max(np.abs(ra.F0 - rm.F0)[ra.t >= 0.005]) < tail * scale
    assert "mj_lam_L_x" not in ra.extra and "weld_pos_m" not in ra.extra


def test_observed_wrench_is_lambda_of_the_tick_state_with_last_torques():
    """The observation's wrench = λ of the multiplier system at the observed true state with
    the observed applied torques (those of the step before), plus the documented wrist noise
    stream (PCG64 seeded (seed, 1)); at rate 250 Hz: a tick every 4 plan steps."""
    seen, cmds = [], []

    class Rec(PDSine):
        def step(self, obs):
            seen.append((obs.tick, obs.q_true, obs.dq_true, obs.wrench, obs.tau_applied))
            cmds.append(super().step(obs))
            return cmds[-1]

    sd_f, sd_m, seed = 0.3, 0.02, 7
    s = scn(*PLANT, "control.rate_hz=250", "control.privileged=true",
            f"sensors.wrist_force_noise_N={sd_f}", f"sensors.wrist_moment_noise_Nm={sd_m}",
            f"sensors.seed={seed}")  # fmt: skip
    r = run_analytic(s, Rec, t_end=0.2)
    assert r.completed, r.error
    n = len(seen)
    noise = np.random.Generator(np.random.PCG64([seed, 1])).standard_normal((n, 6))
    noise *= np.array([sd_f, sd_f, sd_m] * 2)
    sysp, joints = s.plant_system, tuple(s.control.actuated)
    for i, qt, dqt, w, tau in seen:
        q, dq, _ = right_arm_to_chain(sysp, qt[3:6], dqt[3:6], np.zeros(3), 1)
        np.testing.assert_allclose(q[:6], qt, atol=1e-12)
        _, lam = kkt(sysp, q, dq, full_torques(joints, tau))
        np.testing.assert_allclose(w - noise[i], lam, rtol=1e-9, atol=1e-9)
        # tick 0 sees no torque yet, a later tick the held command of the tick before
        np.testing.assert_array_equal(tau, cmds[i - 1] if i else np.zeros(3))
    assert np.max(np.abs([x[4] for x in seen[1:]])) > 0.1


# -- energy ---------------------------------------------------------------------------------
def energies(sys, q, dq, armature):
    """K and U (J) of the samples from the joint positions alone (controller.kinematics):
    point masses m1, m2 at b1, b2 from their joints, m3 and I3 at P; velocities by central
    differences along q̇; the rotors' ½ armature q̇²."""
    def points(qq):
        P = joint_positions(sys, qq)
        out = {"P": (P["P"], sys.m3)}
        for a in "LR":
            out[a + "1"] = (P[a + "1"] + sys.b1 / sys.a1 * (P[a + "2"] - P[a + "1"]), sys.m1)
            out[a + "2"] = (P[a + "2"] + sys.b2 / sys.a2 * (P[a + "3"] - P[a + "2"]), sys.m2)
        return out

    eps = 1e-6
    p0, pp, pm = points(q), points(q + eps * dq), points(q - eps * dq)
    K = 0.5 * sys.inertia3 * dq[:, 8] ** 2 + 0.5 * (dq[:, :6] ** 2) @ np.asarray(armature)
    U = np.zeros(len(q))
    for k, (x, m) in p0.items():
        v = (pp[k][0] - pm[k][0]) / (2 * eps)
        K += 0.5 * m * np.sum(v * v, axis=1)
        U += m * sys.g * x[:, 1]
    return K, U


@pytest.mark.parametrize("joints", [("L1", "L2", "R1"), ("L3", "R2", "R3"),
                                    ("L1", "L2", "R1", "R3")])  # fmt: skip
def test_work_equals_energy_change(joints):
    """Σ_k τ_k · (θ_k+1 − θ_k) (exact for torques held over each step) = ΔK + ΔU to 1e-6 of
    the largest term (measured 5e-12 to 2.5e-11), with the plant's masses, g and armature;
    no damping. F0 of each sample
    is λ along the set's force direction (controller.internal_force; link 2R for a
    redundant set)."""
    arm = [1e-3, 2e-3, 5e-4, 1e-3, 3e-3, 1e-4]
    method = "redundant" if len(joints) > 3 else "paper"
    s = scn(*PLANT, f"plant.armature={arm}", "control.rate_hz=1000",
            f"control.actuated={list(joints)}", f"control.method={method}")  # fmt: skip
    r = run_analytic(s, PDSine, record_dt=s.sim.plan_timestep, t_end=1.0)
    assert r.completed, r.error
    S, sysp = ActuationSet(joints), s.plant_system
    if S.redundant:
        pos = joint_positions(sysp, r.q)
        u = pos["R3"] - pos["R2"]
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        f0 = np.sum(u * r.lam[:, 3:5], axis=1)
    else:
        f0 = np.sum(force_direction(sysp, S, r.q) * r.lam, axis=1)
    np.testing.assert_allclose(r.F0, f0, rtol=1e-10, atol=1e-10)
    assert np.max(np.abs(f0)) > 0.5
    idx = list(S.indices)
    W = np.sum(r.tau[:-1] * np.diff(r.q[:, idx], axis=0))
    K, U = energies(s.plant_system, r.q, r.dq, arm)
    dK, dU = K[-1] - K[0], U[-1] - U[0]
    big = max(abs(W), abs(dK), abs(dU))
    assert big > 0.02
    assert abs(W - dK - dU) < 1e-6 * big
    Km, Um = energies(s.system, r.q, r.dq, arm)  # the law's model: off by far more
    assert abs(W - (Km[-1] - Km[0]) - (Um[-1] - Um[0])) > 1e-3 * big


def test_damping_dissipates_its_power():
    """With joint damping d: W − ΔE = ∫ Σ d q̇² dt, by the trapezoid rule over the plan
    steps (its O(h²) error: measured 2.3e-5 of the dissipation)."""
    damp = [0.02, 0.01, 0.005, 0.03, 0.01, 0.004]
    s = scn(*PLANT, f"plant.damping={damp}", "control.rate_hz=1000")
    r = run_analytic(s, PDSine, record_dt=s.sim.plan_timestep, t_end=1.0)
    assert r.completed, r.error
    idx = list(ActuationSet(tuple(s.control.actuated)).indices)
    W = np.sum(r.tau[:-1] * np.diff(r.q[:, idx], axis=0))
    K, U = energies(s.plant_system, r.q, r.dq, np.zeros(6))
    diss = np.trapezoid((r.dq[:, :6] ** 2) @ np.array(damp), r.t)
    assert diss > 1e-3
    assert abs((W - (K[-1] - K[0]) - (U[-1] - U[0])) - diss) < 1e-4 * diss


# -- the built-in law as a contract controller -------------------------------------------------
def test_paper_law_on_a_clock_matches_mujoco_builtin():
    """The paper's law through the contract at 1 kHz on the analytic plant against the
    built-in law on the same clock in MuJoCo (controller/realtime/discrete.py), through the
    ASC neighbourhood. Before it (t < 2.6 s) 1e-6 rad (measured 2.7e-7); inside, eq. 56's
    deviation (|P − P*| up to 0.24 m) amplifies MuJoCo's weld softness: MuJoCo against itself
    at other timestep/solref differs by 8e-5 rad, the analytic plant against itself at a
    4x smaller step by 9e-7 rad; bound 2e-4 rad (measured 7.7e-5)."""
    s = scn("control.rate_hz=1000", "trajectory.duration=3.5")
    ra = run_analytic(s, paper_adapter(s))
    rm = run_mujoco(s)
    assert ra.completed and rm.completed, (ra.error, rm.error)
    np.testing.assert_allclose(ra.t, rm.t, atol=1e-9)
    d = np.max(wrapped(ra.q - rm.q), axis=1)
    assert np.max(d[ra.t < 2.6]) < 1e-6
    assert np.max(d) < 2e-4
    sa, sm = ra.summary(), rm.summary()
    assert abs(sa["max_path_deviation_m"] - sm["max_path_deviation_m"]) < 1e-4
    assert sa["max_path_deviation_m"] > 0.1
    assert abs(sa["max_abs_F0_N"] - sm["max_abs_F0_N"]) < 1e-3
    (ca,), (cm,) = sa["asc_crossings"], sm["asc_crossings"]
    assert abs(ca["t_s"] - cm["t_s"]) < 1e-4
    assert ca["covered"] and cm["covered"]  # by the adapter's "active" diagnostic
    np.testing.assert_array_equal(ra.in_window, rm.in_window)
    assert sa["completed"] and sa["asc_monitored_set"] == "L1-L2-R1"


def test_paper_law_python_and_compiled_adapters_agree():
    s = scn("control.rate_hz=1000")
    a = run_analytic(s, paper_adapter(s, compiled=False), t_end=0.15)
    b = run_analytic(s, paper_adapter(s, compiled=True), t_end=0.15)
    np.testing.assert_allclose(a.q, b.q, atol=1e-11)
    np.testing.assert_allclose(a.tau, b.tau, atol=1e-9)


def test_paper_law_continuous_limit_is_the_planner():
    """The built-in planner has no clock (it evaluates the law at every RK4 stage). At
    rate_hz = 0 the contract's controller ticks every plan step h and its torques are held
    over the step: the difference to the planner is the zero-order hold's, first order in h
    (measured 1.39e-4 and 6.95e-5 rad at h = 0.4 and 0.2 ms over 1 s: the ratio 2 ± 0.3)
    and below 1e-4 rad at h = 0.2 ms."""
    err = {}
    for h in (4e-4, 2e-4):
        s = scn("control.rate_hz=0", "trajectory.duration=1.0", f"sim.plan_timestep={h}")
        ra = run_analytic(s, paper_adapter(s), record_dt=h)
        rp = simulate(s)
        assert ra.completed and rp.completed
        np.testing.assert_allclose(ra.t, rp.t, atol=1e-12)
        err[h] = float(np.max(wrapped(ra.q - rp.q)))
    assert 1.7 < err[4e-4] / err[2e-4] < 2.3
    assert err[2e-4] < 1e-4


# -- clock, motors, sensors -----------------------------------------------------------------
def test_clock_delay_hold_and_clip():
    """rate 250 Hz on 1 ms steps (D = 4), delay 2 ms (L = 2), limit 5 mN m: the torque applied
    at step k is the clipped command of tick max(0, (k − 2) // 4); each tick sees the one
    applied in the step before; peaks and saturation from the commands."""
    seen = []

    class Ramp:
        def __init__(self, spec):
            pass

        def reset(self, seed):
            pass

        def step(self, obs):
            seen.append((obs.tick, obs.t, obs.tau_applied.copy()))
            return 1e-3 * (obs.tick + 1) * np.array([1.0, -1.0, 0.5])

    s = scn("control.rate_hz=250", "control.delay_s=0.002", "plant.torque_limit=0.005")
    r = run_analytic(s, Ramp, record_dt=1e-3, t_end=0.05)
    assert r.completed, r.error
    cmd = lambda j: 1e-3 * (j + 1) * np.array([1.0, -1.0, 0.5])  # noqa: E731
    applied = lambda j: np.clip(cmd(j), -0.005, 0.005)  # noqa: E731
    assert [x[0] for x in seen] == list(range(13))
    np.testing.assert_allclose([x[1] for x in seen], 0.004 * np.arange(13), atol=1e-15)
    for k, tk in enumerate(r.t):
        assert round(tk * 1e3) == k
        np.testing.assert_allclose(r.tau[k], applied(max(0, (k - 2) // 4)), atol=1e-15)
        np.testing.assert_allclose(r.extra["tau_cmd_L1"][k], cmd(min(k // 4, 12))[0])
    for i, _, tau in seen:
        want = applied(max(0, (4 * i - 1 - 2) // 4)) if i else np.zeros(3)
        np.testing.assert_allclose(tau, want, atol=1e-15)
    sm = r.summary()
    assert sm["controller_ticks"] == 13
    assert sm["max_abs_commanded_torque_Nm"]["L1"] == pytest.approx(0.013)
    assert sm["max_abs_torque_Nm"]["L1"] == pytest.approx(0.005)
    # |cmd| > 5 mN m: L1, L2 from tick 5 on (8 of 13), R1 (half) from tick 10 on (3 of 13)
    assert sm["saturated_fraction"] == pytest.approx({"L1": 8 / 13, "L2": 8 / 13, "R1": 3 / 13})


def test_encoder_reading():
    seen = []

    class Rec(Zero):
        def step(self, obs):
            seen.append((obs.q, obs.q_true, obs.dq, obs.dq_true))
            return super().step(obs)

    s = scn("control.rate_hz=1000", "control.privileged=true", "sensors.encoder_counts=4096")
    run_analytic(s, Rec, t_end=0.02)
    delta = 2 * math.pi / 4096
    for q, qt, dq, dqt in seen:
        np.testing.assert_allclose(q, delta * np.round(qt / delta), atol=1e-15)
        np.testing.assert_allclose(dq, dqt, rtol=1e-14, atol=1e-15)
    assert max(np.max(np.abs(q - qt)) for q, qt, _, _ in seen) > 0.2 * delta


def test_result_conventions():
    s = scn("control.rate_hz=1000", "checks.max_weld_violation_m=1e-9",
            "checks.max_path_deviation_m=1.0")  # fmt: skip

    class Diag(PD):
        diagnostics = ("active", "gain")

        def step(self, obs):
            return super().step(obs), {"active": float(obs.tick >= 100), "gain": 30.0}

    r = run_analytic(s, Diag, t_end=0.2)
    sm = r.summary()
    assert sm["simulator"] == "analytic" and sm["integrator"] == "RK4"
    assert sm["timestep_s"] == s.sim.plan_timestep and sm["control_period_s"] == 1e-3
    assert sm["controller"] == "test_result_conventions.<locals>.Diag"
    assert "max_weld_violation_m" not in sm
    checks = {c["name"]: c for c in sm["checks"]}
    assert checks["max_weld_violation_m"]["value"] is None  # not applicable without welds
    assert checks["max_path_deviation_m"]["passed"] is True
    np.testing.assert_array_equal(r.in_window, r.t >= 0.1 - 1e-12)
    assert np.all(r.extra["diag_gain"] == 30.0)
    assert set(r.columns()) >= {"tau_L1", "lam_R_y", "F0", "tau_cmd_R1", "diag_active"}
    assert r.t_asc == pytest.approx([3.038], abs=1e-3)


# -- bad input ------------------------------------------------------------------------------
@pytest.mark.parametrize("overrides, words", [
    (["control.rate_hz=2000"], "0.5 plan steps"),
    (["control.rate_hz=800"], "1.25 plan steps"),
    (["control.rate_hz=1000", "control.delay_s=0.00025"], "not a multiple of the plan step"),
    (["plant.frictionloss=[0.001, 0, 0, 0, 0, 0]"], "no model of dry friction"),
])  # fmt: skip
def test_bad_scenarios(overrides, words):
    with pytest.raises(ScenarioError) as exc:
        AnalyticPlant(scn(*overrides))
    msg = str(exc.value)
    assert words in msg and "\n" not in msg


def _const(value, n=3):
    class C:
        def __init__(self, spec):
            pass

        def reset(self, seed):
            pass

        def step(self, obs):
            if isinstance(value, Exception) and obs.tick == 5:
                raise value
            return np.full(n, value if not isinstance(value, Exception) else 0.0)

    return C


@pytest.mark.parametrize("ctrl, t_end, words", [
    (_const(0.0, n=2), 0.1, ["step returned 2 torques", "expected 3", "t = 0.0000 s"]),
    (_const(ValueError("boom")), 0.1, ["raised ValueError: boom", "analytic run stopped at "
                                       "t = 0.0050 s"]),
    (_const(float("nan")), 0.1, ["non-finite torque"]),
    (_const(1e300), 0.1, ["the analytic state is not finite at t = 0.0000 s"]),
    (Zero, 0.3, ["arm L is out of reach", "elbow branch", "analytic run stopped at t = 0.12"]),
])  # fmt: skip
def test_failures_end_the_run_with_one_line(ctrl, t_end, words):
    r = run_analytic(scn("control.rate_hz=1000"), ctrl, t_end=t_end)
    assert not r.completed and not r.summary()["completed"]
    assert all(w in r.error for w in words), r.error
    assert "\n" not in r.error
    assert np.all(np.isfinite(r.q))  # the samples before the failure (none at tick 0)


def test_missing_controller_file(tmp_path):
    s = scn(f"control.controller={tmp_path / 'nope.py'}:C")
    with pytest.raises(ControllerLoadError, match="no file"):
        run_analytic(s)


def test_controller_file_runs(tmp_path):
    f = tmp_path / "ctl.py"
    f.write_text("import numpy as np\nclass C:\n    def __init__(self, spec): self.n = "
                 "spec.n_actuated\n    def reset(self, seed): pass\n    def step(self, obs):"
                 " return np.zeros(self.n)\n")  # fmt: skip
    r = run_analytic(scn(f"control.controller={f}:C", "control.rate_hz=1000"), t_end=0.05)
    assert r.completed and r.summary()["controller"].endswith("ctl.py:C")


def test_drive_runs_the_plant_unchanged_and_observes_after_the_end():
    """contract_run.drive on an AnalyticPlant with a PythonSupplier (what run_analytic does);
    afterwards (a Gymnasium env's last observation) the last tick's reading."""
    s = scn("control.rate_hz=500", "control.privileged=true")
    plant = AnalyticPlant(s, t_end=0.02)
    sup = open_controller(s, plant.spec, PD)
    r = drive(plant, sup)
    assert r.completed and plant.done and plant.steps_done == 20
    assert plant.time == pytest.approx(0.02)
    obs = Observation.from_array(plant.observe(), plant.spec)
    assert obs.tick == 10 and obs.t == pytest.approx(0.02)
    np.testing.assert_allclose(obs.q_true, r.q[-1, :6], atol=1e-15)
