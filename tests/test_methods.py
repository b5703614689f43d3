"""The other ASC remedies (controller/methods.py) and ``asc-testbed compare``, judged in MuJoCo.

The motion is the paper scenario started 2.5 s later along its own path (start + 2.5 v), so
the L1-L2-R1 ASC comes at 0.538 s; 1.4 s covers the switch to another set (0.23 s), the ASC
and the return to the nominal set (1.22 s). One compare() call makes the seven MuJoCo runs
(every method) that most tests read (module fixture).
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from controller.actuation import ActuationSet, selection_matrix, solve_torques
from controller.dynamics import bias, constraint_jacobian, mass_matrix
from controller.errors import ActuationError, ScenarioError
from controller.f0 import h0_coefficients
from controller.law import PAPER_SET
from controller.methods.redundant import RedundantLaw
from controller.methods.switching import SwitchLaw
from controller.params import PAPER_START, TrajectoryParams
from controller.scenario import load_scenario
from controller.trajectory import PlannedMotion
from experiments.cli import main
from experiments.commands.compare import COLUMNS, METHODS, compare

V = np.array(TrajectoryParams().velocity)
START = [round(float(x), 12) for x in np.array(PAPER_START) + 2.5 * V]
BASE = [f"trajectory.start={START}", "trajectory.duration=1.4"]
T_ASC = 3.038030983 - 2.5  # s, the paper motion's ASC (tests/test_asc.py) shifted


def scenario(*sets: str):
    return load_scenario(None, "test", [*BASE, *sets])


@pytest.fixture(scope="module")
def cmp(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    rows, results, skipped = compare(scenario(), out, record=True)
    return out, rows, results, skipped


# --- compare ----------------------------------------------------------------------------


def test_compare_writes_the_table_with_the_exact_columns(cmp):
    out, rows, results, skipped = cmp
    assert skipped == {}
    with (out / "compare.csv").open() as f:
        reader = csv.reader(f)
        assert tuple(next(reader)) == COLUMNS == (
            "method", "completed", "energy_J", "max_abs_torque_Nm", "max_path_deviation_m",
            "rms_path_deviation_m", "max_abs_F0_N", "checks_passed",
        )  # fmt: skip
        body = list(reader)
    assert [r[0] for r in body] == list(METHODS)
    # every method completes but "none" (it crosses the ASC); "pd", the baseline, never reaches it
    assert [r[1] for r in body] == ["true", "false", "true", "true", "true", "true", "true", "true"]
    assert [r[7] for r in body] == ["true", "false", "true", "true", "true", "true", "true", "true"]
    for m in METHODS:  # one complete run folder and recording per method
        assert json.loads((out / m / "summary.json").read_text())["method"] == m
        assert (out / m / "timeseries.csv").stat().st_size > 0
        assert (out / m / "recording.rrd").stat().st_size > 0
    assert (out / "compare.png").stat().st_size > 10_000
    # csv numbers are the runs' own (energy from the summary, peak over the joints)
    s = results["paper"].summary()
    assert float(body[0][2]) == s["energy_J"]
    assert float(body[0][3]) == max(s["max_abs_torque_Nm"].values())


def test_none_fails_at_the_asc_with_unbounded_torques(cmp):
    r = cmp[2]["none"]
    assert not r.completed and "ASC of L1-L2-R1 at t = 0.5380 s" in r.error
    assert np.abs(r.tau).max() > 1e3  # N m (measured 1.5e5: grows like 1/(t_asc - t))


@pytest.mark.parametrize(
    "method, bound",  # N m; measured 19.1, 2.1, 3.6, 45.7, 6.52, 6.52
    [("paper", 25.0), ("redundant", 4.0), ("switch", 6.0), ("consistent", 60.0),
     ("optimal", 7.0), ("lqr", 7.0)],
)
def test_each_method_passes_the_asc_with_bounded_torques_in_mujoco(cmp, method, bound):
    r = cmp[2][method]
    assert r.completed, r.error
    assert r.t[-1] == pytest.approx(1.4) and r.t[0] < T_ASC < r.t[-1]
    tau = np.abs(r.tau).max(axis=1)
    assert np.all(np.isfinite(tau)) and tau.max() < bound
    near = np.abs(r.t - T_ASC) < 0.01  # no spike at the crossing: smooth to 1 ms samples
    assert np.abs(np.diff(r.tau[near], axis=0)).max() < 2.0  # N m per ms (none: 1e5)
    assert r.summary()["max_weld_violation_m"] < 1e-6


def test_redundant_and_switch_follow_the_plan_exactly(cmp):
    """No deviation: MuJoCo, driven by their torques, stays on the planned path."""
    for m in ("redundant", "switch"):
        s = cmp[2][m].summary()
        assert s["max_path_deviation_m"] < 1e-6, m  # m (measured 2e-9, 1e-8)
        assert s["wrist_force_max_rel_error"] < 1e-3, m  # MuJoCo's wrist sensors vs λ


# --- redundant --------------------------------------------------------------------------


def _kkt_min_norm(sys, S, q, dq, ddq, w):
    """Reference: min Σ w τ² s.t. (*) by the KKT system (independent of solve_torques)."""
    b = mass_matrix(sys, q) @ ddq + bias(sys, q, dq)
    A = np.hstack([selection_matrix(S), constraint_jacobian(sys, q).T])
    n, m = len(S.joints), A.shape[1]
    H = np.zeros((m, m))
    H[:n, :n] = np.diag(w)
    K = np.block([[H, A.T], [A, np.zeros((9, 9))]])
    # λ is not penalised: H is singular there, so solve by least squares (exact: A has rank 9)
    x = np.linalg.lstsq(K, np.concatenate([np.zeros(m), b]), rcond=None)[0]
    return x[:n]


def test_redundant_torques_are_the_weighted_minimum_norm_solution(cmp):
    r = cmp[2]["redundant"]
    S = r.actuation
    assert len(S.joints) == 4  # nominal + the best-conditioned extra joint
    sys = r.scenario.system
    w_all = (1.0, 4.0, 1.0, 0.25, 2.0, 0.5)
    actuated = "control.actuated=" + json.dumps(list(S.joints))
    scn = scenario("control.method=redundant", actuated, f"control.torque_weights={list(w_all)}")
    law = RedundantLaw(scn)
    w = law.torque_weights
    for k in np.linspace(0, len(r.t) - 1, 7).astype(int):  # includes samples at the ASC
        out = law.evaluate(r.t[k], r.q[k, 3:6], r.dq[k, 3:6])
        ref = _kkt_min_norm(sys, S, out.q, out.dq, out.ddq, w)
        np.testing.assert_allclose(out.tau, ref, atol=1e-9, rtol=1e-9)
        b = mass_matrix(sys, out.q) @ out.ddq + bias(sys, out.q, out.dq)
        res = selection_matrix(S) @ out.tau + constraint_jacobian(sys, out.q).T @ out.lam - b
        assert np.abs(res).max() < 1e-9  # the equations of motion (*) hold
        tau1, _ = solve_torques(sys, S, out.q, out.dq, out.ddq)  # unweighted
        assert w @ out.tau**2 <= w @ tau1**2 + 1e-12
        assert np.abs(out.tau - tau1).max() > 1e-3  # the weights matter (not a no-op)


def test_redundant_needs_four_joints():
    with pytest.raises(ScenarioError, match="'redundant' needs 4-6 actuated joints"):
        scenario("control.method=redundant")


# --- switch -----------------------------------------------------------------------------


def test_switch_events_hysteresis_and_torque_jumps(cmp):
    r = cmp[2]["switch"]
    s = r.summary()
    off, on = s["switch_thresholds"]
    ev = s["switch_events"]
    assert [(e["from"], e["to"]) for e in ev] == [
        ("L1-L2-R1", s["sets_used"][1]), (s["sets_used"][1], "L1-L2-R1"),
    ]  # fmt: skip
    leave, back = ev
    assert leave["c_from"] < off <= on <= leave["c_to"]  # left below c_off, taken above c_on
    assert back["c_to"] > on  # back when the nominal set is well-conditioned again
    assert leave["t_s"] < T_ASC < back["t_s"]
    assert back["t_s"] - leave["t_s"] > 0.5  # s (measured 0.997): no chattering
    # the per-sample column agrees with the events
    act = r.extra["active_set"]
    assert set(act[r.t < leave["t_s"] - 1e-3]) == {"L1-L2-R1"}
    assert set(act[(r.t > leave["t_s"] + 1e-3) & (r.t < back["t_s"] - 1e-3)]) == {leave["to"]}
    assert set(act[r.t > back["t_s"] + 1e-3]) == {"L1-L2-R1"}
    # reported jump = jump between the samples around the switch (1 ms apart, smooth otherwise)
    joints = r.actuation.joints
    for e in ev:
        k = int(np.searchsorted(r.t, e["t_s"]))
        d = r.tau[k] - r.tau[k - 1]
        jump = np.array([e["torque_jump_Nm"][j] for j in joints])
        assert np.abs(jump).max() > 0.5  # N m (measured 3.6 at the first switch)
        np.testing.assert_allclose(d, jump, atol=0.05)  # N m
    # torques only on the active set's joints
    for k in (0, int(np.searchsorted(r.t, T_ASC))):
        passive = [i for i, j in enumerate(joints) if j not in act[k].split("-")]
        assert np.all(r.tau[k, passive] == 0.0)


class _ScriptedSwitch(SwitchLaw):
    """c of the nominal set from a script (a noisy dip below c_off), others fixed at 0.05."""

    def __init__(self, scn, c_nominal):
        super().__init__(scn)
        self.c_nominal = c_nominal
        self._t = 0.0

    def conditioning(self, S, q):
        return float(self.c_nominal(self._t)) if S == self.nominal else 0.05

    def evaluate(self, t, thR, dthR):
        self._t = t
        return super().evaluate(t, thR, dthR)


def test_switch_hysteresis_does_not_chatter_on_a_noisy_measure():
    scn = scenario("control.method=switch", 'control.switch_sets=["L1-L2-R3"]')
    rng = np.random.default_rng(1)
    t = np.linspace(0.0, 1.0, 2001)
    dip = 0.03 - 0.025 * np.exp(-(((t - 0.5) / 0.15) ** 2))  # min 0.005 at 0.5 s
    noisy = dip + rng.normal(0.0, 0.002, t.size)  # crosses c_off = 0.01 many times
    assert np.count_nonzero(np.diff(np.sign(noisy - 0.01))) > 10
    law = _ScriptedSwitch(scn, lambda tt: np.interp(tt, t, noisy))
    plan = PlannedMotion(scn.system, scn.trajectory)
    for tt in t:
        q, dq, _ = plan.joints(np.asarray(tt))
        law.evaluate(float(tt), q[3:6], dq[3:6])
    assert [(e["from"], e["to"]) for e in law.events] == [
        ("L1-L2-R1", "L1-L2-R3"), ("L1-L2-R3", "L1-L2-R1"),
    ]  # fmt: skip
    assert law.events[0]["c_from"] < 0.01 and law.events[1]["c_to"] > 0.02


def test_switch_without_a_good_candidate_stops_with_a_clear_error():
    scn = scenario("control.method=switch", "control.switch_thresholds=[0.01, 0.5]")
    law = SwitchLaw(scn)
    q, dq, _ = PlannedMotion(scn.system, scn.trajectory).joints(np.asarray(0.4))
    with pytest.raises(ActuationError, match="no candidate set has c >= c_on = 0.5"):
        law.evaluate(0.4, q[3:6], dq[3:6])


# --- consistent -------------------------------------------------------------------------


def test_consistent_plan_meets_eq49_at_the_asc_and_its_torques_stay_finite():
    from controller.methods.consistent import ConsistentLaw

    scn = scenario("control.method=consistent")
    law = ConsistentLaw(scn)
    (info,) = law.info
    base = PlannedMotion(scn.system, scn.trajectory)
    t_c = info["t_asc_s"]
    assert t_c == pytest.approx(T_ASC, abs=1e-6)
    q, dq, ddq = law.plan.joints(np.array(t_c))
    K, K0, z = h0_coefficients(scn.system, q, dq)
    assert abs(float(K @ ddq[3:6] + K0)) < 1e-10  # N m² (uncorrected: 0.388)
    assert abs(info["H0_uncorrected_at_asc"]) > 0.3
    # θ3R (hence z and the crossing) is the planned one; the rest returns to the plan at the edges
    t = np.linspace(t_c - 2 * info["halfwidth_s"], t_c + 2 * info["halfwidth_s"], 801)
    qc, dqc, ddqc = law.plan.joints(t)
    qs = base.joints(t)[0]
    np.testing.assert_allclose(qc[:, 5], qs[:, 5], atol=1e-12)
    outside = np.abs(t - t_c) >= info["halfwidth_s"]
    np.testing.assert_allclose(qc[outside], qs[outside], atol=1e-12)
    # C2: velocities and accelerations are the derivatives of the corrected path
    h = t[1] - t[0]
    np.testing.assert_allclose(np.gradient(qc[:, 3:5], h, axis=0)[2:-2], dqc[2:-2, 3:5], atol=2e-3)
    np.testing.assert_allclose(np.gradient(dqc[:, 3:5], h, axis=0)[2:-2], ddqc[2:-2, 3:5], atol=0.5)
    # planned deviation as asked; F0 of the closed-form estimate 2.53 |H| / (a2 a3 |ż| W)
    assert info["planned_max_path_deviation_m"] == pytest.approx(0.02, rel=1e-5)
    zdot = abs(np.cos(qs[400, 5]) * base.joints(np.array(t_c))[1][5])
    est = 2.53 * abs(info["H0_uncorrected_at_asc"]) / (0.2 * 0.4 * zdot * info["halfwidth_s"])
    assert info["planned_max_abs_F0_N"] == pytest.approx(est, rel=0.25)  # measured 304 N
    # the general 9x9 solve (independent of eq. 49) is finite through the crossing on the
    # corrected plan and grows like 1/ε on the uncorrected one
    peaks = {}
    for name, plan in (("corrected", law.plan), ("plan", base)):
        peaks[name] = []
        for eps in (1e-3, 1e-5):
            qq, dd, aa = plan.joints(np.array(t_c + eps))
            peaks[name].append(np.abs(solve_torques(scn.system, PAPER_SET, qq, dd, aa)[0]).max())
    assert peaks["corrected"][1] < 1.1 * peaks["corrected"][0]  # measured: equal to 1e-3
    assert peaks["plan"][1] > 50 * peaks["plan"][0]  # ε 100x smaller: 1/ε growth


def test_consistent_run_tracks_the_corrected_plan_in_mujoco(cmp):
    r = cmp[2]["consistent"]
    (info,) = r.summary()["consistent_corrections"]
    # the deviation is the planned one (sampled at 1 ms), not a sag
    assert r.summary()["max_path_deviation_m"] == pytest.approx(0.02, rel=0.01)  # measured 0.99
    from controller.methods.consistent import ConsistentLaw

    qc = ConsistentLaw(r.scenario).plan.joints(r.t)[0]
    assert np.abs(r.q[:, 6:8] - qc[:, 6:8]).max() < 1e-5  # m: tracks the corrected plan
    assert not np.any(np.abs(r.F0) >= r.summary()["guard_F0_N"])  # the guard never clips
    assert np.abs(r.alpha_hat).max() < 1e-9
    assert np.abs(r.F0).max() < 1.05 * info["planned_max_abs_F0_N"]


def test_consistent_needs_the_paper_set_and_room_for_its_window():
    with pytest.raises(ScenarioError, match="'consistent' uses eq. 49, derived for L1-L2-R1"):
        scenario("control.method=consistent", 'control.actuated=["L1","L2","R2"]')
    from controller.methods.consistent import ConsistentLaw

    with pytest.raises(ScenarioError, match="consistent correction at the ASC t = 0.5380 s"):
        ConsistentLaw(scenario("control.method=consistent", "control.consistent_deviation=1.0"))


# --- CLI --------------------------------------------------------------------------------


def test_cli_compare_runs_a_subset_and_rejects_bad_input(tmp_path, capsys):
    rc = main(["compare", *sum((["--set", s] for s in BASE[:1]), []), "--set",
               "trajectory.duration=0.2", "--methods", "paper,switch", "--no-record",
               "--quiet", "--out", str(tmp_path)])  # fmt: skip
    assert rc == 0
    lines = (tmp_path / "compare.csv").read_text().splitlines()
    assert lines[0] == ",".join(COLUMNS)
    assert [x.split(",")[0] for x in lines[1:]] == ["paper", "switch"]
    assert "switch" in capsys.readouterr().out
    assert main(["compare", "--methods", "paper,bogus", "--out", str(tmp_path)]) == 2
    assert "unknown method 'bogus'" in capsys.readouterr().err
    assert main(["compare", "--redundant-set", "L1-L2-R1", "--out", str(tmp_path)]) == 2


def test_actuation_sets_of_the_methods_are_validated():
    with pytest.raises(ScenarioError, match="switch_thresholds must satisfy 0 < c_off < c_on < 1"):
        scenario("control.method=switch", "control.switch_thresholds=[0.3, 0.2]")
    with pytest.raises(ScenarioError, match="has 4 joints; candidates are non-redundant"):
        scenario("control.method=switch", 'control.switch_sets=["L1-L2-R1-R2"]')
    law = SwitchLaw(scenario("control.method=switch"))  # "all": the other 19 sets
    assert len(law.candidates) == 19 and law.S == ActuationSet(("L1", "L2", "L3", "R1", "R2", "R3"))
    law = SwitchLaw(scenario("control.method=switch", 'control.switch_sets=["L1-L2-R3"]'))
    assert law.S.name == "L1-L2-R1-R3"  # motors and torque columns: the union
