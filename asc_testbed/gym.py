"""A Gymnasium environment of the two-arm closed chain: the agent is the controller.

    import gymnasium
    import asc_testbed.gym  # registers "asc_testbed/TwoArmASC-v0"

    env = gymnasium.make("asc_testbed/TwoArmASC-v0", overrides=["trajectory.duration=2.0"])
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

(or, without the import, ``gymnasium.make("asc_testbed.gym:asc_testbed/TwoArmASC-v0")``).

One environment step is one tick of the controller clock of the contract
(controller/contract.py): :class:`experiments.sim.contract_run.MujocoPlant` observes, the
action is the tick's command, the plant steps MuJoCo to the next tick (zero-order hold,
``control.delay_s``, the motors' clip, every simulator step judged), exactly as
:func:`experiments.sim.contract_run.run_contract` drives a controller of the contract: a
policy that returns what a controller's ``step`` returns gives the same trajectory, sample
for sample.

Spaces (SI units):

* observation: the flat observation of the contract (:data:`controller.contract.OBS_LAYOUT`:
  tick, t, q, dq, wrench, tau_applied[, q_true, dq_true]), float64, shape (spec.n_obs,),
  bounds -inf..inf;
* action: the torques of the motors of ``control.actuated`` in that order, N m, float64,
  bounds ±``[plant] torque_limit`` per motor, or ±:data:`DEFAULT_TORQUE_BOUND_NM` for a motor
  without a limit. Actions outside the box are clipped to it (as the motors would); a
  non-finite action or one of the wrong length raises ControllerError.

Reward of a step (the tick from t_i to t_i+1):

    r = −(d / 0.01 m)² − 1e-3 Σ_j (τ_j / 1 N m)²

with d = |P − P*| the distance, m, of the object's point P (MuJoCo's state: the object's
slide joints) from the planned P* at t_i+1, and τ the tick's command after the clip to the
action box. A tick where MuJoCo's state stops being finite scores d = 2 m (the workspace
limit).

``terminated`` is True when the plant's run fails (a non-finite state, a MuJoCo warning, the
object out of the workspace |P| > 2 m: ``info["error"]`` says which); ``truncated`` is True at
the motion's end (``trajectory.duration``). On a failed tick the observation's non-finite
entries are returned as 0.

``info``: ``t`` (s, the time of the observation's tick), ``tick``, ``time_s`` (MuJoCo's time
of the state, s; t but at a failed tick), ``path_deviation_m`` (d of that state, m),
``max_path_deviation_m`` (the peak of d over every simulator step so far), ``verdict``
("running", "completed" or "failed: <error>"), ``error`` (None or the plant's error line),
``seed`` (the episode's [sensors] seed). :meth:`TwoArmASCEnv.result` gives the episode's
:class:`controller.result.RunResult` (the summary and checks of a run of the testbed).

Seeding: ``reset(seed=s)`` runs the episode with the scenario's ``[sensors] seed`` replaced by
s, so the sensor noise draws are those of ``run_contract`` on that scenario: the same seed
gives the same trajectory. ``reset()`` without a seed uses the scenario's own seed in the
first episode and afterwards a seed drawn from the environment's ``np_random``.
``reset(options={"overrides": [...]})`` applies further ``section.key=value`` overrides to
this episode (plant masses, sensor noise, ...), as long as the spaces stay the same.

The scenario's control.controller and control.method are not used: the agent controls.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from controller.contract import check_torques
from controller.errors import ScenarioError
from controller.params import Scenario
from controller.realtime.clock import motor_limits
from controller.result import RunResult
from controller.trajectory import PlannedMotion

__all__ = ["TwoArmASCEnv", "ENV_ID", "DEFAULT_TORQUE_BOUND_NM", "DEVIATION_SCALE_M",
           "TORQUE_SCALE_NM", "TORQUE_WEIGHT", "reward_of"]

ENV_ID = "asc_testbed/TwoArmASC-v0"

DEFAULT_TORQUE_BOUND_NM = 100.0
"""Bound of the action box, N m, for a motor without ``[plant] torque_limit`` (50 times the
peak of a PD that tracks the paper's motion)."""

DEVIATION_SCALE_M = 0.01
"""d of the reward's path term, m (a deviation of 1 cm costs 1 per tick)."""
TORQUE_SCALE_NM = 1.0
"""τ of the reward's torque term, N m."""
TORQUE_WEIGHT = 1e-3
"""Weight of the reward's torque term."""

_FAILED_DEVIATION_M = 2.0  # the workspace limit of experiments.sim.contract_run


def reward_of(deviation_m: float, tau: np.ndarray) -> float:
    """The reward of one tick: −(d/DEVIATION_SCALE_M)² − TORQUE_WEIGHT Σ(τ/TORQUE_SCALE_NM)²
    (d in m, τ in N m; a non-finite d counts as 2 m)."""
    d = deviation_m if math.isfinite(deviation_m) else _FAILED_DEVIATION_M
    t = np.asarray(tau, dtype=float) / TORQUE_SCALE_NM
    return float(-((d / DEVIATION_SCALE_M) ** 2) - TORQUE_WEIGHT * float(t @ t))


def _resolve(scenario: Scenario | str | Path | None, overrides: Iterable[str]) -> Scenario:
    from controller.scenario import load_scenario, scenario_to_toml

    ov = [overrides] if isinstance(overrides, str) else list(overrides)
    if scenario is None:
        return load_scenario(None, overrides=("control.rate_hz=1000", *ov))
    if isinstance(scenario, (str, Path)):
        p = Path(scenario)
        if not p.is_file():
            raise ScenarioError(f"TwoArmASCEnv: no scenario file {p}")
        return load_scenario(p.read_text(), source=str(p), overrides=ov)
    if isinstance(scenario, Scenario):
        if not ov:
            return scenario
        return load_scenario(scenario_to_toml(scenario), source="<scenario>", overrides=ov)
    raise ScenarioError(
        f"TwoArmASCEnv: scenario must be a Scenario, a TOML path or None, got "
        f"{type(scenario).__name__}"
    )


class TwoArmASCEnv(gymnasium.Env):
    """The closed chain of the paper's pair in MuJoCo, one tick per step (module docstring).

    Args:
        scenario: a resolved Scenario, the path of a scenario TOML file, or None for the
            paper's scenario with ``control.rate_hz = 1000``.
        overrides: ``section.key=value`` strings applied to the scenario.
        record_dt: sampling interval of :meth:`result`, s (every simulator step is judged
            whatever it is; a larger value makes steps cheaper).
        render_mode: None (no rendering; ``asc-testbed view`` shows a run folder).

    Raises:
        ScenarioError: the scenario or an override is bad (one line).
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario: Scenario | str | Path | None = None,
                 overrides: Iterable[str] = (), record_dt: float = 0.001,
                 render_mode: str | None = None):  # fmt: skip
        if render_mode is not None:
            raise ScenarioError(f"TwoArmASCEnv: render_mode {render_mode!r}: none is supported")
        self.render_mode = None
        self.scenario = _resolve(scenario, overrides)
        self.record_dt = float(record_dt)
        self._adopt(self._make_plant(self.scenario))
        spec = self.plant.spec
        lim = motor_limits(self.scenario, spec.actuated)
        bound = np.where(np.isfinite(lim), lim, DEFAULT_TORQUE_BOUND_NM)
        self.action_space = spaces.Box(-bound, bound, shape=(spec.n_actuated,), dtype=np.float64)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(spec.n_obs,),
                                            dtype=np.float64)  # fmt: skip
        self._episodes = 0
        self._running = False
        self._seed = int(self.scenario.sensors.seed)

    # -- plants -----------------------------------------------------------------------------
    def _make_plant(self, scenario: Scenario):
        from experiments.sim.contract_run import MujocoPlant

        return MujocoPlant(scenario, record_dt=self.record_dt)

    def _adopt(self, plant) -> None:
        self.plant = plant
        scn = plant.scenario
        self._planned = PlannedMotion(scn.system, scn.trajectory)
        self._qadr = (plant.qadr[6], plant.qadr[7])  # obj_x, obj_y

    def _episode_scenario(self, seed: int, options: Mapping[str, Any] | None) -> Scenario:
        scn = self.scenario
        if options:
            extra = set(options) - {"overrides"}
            if extra:
                raise ScenarioError(
                    f"TwoArmASCEnv.reset: unknown option(s) {sorted(extra)}; the option is "
                    "'overrides' (a list of section.key=value)"
                )
            scn = _resolve(scn, options.get("overrides") or ())
        return replace(scn, sensors=replace(scn.sensors, seed=int(seed)))

    # -- the Gymnasium API ------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode: the plant at the plan's start (see the module for seeding).

        Returns:
            (observation, info).
        """
        super().reset(seed=seed)
        if seed is not None:
            ep_seed = int(seed)
        elif self._episodes == 0:
            ep_seed = int(self.scenario.sensors.seed)
        else:
            ep_seed = int(self.np_random.integers(0, 2**31 - 1))
        scn = self._episode_scenario(ep_seed, options)
        if scn != self.plant.scenario:
            old = self.plant.spec
            plant = self._make_plant(scn)
            same = (plant.spec.n_obs, plant.spec.actuated) == (old.n_obs, old.actuated)
            if not same or not np.array_equal(motor_limits(scn, old.actuated),
                                              motor_limits(self.scenario, old.actuated)):
                raise ScenarioError(
                    "TwoArmASCEnv.reset: options overrides may not change the spaces "
                    "(control.actuated, control.privileged, [plant] torque_limit)"
                )
            self._adopt(plant)
        self.plant.reset(0)
        self._episodes += 1
        self._seed = ep_seed
        self._running = True
        obs = self._observe()
        return obs, self._info(obs, self._deviation())

    def step(self, action):
        """One tick: the action (n_actuated torques, N m) is the tick's command.

        Returns:
            (observation, reward, terminated, truncated, info).

        Raises:
            gymnasium.error.ResetNeeded: before reset or after the episode ended.
            ControllerError: the action is not n_actuated finite numbers.
        """
        plant = self.plant
        if not self._running:
            raise gymnasium.error.ResetNeeded(
                "TwoArmASCEnv.step: call reset() first (before the first episode or after "
                "one ended)"
            )
        i = plant.tick
        tau = check_torques(action, plant.spec.n_actuated, "TwoArmASCEnv.step", i,
                            i * plant.spec.period_s)  # fmt: skip
        tau = np.clip(tau, self.action_space.low, self.action_space.high)
        plant.advance(tau, None)
        d = self._deviation()
        terminated = plant.error is not None
        truncated = plant.done and not terminated
        self._running = not (terminated or truncated)
        obs = self._observe()
        return obs, reward_of(d, tau), terminated, truncated, self._info(obs, d)

    def close(self) -> None:
        """Nothing to release (MuJoCo's model and data are freed with the object)."""
        self._running = False

    # -- beyond Gymnasium -------------------------------------------------------------------
    @property
    def controller_spec(self):
        """The contract's spec of the episode (joints, motors, the plan: ``plan(t)``,
        ``plan_table``); with ``Observation.from_array(obs, env.unwrapped.controller_spec)``
        an observation becomes the contract's Observation, so that a controller's ``step``
        can act in the environment."""
        return self.plant.spec

    def result(self) -> RunResult:
        """The episode as a run of the testbed (samples every record_dt, the peaks and
        verdicts of every step, ``summary()["checks_passed"]`` against [checks])."""
        return self.plant.result("TwoArmASCEnv", ())

    # -- helpers ----------------------------------------------------------------------------
    def _observe(self) -> np.ndarray:
        plant = self.plant
        k = plant.k
        if k > plant.n_steps:  # the motion's end: observe the last tick's state
            plant.k = plant.n_steps
        try:
            obs = plant.observe().copy()
        finally:
            plant.k = k
        if plant.error is not None and not np.all(np.isfinite(obs)):
            obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
        return obs

    def _deviation(self) -> float:
        """|P − P*| of MuJoCo's current state, m."""
        d = self.plant.data
        pose, _, _ = self._planned.pose(d.time)
        return math.hypot(d.qpos[self._qadr[0]] - pose[0], d.qpos[self._qadr[1]] - pose[1])

    def _info(self, obs: np.ndarray, deviation: float) -> dict[str, Any]:
        plant = self.plant
        err = plant.error
        if err is not None:
            verdict = f"failed: {err}"
        else:
            verdict = "completed" if plant.done else "running"
        peak = plant.mon.peaks()["max_path_deviation_m"]
        return {
            "t": float(obs[1]),
            "tick": int(obs[0]),
            "time_s": plant.time,
            "path_deviation_m": float(deviation),
            "max_path_deviation_m": None if peak is None else float(peak),
            "verdict": verdict,
            "error": err,
            "seed": self._seed,
        }


if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="asc_testbed.gym:TwoArmASCEnv")
