"""asc-testbed sets and asc-testbed map (issue 15.3-15.4).

References: the crossings of a set against its own bisection-free sign test on a fine grid of
the plan (controller.asc.asc_sine, a different measure from the determinant the planner
refines); the conditioning against a direct SVD; the map's loci against the exact ASC
measure at their vertices and the plan's crossings; MuJoCo outcomes against the physics
(the paper's method passes, none fails, a set without crossings passes with none).
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from controller.actuation import NONREDUNDANT_SETS, ActuationSet
from controller.asc import asc_sine, reachable, workspace_sine
from controller.conditioning import scaled_system_matrix
from controller.params import Scenario
from controller.scenario import load_scenario
from controller.trajectory import PlannedMotion
from experiments.cli import main
from experiments.commands.maps import elbow_variants, set_map
from experiments.commands.sets import REDUNDANT_SETS, plan_runs, survey

BEYOND = ["trajectory.velocity=[0.03, 0.025, 0.04]", "trajectory.duration=8.0", "system.m3=0.9"]


def test_survey_crossings_and_conditioning_against_independent_measures():
    scn = load_scenario("", "beyond", BEYOND)
    info = survey(scn, NONREDUNDANT_SETS)
    plan = PlannedMotion(scn.system, scn.trajectory)
    t = np.arange(0.0, scn.trajectory.duration, 1e-3)
    q = plan.joints(t)[0]
    for S in NONREDUNDANT_SETS:
        s = asc_sine(scn.system, S, q)
        flips = t[1:][np.sign(s[1:]) != np.sign(s[:-1])]
        got = info[S.name]["asc_times_s"]
        assert len(got) == len(flips), S.name
        np.testing.assert_allclose(got, flips, atol=2e-3)  # s: the grid of the sign test
        sv = np.linalg.svd(scaled_system_matrix(scn.system, S, q), compute_uv=False)
        fine = sv[:, 8] / sv[:, 0]  # c_S on the 1 ms grid, by a direct SVD
        c = info[S.name]["min_conditioning"]
        assert fine.min() - 1e-12 <= c <= fine.min() + 0.05 * (fine.max() - fine.min())
        if got:  # at a crossing the 9x9 matrix is singular: c → 0 on the survey's grid
            assert c < 0.01, (S.name, c)
    assert len(REDUNDANT_SETS) == 22 and all(S.redundant for S in REDUNDANT_SETS)
    redundant = survey(scn, REDUNDANT_SETS[:3])
    assert all(v["asc_times_s"] == [] and v["min_conditioning"] > 0.0
               for v in redundant.values())  # fmt: skip


def test_plan_runs_uses_none_where_a_set_crosses_no_asc():
    scn = Scenario()
    sets = tuple(ActuationSet.parse(s) for s in ("L1-L2-R1", "L1-L2-L3", "L1-L2-R1-R2"))
    info = survey(scn, sets)
    runs = plan_runs(scn, sets, ("paper",), info)
    got = {r.params["set"]: r.params["method"] for r in runs}
    assert got == {"L1-L2-R1": "paper", "L1-L2-L3": "none", "L1-L2-R1-R2": "redundant"}
    assert [r.scenario.control.actuated for r in runs] == [S.joints for S in sets]


def test_sets_command_ranks_the_mujoco_runs(tmp_path, capsys):
    out = tmp_path / "sets"
    rc = main(["sets", "--sets", "L1-L2-L3,L1-R1-R2,L2-L3-R1", "--methods", "paper,none",
               "--out", str(out), "--no-record", "--quiet", "--workers", "1"])  # fmt: skip
    assert rc == 0
    printed = capsys.readouterr().out
    assert "rank" in printed and "L1-R1-R2" in printed
    rows = list(csv.DictReader((out / "sets.csv").open()))
    assert list(rows[0]) == ["set", "asc_times_s", "min_conditioning", "min_conditioning_t_s",
                             "method", "completed", "energy_J", "max_abs_torque_Nm",
                             "max_path_deviation_m", "max_abs_F0_N", "error", "name"]  # fmt: skip
    by = {(r["set"], r["method"]): r for r in rows}
    # L1-L2-L3 crosses nothing: one run, "none", completes; L1-R1-R2: paper passes, none fails
    assert ("L1-L2-L3", "paper") not in by and by[("L1-L2-L3", "none")]["completed"] == "true"
    assert by[("L1-R1-R2", "paper")]["completed"] == "true"
    assert by[("L1-R1-R2", "none")]["completed"] == "false"
    assert "ASC of L1-R1-R2" in by[("L1-R1-R2", "none")]["error"]
    assert float(by[("L1-R1-R2", "paper")]["max_abs_F0_N"]) <= 50.0 * (1 + 1e-6)
    done = [r["completed"] == "true" for r in rows]
    assert done == sorted(done, reverse=True)  # completed first
    tau = [float(r["max_abs_torque_Nm"]) for r in rows if r["completed"] == "true"]
    assert tau == sorted(tau)  # then by peak torque
    assert (out / "sets.png").stat().st_size > 10_000
    assert (out / "runs" / "L1-R1-R2__paper" / "summary.json").exists()
    # --rank-by energy / deviation: the same runs (resumed), another order
    for by, key in (("energy", "energy_J"), ("deviation", "max_path_deviation_m")):
        assert main(["sets", "--sets", "L1-L2-L3,L1-R1-R2,L2-L3-R1", "--methods", "paper,none",
                     "--out", str(out), "--no-record", "--quiet", "--workers", "1",
                     "--rank-by", by, "--no-figures"]) == 0  # fmt: skip
        assert f"ranked by {by}" in capsys.readouterr().out
        rows = list(csv.DictReader((out / "sets.csv").open()))
        vals = [float(r[key]) for r in rows if r["completed"] == "true"]
        assert vals == sorted(vals), by


@pytest.mark.parametrize("args, fragment", [
    (["--methods", "magic"], "--methods: unknown magic"),
    (["--sets", "L1-L1-R1"], "repeated"),
    (["--methods", "consistent"], "--methods: unknown consistent"),
])  # fmt: skip
def test_sets_bad_input_is_one_line(tmp_path, capsys, args, fragment):
    rc = main(["sets", *args, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and fragment in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(("S", "extra"), [("L1-L2-R1", []), ("L1-R1-R3", []),
                                          ("L3-R2-R3", BEYOND), ("L2-R1-R2", [])])  # fmt: skip
def test_map_loci_are_ascs_and_hold_the_crossings(S, extra):
    scn = load_scenario("", "map", extra)
    Sset = ActuationSet.parse(S)
    m = set_map(scn, Sset, n=151)
    c = m["checks"]
    assert c["passed"], c
    assert c["locus_vertices"] > 50
    for lc in m["loci"]:  # the reference: s_S at every drawn vertex, recomputed here
        for ln in lc["lines"]:
            s = workspace_sine(scn.system, Sset, np.column_stack(
                [ln, np.full(len(ln), lc["theta_b"])]), lc["elbows"])  # fmt: skip
            near = np.abs(s) > 1e-6
            assert near.sum() <= c["locus_vertices_coincident"], (S, np.abs(s).max())
    plan = PlannedMotion(scn.system, scn.trajectory)
    for x in c["crossings"]:  # the crossing is on the plan and on the drawn locus
        P = plan.pose(np.array([x["t_s"]]))[0][0]
        assert np.hypot(P[0] - x["x_p"], P[1] - x["y_p"]) <= 1e-12
        assert x["distance_m"] <= 2.0 * c["grid_spacing_m"]


def test_map_sides_of_the_locus_have_opposite_signs():
    """The drawn locus separates s_S > 0 from s_S < 0: points a little to each side of a
    vertex, along the local normal, have opposite signs (a locus drawn in the wrong place,
    e.g. with the wrong elbow sign, fails this)."""
    scn = Scenario()
    S = ActuationSet.parse("L1-L2-R1")
    m = set_map(scn, S, n=151)
    lc = m["loci"][0]
    ln = max(lc["lines"], key=len)
    th = lc["theta_b"]
    k = len(ln) // 2
    tangent = ln[k + 1] - ln[k - 1]
    normal = np.array([-tangent[1], tangent[0]]) / np.linalg.norm(tangent)
    side = [workspace_sine(scn.system, S, np.array([*(ln[k] + d * normal), th]), lc["elbows"])
            for d in (-2e-3, 2e-3)]  # fmt: skip
    assert side[0] * side[1] < 0.0, side


def test_elbow_variants_and_reachability():
    assert elbow_variants(ActuationSet.parse("L1-L2-R1"), (1, 1)) == [(1, 1), (1, -1)]
    assert elbow_variants(ActuationSet.parse("L1-R1-R3"), (1, -1)) == [(1, -1), (-1, -1),
                                                                       (1, 1), (-1, 1)]  # fmt: skip
    assert elbow_variants(ActuationSet.parse("L2-R2-R3"), (1, 1)) == [(1, 1)]
    sys = Scenario().system
    assert reachable(sys, np.array([0.25, 0.1, 0.0]))
    assert not reachable(sys, np.array([2.0, 0.0, 0.0]))
    assert np.isnan(workspace_sine(sys, ActuationSet.parse("L1-L2-R1"),
                                   np.array([2.0, 0.0, 0.0]), (1, 1)))  # fmt: skip


def test_map_command_writes_every_set_and_the_checks(tmp_path, capsys):
    out = tmp_path / "maps"
    rc = main(["map", "--all", "--resolution", "61", "--out", str(out)])
    printed = capsys.readouterr().out
    checks = json.loads((out / "map_checks.json").read_text())
    assert set(checks) == {S.name for S in NONREDUNDANT_SETS}
    assert rc == (0 if all(v["passed"] for v in checks.values()) else 1), printed
    assert rc == 0
    for S in NONREDUNDANT_SETS:
        assert (out / f"map_{S.name}.png").stat().st_size > 5_000
    assert (out / "maps.png").stat().st_size > 50_000
    rc = main(["map", "--actuated", "L1-L2-R1-R2", "--out", str(tmp_path / "x")])
    assert rc == 2 and "redundant set has no ASC" in capsys.readouterr().err
