"""Methods "optimal" (collocation passage) and "lqr" (time-varying LQR), and the reduced
dynamics in θR they share (controller/reduced.py, controller/methods/optimal.py, lqr.py).

References: the full 9x9 KKT solves of controller.dynamics / controller.actuation, CasADi's
automatic derivatives of the symbolic model, scipy's algebraic Riccati solver, a discrete
finite-horizon Riccati recursion, numerical integration of the passage (scipy), eq. 49
(controller.f0) and MuJoCo. Passages are solved into the session's temporary cache
(tests/conftest.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import solve_continuous_are
from scipy.optimize import brentq

from controller.actuation import ActuationSet, solve_torques
from controller.asc import asc_sine
from controller.dynamics import bias, constraint_bias, constraint_jacobian, mass_matrix
from controller.errors import KinematicsError, ScenarioError
from controller.f0 import h0_coefficients
from controller.kinematics import right_arm_to_chain
from controller.methods import make_law
from controller.methods.lqr import linearise, riccati_gains
from controller.methods.optimal import _symbolic, passages
from controller.planner import planned_asc_times
from controller.reduced import forward_dynamics, inverse_dynamics, reduced_dynamics
from controller.scenario import load_scenario
from controller.trajectory import PlannedMotion
from experiments.sim.simulate import run_mujoco
from tests.conftest import from_time

BEYOND = ["trajectory.velocity=[0.03, 0.025, 0.04]", "trajectory.duration=8.0", "system.m3=0.9",
          "system.I3=0.01", "system.m1=0.7"]  # fmt: skip
"""Another motion (slower, other direction), other masses and object inertia."""
SHORT = ["trajectory.duration=4.0"]
"""The paper motion up to 4 s: its ASC at 3.038 s and the whole window [2.538, 3.538] s."""
TIGHT = ["control.optimal_deviation=0.01", "control.optimal_orientation_deviation=0.03",
         "control.optimal_half_width=0.3"]  # fmt: skip
"""A tighter, shorter passage, whose unconstrained peak torque (8.49 N m) is inside the window."""
PAPER, L1R1R2 = ActuationSet(("L1", "L2", "R1")), ActuationSet(("L1", "R1", "R2"))


def scenario(*sets: str):
    return load_scenario("", "test", list(sets))


def _set(S: ActuationSet) -> str:
    return "control.actuated=" + str(list(S.joints)).replace("'", '"')


def _near_plan(sc, n: int, seed: int):
    """n (θR, θ̇R) near the plan at random times, seeded."""
    rng = np.random.default_rng(seed)
    plan = PlannedMotion(sc.system, sc.trajectory)
    q, dq, _ = plan.joints(rng.uniform(0.0, sc.trajectory.duration, n))
    return q[:, 3:6] + rng.normal(0, 0.01, (n, 3)), dq[:, 3:6] + rng.normal(0, 0.1, (n, 3))


# --- reduced dynamics ------------------------------------------------------------------------


@pytest.mark.parametrize("S", [PAPER, L1R1R2, ActuationSet(("L3", "R2", "R3"))], ids=str)
def test_reduced_dynamics_equal_the_full_kkt_solves(S):
    sc = scenario(*BEYOND)
    sys = sc.system
    th, dth = _near_plan(sc, 20, 1)
    tau = np.random.default_rng(2).normal(0, 3.0, (20, 3))
    Mr, _, _ = reduced_dynamics(sys, S, th, dth, 1)
    np.testing.assert_allclose(Mr, np.swapaxes(Mr, -1, -2), atol=1e-14)
    assert np.all(np.linalg.eigvalsh(Mr) > 0.0)
    dd = forward_dynamics(sys, S, th, dth, tau, 1)
    for i in range(20):
        q, dq, _ = right_arm_to_chain(sys, th[i], dth[i], np.zeros(3), 1)
        Phi = constraint_jacobian(sys, q)
        K = np.block([[mass_matrix(sys, q), -Phi.T], [Phi, np.zeros((6, 6))]])
        B = np.zeros((9, 3))
        B[list(S.indices), range(3)] = 1.0
        ref = np.linalg.solve(K, np.r_[B @ tau[i] - bias(sys, q, dq),
                                       -constraint_bias(sys, q, dq)])  # fmt: skip
        np.testing.assert_allclose(dd[i], ref[3:6], rtol=1e-9, atol=1e-9)
        q, dq, ddq = right_arm_to_chain(sys, th[i], dth[i], dd[i], 1)
        tau_ref, _ = solve_torques(sys, S, q, dq, ddq)
        inv = inverse_dynamics(sys, S, th[i], dth[i], dd[i], 1)
        np.testing.assert_allclose(inv, tau_ref, rtol=1e-8, atol=1e-9)
        np.testing.assert_allclose(inv, tau[i], rtol=1e-8, atol=1e-9)


def test_B_r_is_singular_where_the_asc_measure_vanishes():
    sc = scenario()
    sys, plan = sc.system, PlannedMotion(sc.system, sc.trajectory)

    def det(t):
        q, dq, _ = plan.joints(np.asarray(t))
        return float(np.linalg.det(reduced_dynamics(sys, PAPER, q[3:6], dq[3:6], 1)[2]))

    t_c = planned_asc_times(sc, (PAPER,))[PAPER.name][0]
    t_det = brentq(det, t_c - 0.05, t_c + 0.05, xtol=1e-13)
    assert t_det == pytest.approx(t_c, abs=1e-8)  # s (asc_sine's crossing, planner.py)
    assert abs(det(1.0)) > 1e-3  # regular away from it


# --- the optimal passage ---------------------------------------------------------------------


def _fine(p, n=2001):
    return np.linspace(p.t0, p.t1, n)


@pytest.mark.parametrize("extra", [[], BEYOND, [_set(L1R1R2), *from_time(1.2)]],
                         ids=["paper", "beyond", "L1-R1-R2"])  # fmt: skip
def test_passage_meets_the_dynamics_the_joins_and_the_deviation_bounds(extra):
    """L1-R1-R2 on the paper motion from 1.2 s (its ASC at 0.624 s): the passage of
    tests/test_compiled_methods.py's optimal_L1-R1-R2 and lqr_L1-R1-R2, solved once."""
    sc = scenario('control.method="optimal"', *extra)
    S, sys = ActuationSet(tuple(sc.control.actuated)), sc.system
    (p,) = passages(sc, S)
    assert p.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")  # IPOPT tol 1e-10 / 1e-8
    np.testing.assert_allclose(forward_dynamics(sys, S, p.X[:, :3], p.X[:, 3:], p.U, 1), p.A,
                               atol=1e-8)  # rad/s²: the dynamics at every node; fmt: skip
    plan = PlannedMotion(sys, sc.trajectory)
    q, dq, ddq = plan.joints(np.array([p.t0, p.t1]))
    for k, i in ((0, 0), (1, -1)):  # C2 joins: θR, θ̇R, θ̈R equal the plan's
        np.testing.assert_allclose(p.X[i], np.r_[q[k, 3:6], dq[k, 3:6]], atol=1e-9)
        np.testing.assert_allclose(p.A[i], ddq[k, 3:6], atol=1e-8)
    dev, dev_b = [], []
    for t in _fine(p):
        th, v, a, _ = p.sample(t)
        qq = right_arm_to_chain(sys, th, v, a, 1)[0]
        pose = plan.pose(np.asarray(t))[0]
        dev.append(math.hypot(qq[6] - pose[0], qq[7] - pose[1]))
        dev_b.append(abs(math.remainder(qq[8] - pose[2], 2 * math.pi)))
    # bounds hold at the collocation points; between them the cubic overshoots by < 0.5 %
    # (measured 0.03 % and 0.33 % on the paper scenario)
    assert max(dev) <= 0.02 * 1.005 and max(dev_b) <= 0.05 * 1.005
    assert max(dev) >= 0.02 * 0.999  # the bound is active: the passage uses its room


def test_collocation_defect_shrinks_faster_than_the_square_of_the_step():
    sys = scenario().system
    worst = {}
    for N in (30, 60):
        sc = scenario('control.method="optimal"', f"control.optimal_nodes={N}")
        (p,) = passages(sc, PAPER)
        errs = []
        for k in range(N):  # integrate the dynamics with the passage's torques over each step
            def rhs(t, x, p=p):
                u = p.sample(t)[3]
                return np.r_[x[3:], forward_dynamics(sys, PAPER, x[None, :3], x[None, 3:],
                                                     u[None], 1)[0]]  # fmt: skip

            # DOP853 (8th order): the same end states as RK45 at these tolerances (to 1e-11
            # rad/s) in 40 % of RK45's right-hand sides, each a 0.65 ms numpy solve
            sol = solve_ivp(rhs, (p.t[k], p.t[k + 1]), p.X[k], method="DOP853", rtol=1e-11,
                            atol=1e-12)  # fmt: skip
            errs.append(np.abs(sol.y[:, -1] - p.X[k + 1]).max())
        worst[N] = max(errs)
    assert worst[60] < 0.02  # rad/s (measured 4.0e-3; 7.0e-2 with 30 nodes)
    assert worst[30] / worst[60] > 4.0  # Hermite-Simpson: local error O(h³) or better


def test_H0_vanishes_at_the_passages_own_asc_crossing():
    """Eq. 49 at the crossing: with the passage's finite torques the regular dynamics give
    H0 = 0 (to rounding); the reference's interpolated θ̈R (what the law feeds forward) meets
    it to 0.5 % of |K0| (0.06 % with 60 nodes), while the plan's H0 at its crossing is of the
    order of K0."""
    sc = scenario('control.method="optimal"')
    sys = sc.system
    (p,) = passages(sc, PAPER)

    def s(t):
        th = p.sample(t)[0]
        return float(asc_sine(sys, PAPER, right_arm_to_chain(sys, th, th * 0, th * 0, 1)[0]))

    ts = _fine(p)
    vals = np.array([s(t) for t in ts])
    i = np.nonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0]
    assert len(i) == 1
    t_c = brentq(s, ts[i[0]], ts[i[0] + 1], xtol=1e-14)
    th, v, a, u = p.sample(t_c)
    q, dq, _ = right_arm_to_chain(sys, th, v, a, 1)
    K, K0, z = h0_coefficients(sys, q, dq)
    assert abs(float(z)) < 1e-12
    a_dyn = forward_dynamics(sys, PAPER, th[None], v[None], u[None], 1)[0]
    assert abs(float(K @ a_dyn + K0)) < 1e-10  # N m²
    assert abs(float(K @ a + K0)) < 5e-3 * abs(float(K0))  # measured 0.06 %
    plan = PlannedMotion(sys, sc.trajectory)
    t_plan = planned_asc_times(sc, (PAPER,))[PAPER.name][0]
    qp, dqp, ddqp = plan.joints(np.asarray(t_plan))
    Kp, K0p, _ = h0_coefficients(sys, qp, dqp)
    assert abs(float(Kp @ ddqp[3:6] + K0p)) > 0.1 * abs(float(K0))  # the plan violates eq. 49


def test_torque_limit_is_planned_for_and_holds_in_mujoco_within_one_percent():
    free = scenario('control.method="optimal"', *TIGHT, *SHORT)
    (unlimited,) = passages(free, PAPER)  # no motor limit: the same solve as solve_passage's
    assert unlimited.max_abs_torque_Nm > 8.0  # N m (8.49)       (cached between make tests)
    sc = scenario('control.method="optimal"', *TIGHT, *SHORT, "plant.torque_limit=7.5")
    (p,) = passages(sc, PAPER)
    u = np.array([p.sample(t)[3] for t in _fine(p)])
    assert np.abs(u).max() <= 7.5 * (1 + 1e-6)  # between the points too (Bernstein hull)
    assert np.abs(u).max() >= 7.5 * (1 - 1e-6)  # and it binds
    s = run_mujoco(sc).summary()
    assert s["completed"], s["error"]
    cmd = max(s["max_abs_commanded_torque_Nm"].values())
    assert cmd <= 7.5 * 1.01  # N m, over every law call (measured 7.533, 0.45 %)
    assert s["asc_crossings"] and all(c["covered"] for c in s["asc_crossings"])


def _reference_peak(law) -> float:
    """Largest |τ*| of the law's reference on a 1 ms grid: the passage's torques in the
    windows, the inverse dynamics of the plan (the law at the plan's state) outside."""
    T = law.scenario.trajectory.duration
    peak = 0.0
    for t in np.arange(0.0, T, 1e-3):
        p = law.plan.passage_at(t)
        if p is not None:
            peak = max(peak, float(np.abs(p.sample(t)[3]).max()))
        else:
            q, dq, _ = law.plan.joints(np.asarray(t))
            law.reset()
            peak = max(peak, float(np.abs(law.evaluate(t, q[3:6], dq[3:6]).tau).max()))
    return peak


@pytest.mark.parametrize(("method", "extra"), [
    ("optimal", SHORT), ("lqr", SHORT), ("optimal", [_set(L1R1R2), *from_time(1.2)]),
    ("lqr", BEYOND[:1] + BEYOND[2:] + ["trajectory.duration=4.5"]),
], ids=["optimal-paper", "lqr-paper", "optimal-L1-R1-R2", "lqr-beyond"])  # fmt: skip
def test_both_methods_pass_the_asc_in_mujoco_with_the_reference_torques(method, extra):
    sc = scenario(f'control.method="{method}"', *extra)
    law = make_law(sc)
    bound = _reference_peak(law.reference_law if method == "lqr" else law)
    s = run_mujoco(sc, law=law).summary()
    assert s["completed"], s["error"]
    assert s["asc_crossings"], "the motion must cross the set's ASC"
    peak = max(s["max_abs_commanded_torque_Nm"].values())
    assert peak <= 1.02 * bound  # N m over every law call (measured within 0.03-0.3 %)
    assert s["max_weld_violation_m"] < 1e-6


# --- lqr ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def lqr_law():
    return make_law(scenario('control.method="lqr"', *SHORT))


def test_linearisation_equals_casadi_derivatives_of_the_symbolic_model(lqr_law):
    import casadi as ca

    law = lqr_law
    F = _symbolic(law.sys, PAPER, 1)
    th, dth, tau = ca.SX.sym("th", 3), ca.SX.sym("dth", 3), ca.SX.sym("tau", 3)
    dd = F(th, dth, tau)[0]
    jac = ca.Function("lin", [th, dth, tau], [ca.jacobian(dd, ca.vertcat(th, dth)),
                                               ca.jacobian(dd, tau)])  # fmt: skip
    idx = [500, 2900, 3038, 3300]  # ms: before, in the window, at the plan's ASC, after
    A, B = linearise(law.sys, PAPER, 1, law.x_ref[idx], law.tau_ref[idx])
    for n, i in enumerate(idx):
        x, u = law.x_ref[i], law.tau_ref[i]
        Ax, Bu = (np.asarray(m) for m in jac(x[:3], x[3:], u))
        np.testing.assert_allclose(A[n, 3:], Ax, rtol=1e-6, atol=1e-6 * np.abs(Ax).max())
        np.testing.assert_allclose(B[n, 3:], Bu, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(A[n, :3], np.c_[np.zeros((3, 3)), np.eye(3)], atol=0)


@pytest.mark.parametrize("i", [500, 3300], ids=["t=0.5", "t=3.3"])
def test_gains_at_a_frozen_instant_converge_to_the_algebraic_riccati_solution(lqr_law, i):
    law = lqr_law
    A, B = linearise(law.sys, PAPER, 1, law.x_ref[[i]], law.tau_ref[[i]])
    t = np.linspace(0.0, 20.0, 2001)
    K, P = riccati_gains(t, np.repeat(A, len(t), 0), np.repeat(B, len(t), 0), law.Q, law.Rw,
                         P_T=np.zeros((6, 6)))  # fmt: skip
    P_are = solve_continuous_are(A[0], B[0], law.Q, law.Rw)
    np.testing.assert_allclose(P[0], P_are, rtol=1e-5, atol=1e-8 * np.abs(P_are).max())
    np.testing.assert_allclose(K[0], np.linalg.solve(law.Rw, B[0].T @ P_are), rtol=1e-5,
                               atol=1e-6 * np.abs(K[0]).max())  # fmt: skip
    assert np.all(np.linalg.eigvals(A[0] - B[0] @ K[0]).real < 0.0)  # the loop is stable


def test_time_varying_gains_match_a_discrete_finite_horizon_recursion(lqr_law):
    """Over the 0.2 s around the passage's crossing (B_r singular at one instant): the
    continuous gains (backward ODE) against the discrete Riccati recursion of the Euler
    discretisation, whose gains converge to them at first order in the step."""
    law = lqr_law
    lo, hi = 3150, 3351  # ms
    t = law.t_grid[lo:hi]
    A, B = linearise(law.sys, PAPER, 1, law.x_ref[lo:hi], law.tau_ref[lo:hi])
    P_T = solve_continuous_are(A[-1], B[-1], law.Q, law.Rw)
    K, _ = riccati_gains(t, A, B, law.Q, law.Rw, P_T=P_T)
    err = []
    for sub in (4, 8):  # discrete steps per grid step: 0.25 ms, 0.125 ms
        dt = (t[1] - t[0]) / sub
        P = P_T.copy()
        Kd = np.empty_like(K)
        Kd[-1] = np.linalg.solve(law.Rw, B[-1].T @ P)
        for k in range(len(t) - 2, -1, -1):
            for j in range(sub - 1, -1, -1):
                w = j / sub
                Ad = np.eye(6) + dt * ((1 - w) * A[k] + w * A[k + 1])
                Bd = dt * ((1 - w) * B[k] + w * B[k + 1])
                G = np.linalg.solve(law.Rw * dt + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
                P = law.Q * dt + Ad.T @ P @ (Ad - Bd @ G)
            Kd[k] = G
        err.append(np.abs(Kd - K).max() / np.abs(K).max())
    assert err[1] < 1e-2  # relative (measured 9.0e-3 at 0.25 ms, 4.5e-3 at 0.125 ms)
    assert 1.6 < err[0] / err[1] < 2.5  # first order: halving the step halves the error


def test_compiled_lqr_step_equals_the_numpy_route(lqr_law):
    law = lqr_law
    if law._fast is None:
        pytest.skip("numba not installed")
    rng = np.random.default_rng(3)
    for t in rng.uniform(0.0, 4.0, 40):
        k = int(t / 1e-3)
        th = law.x_ref[k, :3] + rng.normal(0, 0.02, 3)
        dth = law.x_ref[k, 3:] + rng.normal(0, 0.2, 3)
        try:
            b = law.evaluate_reference(t, th, dth)
        except KinematicsError:  # arm L out of reach: the compiled route raises it too
            with pytest.raises(KinematicsError):
                law.evaluate(t, th, dth)
            continue
        a = law.evaluate(t, th, dth)
        for x, y in ((a.tau, b.tau), (a.lam, b.lam), (a.ddq, b.ddq), (a.q, b.q)):
            np.testing.assert_allclose(x, y, rtol=1e-10, atol=1e-10)
        assert a.F0 == pytest.approx(b.F0, rel=1e-10, abs=1e-10)


# --- input and cache -------------------------------------------------------------------------


def test_bad_input_gets_a_clear_error():
    with pytest.raises(ScenarioError, match="3 joints|3-joint|three"):
        make_law(scenario('control.method="optimal"',
                          'control.actuated=["L1","L2","R1","R2"]'))  # fmt: skip
    with pytest.raises(ScenarioError, match="lqr_reference"):
        scenario('control.method="lqr"', 'control.lqr_reference="consistent"', _set(L1R1R2))
    with pytest.raises(ScenarioError, match=r"plan needs \|τ_L1\| = 2.7 N m > the limit 1 N m "
                       r"at t = 2.5380 s.*widen control.optimal_half_width"):  # fmt: skip
        make_law(scenario('control.method="optimal"', *SHORT, "plant.torque_limit=1.0"))


def test_passages_are_cached_by_what_they_depend_on():
    sc = scenario('control.method="optimal"', *SHORT)
    (p1,) = passages(sc, PAPER)
    (p2,) = passages(sc, PAPER)  # from the cache
    np.testing.assert_array_equal(p1.X, p2.X)
    assert p2.solve_s == p1.solve_s  # the stored solve, not a new one
    (p4,) = passages(scenario('control.method="optimal"', "trajectory.duration=3.6"), PAPER)
    assert p4.t1 == p1.t1 and p4.solve_s == p1.solve_s  # a shorter run, the same window: hit
    (p3,) = passages(scenario('control.method="optimal"', *SHORT,
                              "control.optimal_deviation=0.015"), PAPER)  # fmt: skip
    assert p3.max_deviation_m == pytest.approx(0.015, rel=1e-3)


def test_lqr_gains_are_cached_by_what_they_depend_on(monkeypatch, tmp_path):
    """The second law of the same scenario loads τ* and K (identical, no Riccati solve); the
    plant (not the law's model) does not enter the key; the weights do. In a cache folder of
    its own (the session's may hold any of these gains already: make test keeps them)."""
    import controller.methods.lqr as lqr_mod

    monkeypatch.setenv("ASC_TESTBED_CACHE", str(tmp_path / "cache"))

    sc = scenario('control.method="lqr"', 'control.lqr_reference="consistent"', *SHORT)
    a = make_law(sc)
    calls = []
    monkeypatch.setattr(lqr_mod, "riccati_gains",
                        lambda *x, **k: calls.append(1) or riccati_gains(*x, **k))  # fmt: skip
    b = make_law(sc)
    assert calls == []  # from the cache
    np.testing.assert_array_equal(a.K, b.K)
    np.testing.assert_array_equal(a.tau_ref, b.tau_ref)
    make_law(scenario('control.method="lqr"', 'control.lqr_reference="consistent"', *SHORT,
                      "plant.m3=0.66"))  # fmt: skip
    assert calls == []  # another plant, the same law
    c = make_law(scenario('control.method="lqr"', 'control.lqr_reference="consistent"', *SHORT,
                          "control.lqr_weights=[100.0, 1.0, 1.0]"))  # fmt: skip
    assert calls == [1] and not np.allclose(c.K, a.K, rtol=1e-3)


def test_plan_reports_the_passage_it_follows(tmp_path, capsys):
    from experiments.cli import main

    assert main(["plan", "--set", 'control.method="optimal"', *sum((["--set", s] for s in SHORT),
                 []), "--out", str(tmp_path / "p"), "--no-record"]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "optimal passage [2.538, 3.538] s: Solve" in out, out  # _Succeeded or d_To_Accept...
    assert "IPOPT iterations" in out and "planned peak |τ|" in out
