"""A real controller (issue 14.2, 14.3): clock, zero-order hold, delay, sensors, saturation,
and the state window.

References: an independent stepping loop (the law once per step, held over the RK4 stages),
the Python law against the compiled kernel on the same clock, the sensor model against its
closed form and sample statistics, MuJoCo's own actuator clamp.
"""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest

from controller.law import ASCLaw
from controller.params import Scenario, SensorParams
from controller.realtime import sensors as S
from controller.realtime.clock import Clock, applied_tick
from controller.scenario import load_scenario, scenario_to_toml
from experiments.sim.model import build_model, home_state, set_state
from experiments.sim.simulate import run_mujoco


def _scn(*sets: str, duration: float = 1.0) -> Scenario:
    base = replace(Scenario(), trajectory=replace(Scenario().trajectory, duration=duration))
    return load_scenario(scenario_to_toml(base), "<test>", list(sets))


def test_rate_of_one_tick_per_step_is_the_zero_order_hold_of_that_step():
    """rate_hz = 1/timestep: the law once per step at the step's start state, its torques
    held over the four RK4 stages; the reference is a plain loop with no control callback."""
    scn = _scn("control.rate_hz=4000", duration=0.3)
    r = run_mujoco(scn, record_dt=scn.sim.timestep)
    m = build_model(scn)
    d = mujoco.MjData(m)
    q0, dq0 = home_state(scn)
    set_state(m, d, q0, dq0)
    law = ASCLaw(scn)
    act = [m.actuator(j).id for j in law.S.joints]
    ref = []
    mujoco.set_mjcb_control(None)
    for _ in range(r.t.size - 1):
        d.ctrl[act] = law.evaluate(d.time, d.qpos[3:6].copy(), d.qvel[3:6].copy()).tau
        ref.append(d.qpos.copy())
        mujoco.mj_step(m, d)
    ref.append(d.qpos.copy())
    np.testing.assert_allclose(np.array(ref)[:, :9], r.q, rtol=0, atol=1e-13)  # the kernel
    cont = run_mujoco(_scn(duration=0.3), record_dt=scn.sim.timestep)
    assert 1e-9 < np.abs(cont.q - r.q).max() < 1e-4  # rad: close to, not equal to, continuous


@pytest.mark.parametrize("sets", [
    ["control.rate_hz=1000"],
    ["control.rate_hz=250", "control.delay_s=0.002"],
    ["control.rate_hz=1000", "sensors.encoder_counts=65536", 'sensors.velocity="difference"',
     "sensors.velocity_filter_hz=200", "sensors.position_noise_rad=1e-4", "sensors.seed=3"],
    ["control.rate_hz=1000", "plant.torque_limit=5.0", "plant.m3=0.66"],
], ids=["1kHz", "250Hz-delay", "sensors", "saturated"])  # fmt: skip
def test_compiled_controller_equals_the_python_law_on_the_same_clock(sets):
    scn = _scn(*sets, duration=3.3)
    a = run_mujoco(scn)
    b = run_mujoco(scn, fast=False)
    assert a.completed == b.completed and a.error == b.error
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-10)
    np.testing.assert_allclose(a.tau, b.tau, rtol=1e-9, atol=1e-9)
    sa, sb = a.summary(), b.summary()
    for k in ("max_abs_torque_Nm", "saturated_fraction", "max_abs_commanded_torque_Nm"):
        for j in sa[k]:
            assert sa[k][j] == pytest.approx(sb[k][j], rel=1e-9, abs=1e-12), (k, j)
    assert sa["law_calls"] == sb["law_calls"]
    if a.completed:
        assert sa["law_calls"] == Clock.of(scn).n_ticks(13200)


def test_the_delayed_command_of_the_right_tick_is_applied():
    """delay 2 ms at 1 kHz: the torque applied at step k is the command of tick (k - 8) // 4
    (the first tick's before any delayed command arrives)."""
    scn = _scn("control.rate_hz=1000", "control.delay_s=0.002", duration=0.1)
    law = ASCLaw(scn)
    r = run_mujoco(scn, law, record_dt=scn.sim.timestep)
    cmd = {}  # tick -> commanded torque, from the law at the tick's state (exact sensors)
    for k in range(0, r.t.size, 4):
        cmd[k // 4] = law.evaluate(r.t[k], r.q[k, 3:6], r.dq[k, 3:6]).tau
    for k in range(r.t.size - 1):
        np.testing.assert_allclose(r.tau[k], cmd[applied_tick(k, 8, 4)], rtol=1e-12, atol=1e-12)
    assert applied_tick(7, 8, 4) == 0 and applied_tick(8, 8, 4) == 0 and applied_tick(12, 8, 4) == 1


def test_encoder_rounding_and_noise_statistics():
    rng = np.random.default_rng(5)
    counts = 4096
    sp = S.sensor_params(SensorParams(encoder_counts=counts), 1000.0)
    st, out = np.zeros(S.S_SIZE), np.zeros(6)
    delta = 2 * np.pi / counts
    for th in rng.uniform(-4, 4, (200, 3)):
        S.measure(0, *th, 0.1, 0.2, 0.3, sp, st, np.zeros((1, 6)), out)
        assert np.all(np.abs(out[:3] - th) <= delta / 2 + 1e-15)
        np.testing.assert_allclose(out[:3] / delta, np.round(out[:3] / delta), atol=1e-9)
    sens = SensorParams(position_noise_rad=2e-3, velocity_noise_rad_s=0.05, seed=11)
    n = 20000
    table = S.noise_table(sens, n)
    assert table.shape == (n, 6)
    np.testing.assert_array_equal(table, S.noise_table(sens, n))  # seeded: the same draws
    sd = table.std(axis=0)
    np.testing.assert_allclose(sd, [2e-3] * 3 + [0.05] * 3, rtol=0.03)  # 5 sigma of sd/sqrt(2n)
    assert np.all(np.abs(table.mean(axis=0)) < 5 * sd / np.sqrt(n))
    c = np.corrcoef(table.T)
    assert np.abs(c - np.eye(6)).max() < 5 / np.sqrt(n)  # independent channels
    other = S.noise_table(replace(sens, seed=12), n)
    assert not np.array_equal(table, other)


def test_difference_velocity_and_the_low_pass():
    """A ramp θ = 0.5 t read at 100 Hz: the difference gives 0.5 rad/s from the second tick;
    a velocity step through the filter reaches 1 - exp(-2π f_c k / rate) of it."""
    rate = 100.0
    sp = S.sensor_params(SensorParams(velocity="difference"), rate)
    st, out = np.zeros(S.S_SIZE), np.zeros(6)
    nz = np.zeros((10, 6))
    got = []
    for k in range(5):
        S.measure(k, 0.5 * k / rate, 0.0, 0.0, 9.0, 0.0, 0.0, sp, st, nz, out)
        got.append(out[3])
    assert got[0] == 9.0  # the first tick: the true rate
    np.testing.assert_allclose(got[1:], 0.5, rtol=1e-12)
    fc = 5.0
    sp = S.sensor_params(SensorParams(velocity_filter_hz=fc), rate)
    st[:] = 0.0
    S.measure(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, sp, st, nz, out)
    ys = []
    for k in range(1, 6):
        S.measure(k, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, sp, st, nz, out)
        ys.append(out[3])
    want = 1 - np.exp(-2 * np.pi * fc / rate * np.arange(1, 6))
    np.testing.assert_allclose(ys, want, rtol=1e-12)


def test_motor_forces_never_exceed_the_torque_limit():
    """A limit of 6 N m, under the ideal peak of L1 (19 N m): the applied torque never
    exceeds it, MuJoCo clamps its own actuator force there too, and the summary counts the
    time at the limit."""
    lim = 6.0
    scn = _scn(f"plant.torque_limit={lim}", duration=3.3)
    r = run_mujoco(scn, record_dt=scn.sim.timestep)
    assert np.abs(r.tau).max() <= lim
    s = r.summary()
    assert s["max_abs_commanded_torque_Nm"]["L1"] > lim >= s["max_abs_torque_Nm"]["L1"]
    assert 0.0 < s["saturated_fraction"]["L1"] < 0.2
    hit = np.isclose(np.abs(r.tau[:, 0]), lim, rtol=0, atol=1e-12)
    assert s["saturated_fraction"]["L1"] == pytest.approx(hit.mean(), abs=0.01)
    m = build_model(scn)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    d.ctrl[:] = [50.0, -50.0, 50.0]
    mujoco.mj_forward(m, d)
    np.testing.assert_array_equal(d.actuator_force, [lim, -lim, lim])


@pytest.mark.parametrize("where", ["system", "plant"])
def test_the_state_window_covers_the_actual_crossing(where):
    """I3 = 0.05 kg m² (in the law's model, or only in the plant): the sag moves the actual
    crossing to about 3.34 s, after the time window, and the run fails there. With the state
    window every crossing the chain makes is covered (with I3 in the model the chain does not
    cross at all: the window keeps it off the ASC, min |s| 0.034). Whether the paper's method
    then completes is a finding (docs/robustness.md: it does not), not asserted here."""
    time_w = run_mujoco(_scn(f"{where}.I3=0.05", duration=4.0))
    assert not time_w.completed and "outside the neighbourhood" in time_w.error
    state_w = run_mujoco(_scn(f"{where}.I3=0.05", 'control.window="state"', duration=4.0))
    s = state_w.summary()
    assert all(c["covered"] for c in s["asc_crossings"]), s["asc_crossings"]
    assert "crossed the ASC" not in (state_w.error or "")
    if where == "plant":
        (c,) = s["asc_crossings"]
        assert 3.2 < c["t_s"] < 3.5
    else:
        assert s["asc_crossings"] == [] and 0.01 < s["min_abs_asc_measure"] < 0.1
    assert np.any(state_w.in_window) and not state_w.in_window[0]
