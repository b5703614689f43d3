"""plan, sweep, compare, map, recordings and video for a mechanism of system.mjcf
(docs/mechanisms.md), each against an independent reference: the plan's crossings against
``asc`` and its motion against the inverse kinematics of the plan, the model run's work
against MuJoCo's energy, a sweep row against a single ``run``, the recording against
timeseries.csv and route.asc_measure, the map's locus against the five-bar's closed form."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from experiments.cli import main
from experiments.mechanism.model import load_mechanism
from experiments.mechanism.route import Plan, asc_measure, solve_ik

ROOT = Path(__file__).resolve().parents[1]
MJCF = ROOT / "mjcf"

# the five-bar from t = 1 s of examples/five-bar's plan (its crossing at 0.2039 s), the 3-RRR
# from t = 1.2 s of examples/three-rrr's (its crossing at 0.2583 s): short runs
FIVE_BAR = """[system]
mjcf = "{mjcf}/five_bar.xml"
[trajectory]
start = [0.08, 0.10, 0.0]
velocity = [0.02, 0.05, 0.0]
duration = {duration}
[control]
method = "{method}"
F0_max = 20.0
"""
THREE_RRR = """[system]
mjcf = "{mjcf}/three_rrr.xml"
[trajectory]
start = [0.206, 0.13, 0.72]
velocity = [0.005, 0.0, 0.6]
duration = {duration}
[control]
method = "{method}"
F0_max = {F0}
"""


def _scenario(tmp_path: Path, text: str, name: str = "s.toml", **kw) -> Path:
    p = tmp_path / name
    p.write_text(text.format(mjcf=MJCF, **kw))
    return p


def _csv(path: Path) -> dict[str, np.ndarray]:
    with path.open() as f:
        rows = list(csv.reader(f))
    return {h: np.array([float(r[i]) for r in rows[1:]]) for i, h in enumerate(rows[0])}


def _asc_json(capsys, scn: Path) -> list[float]:
    capsys.readouterr()
    assert main(["asc", str(scn), "--json"]) == 0
    return next(iter(json.loads(capsys.readouterr().out).values()))


def test_plan_none_follows_the_plan_and_stops_at_the_asc(tmp_path, capsys):
    """The model run with computed torque is the planned motion: q equals the inverse
    kinematics of the plan, and the crossing that ends it is asc's (to the linear
    interpolation's 1e-6 s)."""
    scn = _scenario(tmp_path, FIVE_BAR, duration=0.3, method="none")
    ref = _asc_json(capsys, scn)
    assert ref == [pytest.approx(0.2039108978, abs=1e-9)]
    out = tmp_path / "plan"
    assert main(["plan", str(scn), "--out", str(out), "--no-record"]) == 1  # none fails
    s = json.loads((out / "summary.json").read_text())
    assert s["kind"] == "model" and not s["completed"] and "crossed the ASC" in s["error"]
    assert s["asc_planned_s"] == pytest.approx(ref, abs=1e-9)
    assert s["asc_crossings_s"] == pytest.approx(ref, abs=1e-6)
    assert s["max_closure_residual"] < 1e-11 and s["max_task_deviation_m"] < 1e-9
    assert s["timestep_s"] == pytest.approx(1e-3, rel=1e-9)
    ts = _csv(out / "timeseries.csv")
    mech = load_mechanism(MJCF / "five_bar.xml")
    plan = Plan((0.08, 0.10), (0.02, 0.05), 0.3)
    data = mujoco.MjData(mech.model)
    q = mech.home
    for k in range(0, len(ts["t"]), 40):
        q = solve_ik(mech, data, plan.target(ts["t"][k]), q)
        got = np.array([ts[f"q_{j}"][k] for j in mech.joints])
        np.testing.assert_allclose(got, q, rtol=0, atol=1e-8)


def test_plan_paper_work_equals_the_energy_change():
    """The paper's method on the model of the 3-RRR through its ASC: the motors' work
    ∫ τ·q̇_A dt equals the change of MuJoCo's kinetic + potential energy (mj_energyPos/Vel:
    the closure forces do no work), F0 stays within F0*, the closure holds."""
    from experiments.mechanism.plan import plan_mechanism

    mech = load_mechanism(MJCF / "three_rrr.xml")
    plan = Plan((0.206, 0.13, 0.72), (0.005, 0.0, 0.6), 0.35)
    run = plan_mechanism(mech, plan, method="paper", F0_max=5.0, dt=1e-3)
    assert run.completed and len(run.crossings) == 1 and run.max_abs_F0 == pytest.approx(5.0)
    assert run.closure.max() < 1e-11 and np.all(np.abs(run.F0) <= 5.0 + 1e-9)
    m = mech.model
    m.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_ENERGY)
    d = mujoco.MjData(m)
    t, q = run.t, run.q
    qd = np.gradient(q, t, axis=0, edge_order=2)
    E = []
    for k in range(len(t)):
        d.qpos[:], d.qvel[:] = q[k], qd[k]
        mujoco.mj_forward(m, d)
        E.append(d.energy[0] + d.energy[1])
    power = np.sum(run.tau * qd[:, mech.dofs(mech.actuated)], axis=1)
    W = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(t))])
    dE = np.array(E) - E[0]
    scale = float(np.max(np.abs(W)))
    assert scale > 1e-3  # the motors do work: the test can see a sign error
    np.testing.assert_allclose(dE, W, rtol=0, atol=2e-4 * scale)
    m.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_ENERGY)


def test_sweep_row_is_a_single_run_and_resumes(tmp_path, capsys):
    """Each row of a mechanism sweep equals `run` of its width (the same numbers: the runs are
    deterministic); a second start runs nothing; windows are refused in one line."""
    from experiments.commands.sweep import run_sweep
    from experiments.commands.sweep_spec import load_sweep

    base = _scenario(tmp_path, THREE_RRR, duration=0.35, method="paper", F0=20.0)
    sw = tmp_path / "sweep.toml"
    sw.write_text(f'[sweep]\nscenario = "{base}"\nF0_max = [5.0, 20.0]\n')
    spec = load_sweep(sw)
    res = run_sweep(spec, tmp_path / "sw", workers=1, record=False, progress=False)
    assert [r["name"] for r in res.rows] == ["F0star_5", "F0star_20"] and res.all_completed
    out = tmp_path / "single"
    assert main(["run", str(base), "--set", "control.F0_max=5.0", "--out", str(out),
                 "--no-record", "-q"]) == 0  # fmt: skip
    s = json.loads((out / "summary.json").read_text())
    # the same resolved scenario: the sweep keeps the base's window (the mechanism's
    # default "force"), as `run` does (it once set "threshold" for every F0* member)
    member = (tmp_path / "sw" / "F0star_5" / "scenario.toml").read_text()
    assert member == (out / "scenario.toml").read_text()
    assert 'window = "force"' in member
    row = res.rows[0]
    assert row["max_abs_torque"] == s["max_abs_torque"]
    assert row["max_abs_F0_N"] == s["max_abs_F0"] == pytest.approx(5.0)
    assert row["max_task_deviation_m"] == s["max_task_deviation_m"]
    assert row["asc_crossings_s"] == s["asc_crossings_s"] and row["n_crossings"] == 1
    for j, v in s["max_abs_torque_per_motor"].items():
        assert row[f"max_abs_torque_{j}"] == v
    # the per-motor peaks: of timeseries.csv's samples, or over every step where the run
    # records them (then their largest is max_abs_torque, and no sample exceeds them)
    from experiments.mechanism.run import MechanismRun

    ts = _csv(out / "timeseries.csv")
    per, ref = s["max_abs_torque_per_motor"], float(np.abs(ts["tau_A1"]).max())
    if "max_abs_torque_joint" in MechanismRun.__dataclass_fields__:
        assert max(per.values()) == s["max_abs_torque"] and per["A1"] >= ref
    else:
        assert per["A1"] == pytest.approx(ref, rel=1e-15)
    # the MuJoCo run meets the ASC where the law's own model does (plan), to 2 ms
    assert main(["plan", str(base), "--set", "control.F0_max=5.0", "--out",
                 str(tmp_path / "p"), "--no-record"]) == 0  # fmt: skip
    p = json.loads((tmp_path / "p" / "summary.json").read_text())
    assert p["asc_crossings_s"] == pytest.approx(s["asc_crossings_s"], abs=2e-3)
    with (tmp_path / "sw" / "sweep.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert float(rows[0]["max_abs_torque_A2"]) == row["max_abs_torque_A2"]
    again = run_sweep(spec, tmp_path / "sw", workers=1, record=False, progress=False)
    assert again.ran == [] and again.rows[0]["max_abs_torque"] == row["max_abs_torque"]
    assert (tmp_path / "sw" / "figures" / "mechanism_sweep.png").stat().st_size > 10_000
    sw.write_text(f'[sweep]\nscenario = "{base}"\nwindows = [[0.1, 0.2]]\n')
    capsys.readouterr()
    assert main(["sweep", str(sw), "--out", str(tmp_path / "w")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no explicit neighbourhood" in err[0]


def _temporal(path: Path, entity: str, component: str = "Scalars:scalars"):
    from rerun.chunk import RrdReader

    times, values = [], []
    for c in RrdReader(path).stream().to_chunks():
        if c.entity_path != entity or c.is_static:
            continue
        rb = c.to_record_batch()
        if component in rb.schema.names:
            times.extend(rb.column("time").cast("int64").to_pylist())
            values.extend(rb.column(component).to_pylist())
    order = np.argsort(times, kind="stable")
    return np.asarray(times)[order], [values[i] for i in order]


def test_compare_and_the_recording(tmp_path, capsys):
    """compare: none fails at the ASC, paper passes it, each row is its run folder's summary;
    the paper run's recording holds timeseries.csv's columns, the ASC measure of its q and
    the mechanism drawn with its links' lengths."""
    scn = _scenario(tmp_path, THREE_RRR, duration=0.3, method="paper", F0=20.0)
    out = tmp_path / "cmp"
    capsys.readouterr()
    assert main(["compare", str(scn), "--out", str(out), "-q"]) == 0
    text = capsys.readouterr().out
    from experiments.mechanism import law

    if not hasattr(law, "evaluate_redundant"):  # the hook: left out with its reason
        assert "redundant: left out: the numerical route has no redundant law yet" in text
    else:  # the 3-RRR has one motor per degree of freedom
        assert "redundant: left out: 3 motors for 3 degrees of freedom" in text
    with (out / "compare.csv").open() as f:
        rows = {r["method"]: r for r in csv.DictReader(f)}
    assert rows["none"]["completed"] == "false" and rows["paper"]["completed"] == "true"
    for m in ("none", "paper"):
        s = json.loads((out / m / "summary.json").read_text())
        assert float(rows[m]["max_abs_torque"]) == s["max_abs_torque"]
        assert float(rows[m]["max_abs_torque_A3"]) == s["max_abs_torque_per_motor"]["A3"]
    assert float(rows["paper"]["max_abs_F0_N"]) == pytest.approx(20.0)
    assert float(rows["none"]["max_abs_F0_N"]) > 1e3  # unbounded at the crossing
    assert (out / "compare.png").stat().st_size > 10_000 and (out / "compare.rrd").is_file()

    rrd = out / "paper" / "recording.rrd"
    ts = _csv(out / "paper" / "timeseries.csv")
    ns = np.round(ts["t"] * 1e9).astype(np.int64)
    mech = load_mechanism(MJCF / "three_rrr.xml")
    t, q = _temporal(rrd, "/joints")
    np.testing.assert_array_equal(t, ns)
    np.testing.assert_allclose(np.array(q), np.column_stack([ts[f"q_{j}"] for j in mech.joints]),
                               rtol=0, atol=1e-15)  # fmt: skip
    _, tau = _temporal(rrd, "/torques")
    np.testing.assert_allclose(np.array(tau), np.column_stack(
        [ts[f"tau_{j}"] for j in mech.actuated]), rtol=0, atol=1e-15)  # fmt: skip
    for entity, col, scale in (("/F0/applied", "F0", 1.0), ("/deviation/task", "dev_task_m", 1e3),
                               ("/closure/residual", "closure_residual", 1.0)):  # fmt: skip
        _, v = _temporal(rrd, entity)
        np.testing.assert_allclose(np.ravel(v), scale * ts[col], rtol=1e-15, atol=0)
    _, meas = _temporal(rrd, "/asc/measure")
    data = mujoco.MjData(mech.model)
    for k in range(0, len(ns), 50):
        qk = np.array([ts[f"q_{j}"][k] for j in mech.joints])
        assert np.ravel(meas)[k] == pytest.approx(asc_measure(mech, data, qk), abs=1e-14)
    # the drawing: each leg's proximal link (0.15 m) starts at its base, the distal ones 0.15 m
    _, strips = _temporal(rrd, "/scene/world/links", "LineStrips2D:strips")
    segs = [np.array(s) for s in strips[len(strips) // 2]]
    lengths = sorted(round(float(np.linalg.norm(s[1] - s[0])), 5) for s in segs)
    assert lengths[-6:] == [0.15] * 6  # six legs' links; the platform's three sides shorter
    bases = {tuple(np.round(s[0], 5)) for s in segs}
    assert {(0.0, 0.0), (0.4, 0.0), (0.2, 0.35)} <= bases


def test_map_locus_is_the_five_bar_closed_form(tmp_path):
    """The drawn locus of A1-A2 is where B1, C, B2 are in line, by each leg's closed-form
    inverse kinematics (tests/test_mechanism.py's five-bar), at every vertex; the plan's
    crossing lies on it; --theta on a two-motor mechanism is refused."""
    from experiments.mechanism.workspace import mechanism_maps

    mech = load_mechanism(MJCF / "five_bar.xml")
    plan = Plan((0.06, 0.05), (0.02, 0.05), 2.0)
    m = mechanism_maps(mech, plan, [mech.actuated], n=41)[0]
    assert m["checks"]["passed"] and len(m["crossings"]) == 1
    c = m["crossings"][0]
    assert c["t_s"] == pytest.approx(1.2039108978, abs=1e-9) and c["distance_m"] < 1e-3

    def leg(base, p, sign):
        r = math.hypot(p[0] - base[0], p[1] - base[1])
        phi = math.atan2(p[1] - base[1], p[0] - base[0])
        t1 = phi + sign * math.acos((0.15**2 + r * r - 0.2**2) / (2 * 0.15 * r))
        return np.array([base[0] + 0.15 * math.cos(t1), base[1] + 0.15 * math.sin(t1)])

    def sine(p):  # sin of the angle B1-C-B2 (zero: in line), the plan's elbows (+1, -1)
        a, b = leg((0.0, 0.0), p, 1.0) - p, leg((0.2, 0.0), p, -1.0) - p
        return (a[0] * b[1] - a[1] * b[0]) / (np.linalg.norm(a) * np.linalg.norm(b))

    pts = np.concatenate(m["loci"][0]["lines"])
    near = pts[np.hypot(pts[:, 0] - 0.1, pts[:, 1] - 0.06) < 0.1]  # the arc the path crosses
    assert len(near) > 10
    assert max(abs(sine(p)) for p in near) < 1e-8
    bad = _scenario(tmp_path, FIVE_BAR, duration=0.3, method="paper")
    assert main(["map", str(bad), "--theta", "0.1", "--out", str(tmp_path / "m")]) == 2
    assert main(["map", str(bad), "--actuated", "A1-X9", "--out", str(tmp_path / "m")]) == 2


def test_video_frame_shows_the_mechanism(tmp_path):
    """The user's file (no camera, no light) rendered: the frame has the links' colour where
    the mechanism is, and the file is unchanged."""
    from experiments.output import video

    video.prepare()
    try:
        video.check_video_backend()
    except Exception as exc:  # noqa: BLE001 - no offscreen OpenGL on this machine
        pytest.skip(f"no offscreen OpenGL: {exc}")
    from experiments.mechanism.plan import plan_mechanism
    from experiments.output.mech_video import mechanism_frame

    before = (MJCF / "five_bar.xml").read_bytes()
    mech = load_mechanism(MJCF / "five_bar.xml")
    plan = Plan((0.08, 0.10), (0.02, 0.05), 0.05)
    run = plan_mechanism(mech, plan, method="paper", F0_max=20.0, dt=1e-3)
    from experiments.commands.common import scenario_from_args

    class A:
        scenario = str(_scenario(tmp_path, FIVE_BAR, duration=0.05, method="paper"))
        set = None

    img = mechanism_frame(run, mech, scenario_from_args(A(), mechanism=True), 10)
    assert img.shape == (360, 640, 3)
    blue = (img[..., 2] > 150) & (img[..., 0] < 150)  # the links' rgba 0.35 0.45 0.75
    assert blue.sum() > 500
    assert (MJCF / "five_bar.xml").read_bytes() == before


def test_map_of_the_paper_pairs_file_is_the_analytic_locus():
    """mjcf/two_arm_3r.xml (task site P) through the numerical map: every drawn vertex lies
    on the pair's closed-form ASC locus (controller.asc.workspace_sine of L1-L2-R1 at the
    plan's θ at its crossing, the motion's elbows)."""
    from controller.actuation import ActuationSet
    from controller.asc import workspace_sine
    from controller.params import Scenario
    from experiments.mechanism.workspace import mechanism_maps

    mech = load_mechanism(MJCF / "two_arm_3r.xml", task_site="P")
    tr = Scenario().trajectory
    start = np.asarray(tr.start) + 2.5 * np.asarray(tr.velocity)  # the paper motion at 2.5 s
    plan = Plan(tuple(start), tuple(tr.velocity), 1.0)
    m = mechanism_maps(mech, plan, [mech.actuated], n=31)[0]
    assert m["checks"]["passed"] and len(m["crossings"]) == 1
    assert m["crossings"][0]["t_s"] == pytest.approx(3.0380309833 - 2.5, abs=1e-8)
    th = m["loci"][0]["theta"]
    assert th == pytest.approx(start[2] + tr.velocity[2] * m["crossings"][0]["t_s"], abs=1e-12)
    pts = np.concatenate(m["loci"][0]["lines"])
    assert len(pts) > 20
    s = workspace_sine(Scenario().system, ActuationSet(("L1", "L2", "R1")),
                       np.column_stack([pts, np.full(len(pts), th)]), tuple(tr.elbows))
    assert np.nanmax(np.abs(s)) < 1e-8 and np.isfinite(s).mean() > 0.9


def test_compare_on_a_redundantly_actuated_file(tmp_path, capsys):
    """A file with a motor more than degrees of freedom (mjcf/five_bar_redundant.xml, with
    law.evaluate_redundant): compare runs "redundant" and leaves none and paper out."""
    from experiments.mechanism import law

    if not (hasattr(law, "evaluate_redundant") and (MJCF / "five_bar_redundant.xml").is_file()):
        pytest.skip("no redundant law or file on this version (issue 27, mech-fivebar)")
    scn = tmp_path / "r.toml"
    scn.write_text(FIVE_BAR.format(mjcf=MJCF, duration=0.2, method="redundant")
                   .replace("five_bar.xml", "five_bar_redundant.xml"))  # fmt: skip
    capsys.readouterr()
    assert main(["compare", str(scn), "--out", str(tmp_path / "c"), "-q"]) == 0
    text = capsys.readouterr().out
    assert "none: left out: 3 motors on 2 degrees of freedom" in text
    assert "paper: left out: 3 motors on 2 degrees of freedom" in text
    with (tmp_path / "c" / "compare.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [r["method"] for r in rows] == ["redundant"] and rows[0]["completed"] == "true"
    s = json.loads((tmp_path / "c" / "redundant" / "summary.json").read_text())
    assert float(rows[0]["max_abs_torque_B1"]) == s["max_abs_torque_per_motor"]["B1"] > 0
    assert rows[0]["max_abs_F0_N"] == ""  # no force is bounded


def test_plan_refuses_a_controller_and_the_pairs_keys_name_the_mechanisms(tmp_path, capsys):
    """plan of a mechanism runs the built-in law only: a scenario naming a controller is one
    error line (exit 2, nothing written), not a silent built-in run; a pair-only [checks] key
    names the mechanism's [checks] keys, not its [plant] keys."""
    scn = _scenario(tmp_path, FIVE_BAR + 'controller = "ctl.py:C"\n', duration=0.1,
                    method="paper")  # fmt: skip
    (tmp_path / "ctl.py").write_text("class C:\n    def __init__(self, spec): pass\n"
                                     "    def reset(self, seed): pass\n"
                                     "    def step(self, obs): return [0.0, 0.0]\n")  # fmt: skip
    capsys.readouterr()
    assert main(["plan", str(scn), "--out", str(tmp_path / "p")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "control.controller" in err[0]
    assert "run takes your controller" in err[0]
    assert not (tmp_path / "p").exists()
    scn = _scenario(tmp_path, FIVE_BAR, duration=0.1, method="paper")
    assert main(["run", str(scn), "--set", "checks.max_path_deviation_m=0.01",
                 "--out", str(tmp_path / "r")]) == 2  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "max_task_deviation_m" in err[0] and "[plant]" not in err[0], err
