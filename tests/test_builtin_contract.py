"""The built-in methods as contract controllers (asc_testbed/builtin.py) against the built-in
run: the same law on the same clock, through two independent loops.

Reference: experiments.sim.simulate.run_mujoco at control.rate_hz = 1000 (the law on
controller/realtime/discrete.py's clock, compiled, in a native callback); under test:
experiments.sim.contract_run.run_contract with control.controller =
"asc_testbed.builtin:Builtin" (observation, supplier, zero-order hold of the contract loop).

The two loops differ in one number only: the built-in clock evaluates the law at MuJoCo's
data.time (a running sum of timesteps), the contract at t = i · period_s. With that time
(:class:`_MujocoClock`) the runs are equal bit for bit; with the contract's own time to
~1e-10 (measured on the whole 10 s paper run: τ 5e-11 N m, q 2.3e-12 rad, largest through
the ASC).
"""

from __future__ import annotations

import numpy as np
import pytest

from asc_testbed.builtin import Builtin, builtin, law_scenario
from controller.errors import ControllerLoadError, ScenarioError
from controller.scenario import load_scenario
from experiments.plugins.base import make_spec
from experiments.sim.contract_run import run_contract
from experiments.sim.simulate import run_mujoco

BASE = ("control.rate_hz=1000", "trajectory.start=[0.2622, 0.1018, 0.125]",
        "trajectory.duration=1.0")  # fmt: skip
"""The paper's motion from t = 2.5 s on (start = the paper's start + 2.5 s x its velocity)
for 1 s: through its ASC (planned at 0.54 s) and neighbourhood (0.34-0.74 s)."""
REF = 'control.controller="asc_testbed.builtin:Builtin"'
SENSORS = ("sensors.encoder_counts=65536", 'sensors.velocity="difference"')

PEAKS = ("max_abs_torque_Nm", "max_abs_commanded_torque_Nm", "saturated_fraction",
         "max_path_deviation_m", "max_orientation_deviation_rad")  # fmt: skip
"""Summary keys that both runs compute alike (to 1e-9 relative). Not compared: max_abs_F0_N
(the built-in: the law's F0 over its calls; the contract: F0 judged from MuJoCo's wrist
sensors at every step; the law's F0 is compared as the diagnostic column instead)."""


class _MujocoClock(Builtin):
    """The built-in law at MuJoCo's own clock: t = the sum of tick·D timesteps, added one at
    a time as mj_step adds them to data.time."""

    def reset(self, seed):
        super().reset(seed)
        self._k, self._t = 0, 0.0

    def step(self, obs):
        D = int(round(self.spec.period_s / self.spec.timestep_s))
        while self._k < obs.tick * D:
            self._t += self.spec.timestep_s
            self._k += 1
        return super().step(type(obs)(tick=obs.tick, t=self._t, q=obs.q, dq=obs.dq,
                                      wrench=obs.wrench, tau_applied=obs.tau_applied))  # fmt: skip


_RUNS: dict[tuple, object] = {}


def _pair(method: str, *extra: str, controller=None, params=(), run=()):
    """(built-in run, contract run) of the scenario of BASE, the method and extra (the
    built-in one cached); params: more [control.params] overrides, run: overrides of the
    contract run's own scenario."""
    over = [*BASE, f'control.method="{method}"', *extra]
    key = tuple(over)
    if key not in _RUNS:
        _RUNS[key] = run_mujoco(load_scenario(overrides=over))
    scn = load_scenario(overrides=[*over, REF, f'control.params.method="{method}"', *params,
                                   *run])  # fmt: skip
    return _RUNS[key], run_contract(scn, controller=controller)


def _same_samples(rb, rc, atol: float, rtol: float = 0.0) -> None:
    assert rb.completed and rc.completed, (rb.error, rc.error)
    np.testing.assert_array_equal(rc.t, rb.t)
    np.testing.assert_allclose(rc.tau, rb.tau, rtol=rtol, atol=atol)  # N m, applied torques
    np.testing.assert_allclose(rc.q, rb.q, rtol=0, atol=atol)  # rad (m for x_p, y_p)
    np.testing.assert_allclose(rc.dq, rb.dq, rtol=0, atol=1e3 * atol)
    # the law's own F0 and neighbourhood, as the controller's diagnostics
    np.testing.assert_allclose(rc.extra["diag_F0"], rb.F0, rtol=0, atol=1e3 * atol)  # N
    np.testing.assert_array_equal(rc.in_window, rb.in_window)


def _same_summary(rb, rc, rtol: float, asc: bool = True) -> None:
    """asc: also the ASC measure and crossings (both runs watch the same set)."""
    sb, sc = rb.summary(), rc.summary()
    for k in ("energy_J", "net_work_J", "energy_abs_net_power_J"):
        assert sc[k] == pytest.approx(sb[k], rel=rtol, abs=0), k
    for k in PEAKS:
        b, c = sb[k], sc[k]
        if isinstance(b, dict):
            assert b.keys() == c.keys()
            for j in b:
                assert c[j] == pytest.approx(b[j], rel=rtol, abs=0), (k, j)
        else:
            assert c == pytest.approx(b, rel=rtol, abs=0), k
    # the weld violation (~1e-8) and the ASC measure at its minimum: round-off of q
    keys = ["max_weld_violation_m", "max_weld_violation_rad"] + ["min_abs_asc_measure"] * asc
    for k in keys:
        assert sc[k] == pytest.approx(sb[k], rel=0, abs=0 if rtol == 0 else 1e-12), k
    assert sc["controller_ticks"] == sb["law_calls"] == 1001  # 1 s at 1 kHz, both ends
    if asc:
        assert len(sb["asc_crossings"]) == 1
        assert [c["t_s"] for c in sc["asc_crossings"]] == pytest.approx(
            [c["t_s"] for c in sb["asc_crossings"]], rel=0, abs=0 if rtol == 0 else 1e-9)


LQR = ('control.lqr_reference="consistent"',)
SWITCH = ('control.switch_sets=["L1-L2-R3"]',)
CASES = {
    "paper": ("paper", (), (), ()),
    "consistent": ("consistent", (), (), ()),
    "lqr": ("lqr", LQR, ('control.params.lqr_reference="consistent"',), ()),
    # the law's torques on the union L1 L2 R1 R3 of its sets: the run's motors hold it
    "switch": ("switch", SWITCH, ('control.params.switch_sets=["L1-L2-R3"]',
                                  'control.params.actuated=["L1", "L2", "R1"]'),
               ('control.actuated=["L1", "L2", "R1", "R3"]', 'control.method="none"')),
    "paper-encoder-difference": ("paper", SENSORS, (), ()),
}
"""name: (method, overrides of both runs, [control.params] of the contract run, overrides of
the contract run's scenario)."""


@pytest.mark.parametrize("name, rtol", [("paper", 0.0), ("lqr", 0.0), ("consistent", 1e-10)])
def test_builtin_as_a_contract_controller_equals_the_builtin_run(name, rtol):
    """At 1 kHz the contract loop (its own time t = i · period_s) against the built-in clock:
    every sample to 1e-9 (N m, rad), the energies and peaks to 1e-9 relative. "consistent"
    (measured: 1.1e-9 N m on its 51.7 N m peak at the crossing) also takes 1e-10 relative on
    the torques. Not here: encoders (measured: torques equal to 7e-14 N m, q to 4e-8 rad: a
    deviation below one count, 1e-4 rad, is not fed back, and the chain under held torques
    drifts apart exponentially from 1e-13 at 0.6 s; the bit-for-bit test below)."""
    method, extra, params, run = CASES[name]
    rb, rc = _pair(method, *extra, params=params, run=run)
    _same_samples(rb, rc, atol=1e-9, rtol=rtol)
    _same_summary(rb, rc, rtol=1e-9)
    assert not np.array_equal(rc.tau, rb.tau)  # t differs in its last bits (module text)


@pytest.mark.parametrize("name", list(CASES))
def test_builtin_at_mujocos_clock_is_the_builtin_run_bit_for_bit(name):
    """At MuJoCo's time the contract run is the built-in run exactly: every sample, the
    energies, the peaks, the crossings; for "paper", "consistent", "lqr" (on the consistent
    reference), "switch" (its union of sets on the run's motors), and "paper" with
    65536-count encoders and difference velocities (both loops read R1-R3 through the same
    sensor rule)."""
    method, extra, params, run = CASES[name]
    rb, rc = _pair(method, *extra, controller=_MujocoClock, params=params, run=run)
    assert rc.joints == rb.joints
    _same_samples(rb, rc, atol=0.0)
    # "switch": the contract run watches the ASC of its motors' set (the union, redundant:
    # none), the built-in run the nominal set's
    _same_summary(rb, rc, rtol=0.0, asc=name != "switch")


def test_the_two_sensor_readers_agree_on_the_right_arm():
    """measure (3 joints, the built-in clock) and measure_joints (n joints, the contract)
    give R1-R3 the same reading for the same noise values, with encoders, difference rates
    and the low-pass filter; only their noise tables are laid out differently (6 columns:
    R1-R3 angles, rates; 12 columns: all six angles, then rates), so with noise the two
    loops draw other numbers from the same seed."""
    from controller.params import SensorParams
    from controller.realtime.sensors import measure, measure_joints, noise_table, sensor_params

    sens = SensorParams(encoder_counts=4096, velocity="difference", velocity_filter_hz=50.0,
                        position_noise_rad=1e-3, velocity_noise_rad_s=1e-2, seed=3)  # fmt: skip
    p = sensor_params(sens, 1000.0)
    n6 = noise_table(sens, 50)
    n12 = np.zeros((50, 12))
    n12[:, 3:6], n12[:, 9:12] = n6[:, 0:3], n6[:, 3:6]  # R1-R3 of all six joints
    st3, st6 = np.zeros(7), np.zeros(19)
    out3, q6, dq6 = np.zeros(6), np.zeros(6), np.zeros(6)
    rng = np.random.default_rng(0)
    for k in range(50):
        q, dq = rng.normal(0.0, 1.0, 6), rng.normal(0.0, 1.0, 6)
        measure(k, *q[3:6], *dq[3:6], p, st3, n6, out3)
        measure_joints(k, q, dq, p, st6, n12, q6, dq6)
        np.testing.assert_array_equal(q6[3:6], out3[:3])
        np.testing.assert_array_equal(dq6[3:6], out3[3:])
    assert np.all(np.abs(out3[:3] - q[3:6]) <= np.pi / 4096 + 5e-3)  # rounding plus noise


def test_spec_params_set_the_law_and_bad_keys_are_one_clear_line():
    """The rebuilt scenario holds the run's model, motion and motors and the params' control
    keys; a loop key, a foreign section or an unknown key is refused with its name."""
    scn = load_scenario(overrides=["control.kp=30", "system.m3=0.7",
                                   "trajectory.duration=4.0"])  # fmt: skip
    spec = make_spec(scn)
    law = law_scenario(spec, {"method": "none", "kd": 7.0, "sim.plan_timestep": 0.002})
    assert (law.system, law.trajectory) == (scn.system, scn.trajectory)
    assert (law.control.method, law.control.kd, law.control.kp) == ("none", 7.0, 100.0)
    assert law.control.actuated == scn.control.actuated and law.sim.plan_timestep == 0.002
    with pytest.raises(ControllerLoadError, match="'rate_hz' is a key of the run's loop"):
        law_scenario(spec, {"rate_hz": 100.0})
    with pytest.raises(ControllerLoadError, match="'system.m3'"):
        law_scenario(spec, {"system.m3": 1.0})
    with pytest.raises(ScenarioError, match="nonsense"):
        law_scenario(spec, {"nonsense": 1.0})
    with pytest.raises(ControllerLoadError, match="give it once"):
        builtin("paper", kp=10.0)(make_spec(load_scenario(overrides=["control.params.kp=20"])))


def test_builtin_factory_fixes_the_method_and_its_keys():
    """builtin("none", kp=..., kd=...) evaluates the plain PD law with those keys: its torques
    off the plan equal those of make_law on the scenario loaded with the same keys."""
    from controller.contract import Observation
    from controller.methods import make_law

    dur = "trajectory.duration=2.0"
    spec = make_spec(load_scenario(overrides=[dur]))
    ctl = builtin("none", kp=40.0, kd=9.0)(spec)
    ctl.reset(0)
    law = make_law(load_scenario(overrides=[dur, 'control.method="none"', "control.kp=40",
                                            "control.kd=9"]))  # fmt: skip
    plan = spec.plan(1.0)
    q, dq = plan["q"] + 0.002, plan["dq"] - 0.02  # off the plan: the gains matter
    obs = Observation(tick=1000, t=1.0, q=q, dq=dq, wrench=np.zeros(6),
                      tau_applied=np.zeros(3))  # fmt: skip
    tau, diag = ctl.step(obs)
    ref = law.evaluate(1.0, q[3:6], dq[3:6])
    np.testing.assert_allclose(tau, ref.tau, rtol=1e-10, atol=1e-12)  # N m
    assert diag == {"F0": pytest.approx(ref.F0, rel=1e-10), "active": 0.0}
    default = make_law(load_scenario(overrides=[dur, 'control.method="none"']))
    assert np.abs(default.evaluate(1.0, q[3:6], dq[3:6]).tau - tau).max() > 1e-3  # kp matters
