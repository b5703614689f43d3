"""The Gymnasium environment asc_testbed.gym.TwoArmASCEnv.

References: gymnasium's own env_checker; the run loop of the testbed (run_contract, driven
by the same controller) for the trajectory; the closed-form plan P* = P0 + v t and MuJoCo's
qpos of the object's slide joints for the deviation; the contract's table for the sizes.
"""

from __future__ import annotations

import math
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import asc_testbed.gym as agym
from controller.contract import Observation
from controller.errors import ControllerError, ScenarioError
from controller.scenario import load_scenario
from experiments.sim.contract_run import run_contract

KP, KD = 400.0, 9.0  # N m/rad, N m s/rad: tracks the paper's motion to < 1 mm (measured)

NOISY = ["control.rate_hz=1000", "sensors.position_noise_rad=1e-3",
         "sensors.velocity_noise_rad_s=1e-2", "sensors.wrist_force_noise_N=0.1",
         "sensors.wrist_moment_noise_Nm=0.01", "sensors.seed=11"]  # fmt: skip


class PD:
    """A controller of the contract: PD on the plan at the actuated joints."""

    def __init__(self, spec, sign: float = 1.0):
        self.spec, self.sign = spec, sign
        self.idx = np.array([spec.joints.index(j) for j in spec.actuated])
        self.seen = []

    def reset(self, seed):
        self.seen = []

    def step(self, obs: Observation):
        self.seen.append(obs.to_array())
        ref = self.spec.plan(obs.t)
        i = self.idx
        return self.sign * (KP * (ref["q"][i] - obs.q[i]) + KD * (ref["dq"][i] - obs.dq[i]))


def episode(env, policy, seed=None, options=None, n_max=None):
    """Run an episode; lists of observations, actions, rewards, infos and the end flags."""
    obs, info = env.reset(seed=seed, options=options)
    spec = env.unwrapped.plant.spec
    out = {"obs": [obs], "act": [], "rew": [], "info": [info]}
    while True:
        a = policy(Observation.from_array(obs, spec))
        obs, r, term, trunc, info = env.step(a)
        out["obs"].append(obs)
        out["act"].append(np.asarray(a, float))
        out["rew"].append(r)
        out["info"].append(info)
        if term or trunc or (n_max is not None and len(out["act"]) >= n_max):
            out["end"] = (term, trunc)
            return out


def own_deviation(env) -> float:
    """|P − P*| from MuJoCo's qpos of the object's slide joints and P* = P0 + v t."""
    e = env.unwrapped
    m, d = e.plant.model, e.plant.data
    x = d.qpos[m.joint("obj_x").qposadr[0]]
    y = d.qpos[m.joint("obj_y").qposadr[0]]
    tr = e.scenario.trajectory
    return math.hypot(x - (tr.start[0] + tr.velocity[0] * d.time),
                      y - (tr.start[1] + tr.velocity[1] * d.time))  # fmt: skip


def test_registered_and_made_by_id():
    spec = gymnasium.spec(agym.ENV_ID)
    assert spec.entry_point == "asc_testbed.gym:TwoArmASCEnv"
    env = gymnasium.make(agym.ENV_ID, overrides=["trajectory.duration=0.01"])
    assert isinstance(env.unwrapped, agym.TwoArmASCEnv)
    assert env.unwrapped.scenario.control.rate_hz == 1000.0  # the default scenario's clock
    assert env.unwrapped.scenario.trajectory.duration == 0.01


def test_check_env_passes_with_only_the_documented_warnings():
    env = gymnasium.make(agym.ENV_ID, overrides=["trajectory.duration=0.02"])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    texts = [str(w.message) for w in caught]
    documented = ("normalized space", "minimum value is -infinity", "maximum value is infinity")
    assert all(any(d in t for d in documented) for t in texts), texts


def test_spaces_follow_the_contract_and_the_motor_limits():
    env = agym.TwoArmASCEnv(overrides=["trajectory.duration=0.01"])
    # tick, t, q(6), dq(6), wrench(6), tau_applied(3)
    assert env.observation_space.shape == (1 + 1 + 6 + 6 + 6 + 3,)
    assert env.observation_space.dtype == np.float64
    assert np.all(env.observation_space.low == -np.inf)
    np.testing.assert_array_equal(env.action_space.high, [100.0, 100.0, 100.0])
    np.testing.assert_array_equal(env.action_space.low, [-100.0, -100.0, -100.0])
    env = agym.TwoArmASCEnv(overrides=["trajectory.duration=0.01", "control.privileged=true",
                                       "control.actuated=[\"L1\",\"L2\",\"R1\",\"R3\"]",
                                       "control.method=redundant",
                                       "plant.torque_limit={L2 = 7.5}"])  # fmt: skip
    assert env.observation_space.shape == (1 + 1 + 6 + 6 + 6 + 4 + 6 + 6,)
    np.testing.assert_array_equal(env.action_space.high, [100.0, 7.5, 100.0, 100.0])


def test_pd_policy_tracks_the_path_for_half_a_second():
    env = agym.TwoArmASCEnv(overrides=["trajectory.duration=0.5"])
    spec = env.plant.spec
    ctl = PD(spec)
    ctl.reset(0)
    obs, info = env.reset(seed=0)
    devs, n = [], 0
    truncated = terminated = False
    while not (terminated or truncated):
        a = ctl.step(Observation.from_array(obs, spec))
        obs, r, terminated, truncated, info = env.step(a)
        d = own_deviation(env)
        devs.append(d)
        n += 1
        assert info["path_deviation_m"] == pytest.approx(d, rel=1e-12, abs=1e-15)
        expected = -((d / 0.01) ** 2) - 1e-3 * float(np.sum(np.asarray(a) ** 2))
        assert r == pytest.approx(expected, rel=1e-12)
    assert truncated and not terminated
    assert n == 501  # ticks 0..500 at 1 kHz over 0.5 s, as run_contract's loop
    assert info["verdict"] == "completed" and info["error"] is None
    assert info["t"] == pytest.approx(0.5, abs=1e-12)
    assert max(devs) < 1e-3  # m
    # the monitor's peak covers every simulator step, so at least the ticks' peak
    assert info["max_path_deviation_m"] >= max(devs) - 1e-15
    assert info["max_path_deviation_m"] < 1.2e-3
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step(np.zeros(3))


def test_the_same_bound_fails_without_feedback_or_with_the_wrong_sign():
    env = agym.TwoArmASCEnv(overrides=["trajectory.duration=0.5"])
    spec = env.plant.spec
    for policy in (lambda o: np.zeros(3), PD(spec, sign=-1.0).step):
        out = episode(env, policy, seed=0)
        worst = max(i["path_deviation_m"] for i in out["info"])
        assert out["end"][0] or worst > 1e-2, (out["end"], worst)


def test_same_seed_same_trajectory_other_seed_other_noise():
    env = agym.TwoArmASCEnv(overrides=NOISY + ["trajectory.duration=0.1"])
    pd = PD(env.plant.spec)
    pd.reset(0)
    a = episode(env, pd.step, seed=5)
    b = episode(env, pd.step, seed=5)
    c = episode(env, pd.step, seed=6)
    assert a["info"][0]["seed"] == 5 and c["info"][0]["seed"] == 6
    np.testing.assert_array_equal(np.array(a["obs"]), np.array(b["obs"]))
    np.testing.assert_array_equal(np.array(a["rew"]), np.array(b["rew"]))
    q = env.plant.spec.obs_slices["q"]
    diff = np.abs(np.array(a["obs"])[:, q] - np.array(c["obs"])[:, q]).max()
    assert diff > 1e-4  # rad: other draws of a 1e-3 rad noise
    # no seed: the scenario's own [sensors] seed in the first episode of a new env
    env2 = agym.TwoArmASCEnv(overrides=NOISY + ["trajectory.duration=0.1"])
    obs, info = env2.reset()
    assert info["seed"] == 11


def test_trajectory_equals_run_contract_with_the_same_controller():
    ov = NOISY + ["trajectory.duration=0.3", "sensors.seed=5", "control.delay_s=0.001"]
    scn = load_scenario(overrides=ov)
    made = []

    class RefPD(PD):
        def __init__(self, spec):
            super().__init__(spec)
            made.append(self)

    ref = run_contract(scn, controller=RefPD)
    env = agym.TwoArmASCEnv(scn)
    mine = PD(env.plant.spec)
    mine.reset(5)
    out = episode(env, mine.step, seed=5)
    assert out["end"] == (False, True)
    # what the controller saw, tick by tick, then MuJoCo's samples
    np.testing.assert_array_equal(np.array(mine.seen), np.array(made[0].seen))
    res = env.result()
    for name in ("t", "q", "dq", "tau", "lam"):
        np.testing.assert_array_equal(getattr(res, name), getattr(ref, name), err_msg=name)
    s, r = res.summary(), ref.summary()
    for key in ("max_path_deviation_m", "max_abs_torque_Nm", "completed", "checks_passed"):
        assert s[key] == r[key], key


def test_terminates_when_the_plant_fails():
    # ±100 N m (the default box) cannot break the chain; 10 kN m motors throw the object out
    env = agym.TwoArmASCEnv(overrides=["trajectory.duration=1.0", "plant.torque_limit=1e4"])
    np.testing.assert_array_equal(env.action_space.high, [1e4, 1e4, 1e4])
    out = episode(env, lambda o: np.full(3, 1e4), seed=0)
    term, trunc = out["end"]
    info = out["info"][-1]
    assert term and not trunc
    assert "left the workspace" in info["error"]
    assert info["verdict"] == f"failed: {info['error']}"
    assert info["time_s"] < 0.1 and len(out["act"]) < 100
    assert np.all(np.isfinite(out["obs"][-1]))
    d = own_deviation(env)
    assert d > 2.0 - math.hypot(*env.scenario.trajectory.start)  # |P| > 2 m, |P*| < 0.3 m
    assert out["rew"][-1] == pytest.approx(-((d / 0.01) ** 2) - 1e-3 * 3 * 1e8, rel=1e-12)
    assert not env.result().summary()["completed"]
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step(np.zeros(3))


def test_final_observation_at_every_step_clock():
    # control.rate_hz = 0 ticks at every simulator step: the last observe must stay in range
    env = agym.TwoArmASCEnv(overrides=["control.rate_hz=0", "trajectory.duration=0.01"])
    out = episode(env, PD(env.plant.spec).step, seed=0)
    assert out["end"] == (False, True)
    assert len(out["act"]) == 41  # 0.01 s / 0.25 ms = 40 steps, ticks 0..40
    assert out["info"][-1]["tick"] == 40


def test_bad_input_is_one_clear_error():
    env = agym.TwoArmASCEnv(overrides=["trajectory.duration=0.01"])
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step(np.zeros(3))
    env.reset(seed=0)
    with pytest.raises(ControllerError, match="expected 3"):
        env.step(np.zeros(2))
    with pytest.raises(ControllerError, match="non-finite"):
        env.step(np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ScenarioError, match="unknown option"):
        env.reset(options={"overides": []})
    with pytest.raises(ScenarioError, match="may not change the spaces"):
        env.reset(options={"overrides": ["control.privileged=true"]})
    with pytest.raises(ScenarioError, match="must be a Scenario"):
        agym.TwoArmASCEnv(scenario=3)
    with pytest.raises(ScenarioError, match="no scenario file"):
        agym.TwoArmASCEnv(scenario="/nonexistent/s.toml")
    with pytest.raises(ScenarioError):
        agym.TwoArmASCEnv(overrides=["trajectory.duration=-1"])


def test_reset_options_override_the_plant_for_one_episode():
    env = agym.TwoArmASCEnv(overrides=["trajectory.duration=0.05"])
    zero = lambda o: np.zeros(3)  # noqa: E731
    base = episode(env, zero, seed=0)
    heavy = episode(env, zero, seed=0, options={"overrides": ["plant.g=19.62"]})
    assert env.plant.scenario.plant.g == 19.62
    # without torques the chain falls from the plan: d ≈ a t²/2 with a ∝ g (the Coriolis
    # terms of the plan's slow motion are small), so doubling g doubles d
    ratio = heavy["info"][-1]["path_deviation_m"] / base["info"][-1]["path_deviation_m"]
    assert ratio == pytest.approx(2.0, rel=0.05)
    again = episode(env, zero, seed=0)
    assert env.plant.scenario.plant.g is None
    np.testing.assert_array_equal(np.array(again["obs"]), np.array(base["obs"]))
