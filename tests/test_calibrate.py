"""The energy calibration experiment: energy definitions, its helpers, the quick search."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from controller.dynamics import kinetic_energy, potential_energy
from controller.energy import actuator_energy, mechanical_energy_variation
from controller.law import ASCLaw, threshold_windows
from controller.params import SystemParams
from controller.planner import planned_asc_times, simulate
from controller.scenario import load_scenario
from controller.trajectory import PlannedMotion
from experiments.studies import calibrate
from experiments.studies.energy_definitions import INTEGRANDS, definition_names, integrate

BY_NAME = {i.name: i for i in INTEGRANDS}


def _two_joint_profile(n: int = 20001):
    """τ1 = sin t, ω1 = cos t; τ2 = cos t, ω2 = -sin t on [0, 2π]: p1 = -p2 = sin(2t)/2."""
    t = np.linspace(0.0, 2 * np.pi, n)
    tau = np.stack([np.sin(t), np.cos(t)], axis=1)
    omega = np.stack([np.cos(t), -np.sin(t)], axis=1)
    return t, tau, omega


@pytest.mark.parametrize(
    "name, exact",
    [
        ("abs_work", 4.0),  # 2 joints x ∫|sin 2t|/2 dt = 2 x 2
        ("net_work", 0.0),
        ("positive_work", 2.0),  # 2 joints x 1
        ("abs_net_power", 0.0),  # p1 + p2 = 0: the joints exchange all their power
        ("positive_net_power", 0.0),
        ("torque_squared", 2 * np.pi),  # ∫ sin² + cos² dt
        ("torque_impulse", 8.0),  # ∫|sin| + |cos| dt = 4 + 4
    ],
)
def test_integrands_against_closed_form(name, exact):
    t, tau, omega = _two_joint_profile()
    # trapezoid error ~ h² = 1e-7 here; 1e-6 still catches a factor or sign error
    assert integrate(t, tau, omega, BY_NAME[name]) == pytest.approx(exact, abs=1e-6)


def test_integrand_mask_and_one_joint_power_profile():
    t = np.linspace(0.0, 2 * np.pi, 20001)
    tau, omega = np.ones((t.size, 1)), np.sin(t)[:, None]  # p = sin t
    half = t <= np.pi
    assert integrate(t, tau, omega, BY_NAME["net_work"]) == pytest.approx(0.0, abs=1e-9)
    assert integrate(t, tau, omega, BY_NAME["abs_work"]) == pytest.approx(4.0, abs=1e-6)
    assert integrate(t, tau, omega, BY_NAME["positive_work"]) == pytest.approx(2.0, abs=1e-6)
    assert integrate(t, tau, omega, BY_NAME["net_work"], half) == pytest.approx(2.0, abs=1e-6)
    neg = integrate(t, -tau, omega, BY_NAME["positive_work"], half)  # p = -sin t <= 0 there
    assert neg == pytest.approx(0.0, abs=1e-12)


def test_state_window_law_switches_on_the_actual_sin_theta3R():
    scn = load_scenario(None, "<test>", [])
    plan = PlannedMotion(scn.system, scn.trajectory)
    timed = ASCLaw(scn, windows=[(2.84, 3.24)])
    bare = ASCLaw(scn, windows=[])
    for t, eps, inside in ((3.0, 0.0967, True), (2.0, 0.0967, False), (3.0, 0.01, False)):
        q, dq, _ = plan.joints(np.array(t))
        law = calibrate.StateWindowLaw(scn, eps, [(2.84, 3.24)])
        out = law.evaluate(t, q[3:6], dq[3:6])
        assert abs(np.sin(q[5])) < eps if inside else True
        assert out.in_window is inside
        ref = (timed if inside else bare).evaluate(t, q[3:6], dq[3:6])
        np.testing.assert_allclose(out.tau, ref.tau, rtol=1e-12, atol=1e-12)


def test_fit_start_reproduces_the_paper_times_for_another_b2():
    sys_ = SystemParams(b2=0.375 * 0.2)
    start, _, ok = calibrate.fit_start(sys_, 0.0)
    assert ok
    scn = load_scenario(
        None, "<test>", ["system.b2=0.075", f"trajectory.start=[{start[0]},{start[1]},0.0]"]
    )
    # independent path: the law's threshold windows and the ASC crossing search
    ((t0, t1),) = threshold_windows(scn)
    (t_asc,) = planned_asc_times(scn, [ASCLaw(scn).S])["L1-L2-R1"]
    # the paper prints 0.01 s: ±5 ms rounding, +1 ms for the 0.5 ms sampling of the fit
    assert t_asc == pytest.approx(3.04, abs=0.006)
    assert (t0, t1) == pytest.approx((2.84, 3.24), abs=0.006)


def test_wide_threshold_F0_is_the_least_squares_edge_fit():
    scn = load_scenario(None, "<test>", ["sim.plan_timestep=0.005"])
    F = calibrate.wide_threshold_F0(scn, 3.038)

    def err(F0: float) -> float:
        s = load_scenario(None, "<test>", ["sim.plan_timestep=0.005", f"control.F0_max={F0}"])
        ((a, b),) = threshold_windows(s)
        return (a - 2.64) ** 2 + (b - 3.44) ** 2

    assert err(F) < err(F - 0.5) and err(F) < err(F + 0.5)


def test_quick_search_writes_every_combination(tmp_path):
    assert calibrate.main(["--quick", "--out", str(tmp_path)]) == 0
    with (tmp_path / "calibration.csv").open() as f:
        reader = csv.DictReader(f)
        rows = list(reader)
    assert tuple(reader.fieldnames) == calibrate.COLUMNS
    assert len(rows) == 2 * len(calibrate.SCHEMES) * len(definition_names())
    assert (tmp_path / "closest.json").exists()
    # energy balance (independent of the torques): net work = Δ(K + U) between the planned
    # start and end states, since every completed run starts and ends on the plan
    scn = load_scenario(None, "<test>", [])
    q, dq, _ = PlannedMotion(scn.system, scn.trajectory).joints(np.array([0.0, 10.0]))
    e = kinetic_energy(scn.system, q, dq) + potential_energy(scn.system, q)
    net = [
        float(r["E_narrow"])
        for r in rows
        if r["energy_definition"] == "net_work" and r["scheme"] != "eps_state"
    ]
    assert len(net) == 4 and all(math.isfinite(x) for x in net)
    # trapezoid at 2 ms on a 250 mm sag: measured |error| < 1e-3 J; 5e-3 J catches a sign.
    # (eps_state runs switch on the state inside RK4 steps: their balance is off by ~0.05 J.)
    np.testing.assert_allclose(net, e[1] - e[0], atol=5e-3)
    for r in rows:  # the relative errors are against the paper's numbers
        if r["E_narrow"] not in ("", "nan"):
            assert float(r["rel_err_narrow"]) == pytest.approx(
                float(r["E_narrow"]) / 15.579 - 1.0, rel=1e-4, abs=1e-5
            )


def test_mechanical_energy_variation_closed_forms():
    t, tau, omega = _two_joint_profile()
    # the two joints exchange their power: nothing varies, while Σ|τω| counts 4 J
    assert mechanical_energy_variation(t, tau, omega) == pytest.approx(0.0, abs=1e-12)
    assert actuator_energy(t, tau, omega) == pytest.approx(4.0, abs=1e-6)
    # Σp = sin(2t)/2 + 1 > 0: V = net work = 2π
    tau3 = np.column_stack([tau[:, 0], np.ones_like(t)])
    om3 = np.column_stack([omega[:, 0], np.ones_like(t)])
    assert mechanical_energy_variation(t, tau3, om3) == pytest.approx(2 * np.pi, abs=1e-6)
    # Σp = sin t changes sign: V = ∫|sin t| = 4, net work 0
    one = np.ones((t.size, 1))
    assert mechanical_energy_variation(t, one, np.sin(t)[:, None]) == pytest.approx(4.0, abs=1e-6)
    assert mechanical_energy_variation(t[:1], one[:1], one[:1]) == 0.0


def test_mechanical_energy_variation_is_the_total_variation_of_K_plus_U():
    """On the paper run (sag and recovery, many sign changes of d(K+U)/dt), from the torques
    against Σ_k |E_{k+1} − E_k| of E = K + U computed from the states alone."""
    scn = load_scenario(None, "<test>", ["sim.plan_timestep=0.005"])
    r = simulate(scn)
    assert r.completed
    e = kinetic_energy(scn.system, r.q, r.dq) + potential_energy(scn.system, r.q)
    tv = float(np.abs(np.diff(e)).sum())
    # measured relative difference 2.3e-4 at 5 ms (trapezoid vs sampled variation);
    # a factor 2 or a missing abs() is off by > 50 %
    assert mechanical_energy_variation(r.t, r.tau, r.omega()) == pytest.approx(tv, rel=1e-3)


def test_calibrated_choice_reproduces_the_paper_energies():
    """Against the paper's numbers (15.579 J, 13.296 J, wider = less), at a coarser 5 ms step
    than the calibration's 2 ms (measured there: +0.7 %, -0.3 %)."""
    cal = calibrate.CALIBRATED
    assert cal is not None and cal["energy_function"].endswith(".mechanical_energy_variation")
    t0, t1 = cal["wide_window"]
    energies = []
    for extra in ([], [f"control.window=[{t0},{t1}]"]):
        scn = load_scenario(None, "<test>", cal["overrides"] + extra + ["sim.plan_timestep=0.005"])
        r = simulate(scn)
        assert r.completed
        energies.append(mechanical_energy_variation(r.t, r.tau, r.omega()))
    assert energies[0] == pytest.approx(15.579, rel=calibrate.TOLERANCE)
    assert energies[1] == pytest.approx(13.296, rel=calibrate.TOLERANCE)
    assert energies[1] < energies[0]
    # and tighter, as measured: both within 2 % of the paper
    np.testing.assert_allclose(energies, [15.579, 13.296], rtol=0.02)
