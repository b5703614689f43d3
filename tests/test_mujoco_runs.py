"""MuJoCo as the judge of the analytic law: closed-loop runs of the paper scenario.

Settings are the measured weld/integrator choice of experiments/sim/model.py (MEASURED_SIM).
"""

from __future__ import annotations

import numpy as np
import pytest

from controller.law import ASCLaw
from controller.params import ControlParams, Scenario
from controller.planner import planned_asc_times, simulate
from experiments.sim.model import MEASURED_SIM
from experiments.sim.simulate import run_mujoco


def _scn(**control) -> Scenario:
    return Scenario(sim=MEASURED_SIM, control=ControlParams(**control))


def test_before_the_asc_mujoco_follows_the_plan_and_the_wrist_forces():
    r = run_mujoco(_scn(method="none"), t_end=2.5)
    assert r.completed, r.error
    s = r.summary()
    assert s["max_path_deviation_m"] < 1e-5  # m (measured 6.8e-9)
    assert s["max_weld_violation_m"] < 1e-6 and s["max_weld_violation_rad"] < 1e-6
    assert s["wrist_force_max_rel_error"] < 1e-3  # measured ~2e-6


def test_open_loop_analytic_torques_keep_the_plan_for_one_second():
    """No PD: the torques of the planned motion as a function of time only."""
    scn = _scn(method="none")
    law = ASCLaw(scn)

    def open_loop(t, thR, dthR):
        q, dq, _ = law.plan.joints(np.asarray(t))
        return law.evaluate(t, q[3:6], dq[3:6])

    r = run_mujoco(scn, law, t_end=1.0, source=open_loop)
    assert r.completed, r.error
    assert r.summary()["max_path_deviation_m"] < 1e-4  # m


@pytest.fixture(scope="module")
def paper_runs():
    scn = _scn()
    return run_mujoco(scn), simulate(Scenario(control=scn.control))


def test_paper_run_in_mujoco_passes_the_asc_with_bounded_torques(paper_runs):
    r, _ = paper_runs
    assert r.completed, r.error
    s = r.summary()
    assert max(s["max_abs_torque_Nm"].values()) < 25.0  # N m; measured 19.13 (README)
    assert s["max_abs_F0_N"] <= 50.0 * 1.05
    assert s["max_weld_violation_m"] < 1e-6 and s["max_weld_violation_rad"] < 1e-6
    assert s["wrist_force_max_rel_error"] < 1e-3


def test_mujoco_confirms_the_analytic_modified_motion(paper_runs):
    """The large sag of the paper's method is physics, not an artefact of the planner."""
    r, a = paper_runs
    idx = np.searchsorted(a.t, r.t - 1e-9)
    ok = idx < len(a.t)
    dP = np.hypot(*(r.q[ok, 6:8] - a.q[idx[ok], 6:8]).T)
    assert dP.max() < 1e-3  # m, against a peak deviation of 0.25 m; measured 2e-4
    assert r.summary()["energy_J"] == pytest.approx(a.summary()["energy_J"], rel=2e-3)
    dev_mj, dev_plan = (x.summary()["max_path_deviation_m"] for x in (r, a))
    assert dev_mj == pytest.approx(dev_plan, rel=1e-2)


def test_without_the_method_required_torques_grow_like_one_over_distance():
    scn = _scn(method="none")
    t_asc = planned_asc_times(scn)["L1-L2-R1"][0]
    r = run_mujoco(scn, t_end=t_asc - 0.002)
    d = t_asc - r.t
    peak = np.abs(r.tau).max(axis=1)
    at = [np.argmin(np.abs(d - dd)) for dd in (0.1, 0.02, 0.005, 0.002)]
    p = peak[at]
    assert np.all(np.diff(p) > 0)
    assert p[-1] > 20 * p[0]
    # peak |tau| · distance tends to a constant: 1/d growth, not a finite bump
    np.testing.assert_allclose(p[1:] * d[at][1:], p[-1] * d[at][-1], rtol=0.25)


def test_a_failing_run_reports_mujocos_warning_in_its_error_not_on_stdout(capfd):
    """F0* = 20 N: the bounded wrist force cannot hold the object, the left arm is driven to
    the edge of its workspace with huge torques; MuJoCo flags the control (mjWARN_BADCTRL)
    and the law then finds arm L out of reach. The run stops with completed = false, the
    time and MuJoCo's own warning text; MuJoCo prints nothing itself."""
    r = run_mujoco(_scn(F0_max=20.0), t_end=2.95)
    out, err = capfd.readouterr()
    assert not r.completed
    assert "arm L is out of reach at t = 2.87" in r.error, r.error
    assert "MuJoCo warned first: Nan, Inf or huge value in CTRL" in r.error, r.error
    assert "WARNING" not in out and "WARNING" not in err


def test_a_crossing_of_the_asc_outside_the_window_is_a_failed_run():
    """With I3 = 0.05 kg m² (6x the paper's) the sag delays the chain's actual crossing of
    sin θ3R = 0 to 3.34 s, after the threshold window (2.84-3.24 s, placed on the planned
    motion) has closed: the torques spike to ~3e3 N m. The run must not count as completed.
    Reference for the time: the sign change of sin θ3R itself in a run that is not stopped,
    sampled at every step (the monitor uses the triangle of the passive joints instead)."""
    from dataclasses import replace

    scn = _scn()
    scn = replace(scn, system=replace(scn.system, I3=0.05))
    free = ASCLaw(scn)
    free.asc_verdict = False  # the same run, not stopped at the crossing
    ref = run_mujoco(scn, free, record_dt=scn.sim.timestep, t_end=3.5)
    s3 = np.sin(ref.q[:, 5])
    k = np.flatnonzero(np.sign(s3[1:]) != np.sign(s3[:-1]))
    assert len(k) == 1 and not ref.in_window[k[0]] and not ref.in_window[k[0] + 1]
    t_lo, t_hi = ref.t[k[0]], ref.t[k[0] + 1]
    for r in (run_mujoco(scn), simulate(scn)):
        assert not r.completed
        assert "crossed the ASC of L1-L2-R1 at t = 3.34" in r.error, r.error
        t_c = float(r.error.split(" at t = ")[1].split(" s")[0])
        crossings = r.summary()["asc_crossings"]
        assert crossings[-1]["covered"] is False
        if "MuJoCo" in r.error:  # the same simulation: between the two steps, 4 decimals
            assert t_lo - 5e-5 <= t_c <= t_hi + 5e-5
            assert t_lo <= crossings[-1]["t_s"] <= t_hi
        else:  # the analytic planner (1 ms RK4) agrees with MuJoCo's crossing to 1 ms
            assert abs(crossings[-1]["t_s"] - t_lo) < 1e-3


def test_wrist_force_error_is_meaningful_when_the_forces_pass_near_zero():
    """g = 0: the wrist forces are only inertial, at most 4 mN on this motion; MuJoCo's
    absolute wrist-force error stays at the soft-weld level (measured 4.7e-5 N), while a
    relative error is ill-posed there (0.3 even with the 1 % floor)."""
    from dataclasses import replace

    from controller.params import TrajectoryParams

    scn = _scn(method="none")
    scn = replace(scn, system=replace(scn.system, g=0.0), trajectory=TrajectoryParams(duration=2.5))
    r = run_mujoco(scn)
    assert r.completed, r.error
    s = r.summary()
    assert s["wrist_force_max_abs_error_N"] < 1e-4  # N, measured 4.7e-5
    assert np.abs(r.lam).max() < 0.01  # N: the premise, forces of a few mN
