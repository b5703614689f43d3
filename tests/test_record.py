"""rerun recordings (experiments/output/record.py): round trip through the .rrd, properties,
blueprint, no global recording, atomic write, and the view command."""

from __future__ import annotations

import dataclasses
import uuid
from pathlib import Path

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from controller.errors import TestbedError
from controller.params import Scenario
from controller.planner import simulate
from controller.result import LAMBDA_NAMES, RunResult
from experiments.commands.view import find_recordings, view
from experiments.output import record
from experiments.output.record import (
    APPLICATION_ID,
    RECORDING_NAME,
    energy_so_far,
    recording_id,
    scene_indices,
    write_recording,
)

PROPS = {"F0_max_N": 50.0, "window_s": "", "width_s": 0.4, "weights": [1.0, 2.0, 3.0]}


def _short(duration: float = 0.3) -> Scenario:
    scn = Scenario()
    return dataclasses.replace(
        scn, trajectory=dataclasses.replace(scn.trajectory, duration=duration)
    )


@pytest.fixture(autouse=True, scope="module")
def _strict():
    """rerun logs conversion errors as warnings by default; make them fail the tests."""
    old = rr.strict_mode()
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(old)


@pytest.fixture(scope="module")
def result() -> RunResult:
    np.seterr(all="ignore")
    return simulate(_short())  # 301 samples, analytic


@pytest.fixture(scope="module")
def rrd(result, tmp_path_factory) -> Path:
    return write_recording(result, tmp_path_factory.mktemp("run") / RECORDING_NAME, PROPS)


def _chunks(path: Path):
    return RrdReader(path).stream().to_chunks()


def _temporal(path: Path, entity: str, component: str) -> tuple[np.ndarray, list]:
    """(time ns, values per row) of one component of an entity, over all its chunks."""
    times, values = [], []
    for c in _chunks(path):
        if c.entity_path != entity or c.is_static:
            continue
        rb = c.to_record_batch()
        if component not in rb.schema.names:
            continue
        times.extend(rb.column("time").cast("int64").to_pylist())
        values.extend(rb.column(component).to_pylist())
    order = np.argsort(times, kind="stable")
    return np.asarray(times)[order], [values[i] for i in order]


def _static(path: Path, entity: str) -> dict[str, list]:
    out: dict[str, list] = {}
    for c in _chunks(path):
        if c.entity_path == entity and c.is_static:
            out.update({k: v[0] for k, v in c.to_record_batch().to_pydict().items()})
    return out


def _ns(t: np.ndarray) -> np.ndarray:
    return np.round(np.asarray(t) * 1e9).astype(np.int64)


def test_recording_store_ids_and_blueprint(result, rrd, tmp_path):
    reader = RrdReader(rrd)
    (store,) = reader.recordings()
    assert store.application_id == APPLICATION_ID
    assert store.recording_id == recording_id(result, PROPS)
    uuid.UUID(store.recording_id)  # a valid uuid
    assert len(reader.blueprints()) == 1
    # same run and parameters -> same id; other parameters -> another id
    again = write_recording(result, tmp_path / "again.rrd", PROPS)
    assert RrdReader(again).recordings()[0].recording_id == store.recording_id
    other = recording_id(result, {**PROPS, "F0_max_N": 60.0})
    assert other != store.recording_id
    # the temporary file is gone
    assert [p.name for p in tmp_path.iterdir()] == ["again.rrd"]


def _views(rrd: Path) -> dict[str, tuple[str, str]]:
    """name -> (class, origin) of every view in the recording's blueprint."""
    reader = RrdReader(rrd)
    views = {}
    for c in reader.stream(store=reader.blueprints()[0]).to_chunks():
        rb = c.to_record_batch()
        if "ViewBlueprint:space_origin" in rb.schema.names:
            kind = rb.column("ViewBlueprint:class_identifier").to_pylist()[0][0]
            origin = rb.column("ViewBlueprint:space_origin").to_pylist()[0][0]
            name = rb.column("ViewBlueprint:display_name").to_pylist()[0][0]
            views[name] = (kind, origin)
    return views


def _blueprint_component(rrd: Path, component: str) -> list:
    reader = RrdReader(rrd)
    out = []
    for c in reader.stream(store=reader.blueprints()[0]).to_chunks():
        rb = c.to_record_batch()
        if component in rb.schema.names:
            out.extend(v for v in rb.column(component).to_pylist() if v is not None)
    return out


def test_blueprint_views(rrd):
    """Issue 12.1: one view per question, with units in the names, F0 on ±3 F0*, the
    neighbourhood as a state lane, the deviation in mm, the 2D view framed on the run."""
    views = _views(rrd)
    assert {k: v[1] for k, v in views.items()} == {
        "arms, object (planned: grey), path of P (m)": "scene",
        "path deviation |P − P*| (mm)": "deviation",
        "run summary": "summary",
        "energy so far (J)": "energy",
        "wrist L force (N)": "wrist/L/force",
        "wrist R force (N)": "wrist/R/force",
        "wrist moments (N m)": "wrist",
        "F0 (N): raw eq. 57 (axis ±3 F0*), applied eq. 58, ±F0* = 50 N": "F0",
        "neighbourhood (eq. 58)": "neighbourhood",
        "actuator torques (N m)": "torques",
    }
    assert views["neighbourhood (eq. 58)"][0] == "StateTimeline"
    assert views["run summary"][0] == "TextDocument"
    assert [[-150.0, 150.0]] in _blueprint_component(rrd, "ScalarAxis:range")  # ±3 F0*
    (b,) = _blueprint_component(rrd, "VisualBounds2D:range")[0]
    x, y = b["x_range"], b["y_range"]  # every joint of the run with a 5 cm margin; y down
    assert x[0] < 0.0 and x[1] >= 0.55 and y[0] < -0.25 and y[1] >= 0.05


def test_scene_bounds_frame_every_finite_point_with_the_margin(result):
    """scene_bounds against a point-by-point scan: every joint, wrist and P of every sample
    and the planned path, NaN samples skipped, a 5 cm margin, y in the view's downward axis
    (exact: min and max of the same floats); no finite point: the margin around 0."""
    from controller.kinematics import joint_positions

    q = result.q.copy()
    q[len(q) // 2] = np.nan  # a sample the scan must skip
    r = dataclasses.replace(result, q=q)
    jp = joint_positions(r.scenario.system, q)
    pts = [p for v in jp.values() for p in v.reshape(-1, 2)] + list(r.planned()[0][:, :2])
    fin = [(float(x), float(y)) for x, y in pts if np.isfinite(x) and np.isfinite(y)]
    xs, ys = [p[0] for p in fin], [p[1] for p in fin]
    x_range, y_range = record.scene_bounds(r)
    assert x_range == [min(xs) - 0.05, max(xs) + 0.05]
    assert y_range == [-(max(ys) + 0.05), -(min(ys) - 0.05)]
    empty = dataclasses.replace(r, t=r.t[:0], q=r.q[:0])
    empty.planned = lambda: (np.full((3, 3), np.nan), None)  # no planned point either
    assert record.scene_bounds(empty) == ([-0.05, 0.05], [-0.05, 0.05])


def test_strips_array_is_reruns_own_conversion():
    """record.strips_array builds the trail's strips at once; rerun converts a list of
    strips one at a time. The two Arrow arrays are equal, value for value (float64 inputs
    rounded to float32 alike), for strips of 1 to 60 points and for none."""
    rng = np.random.default_rng(7)
    for lengths in ([1], [2, 1, 5], list(range(1, 61)), []):
        strips = [rng.normal(scale=0.3, size=(n, 2)) for n in lengths]
        ours = record.strips_array(strips)
        theirs = rr.components.LineStrip2DBatch(strips).as_arrow_array()
        assert ours.type == theirs.type
        assert ours.equals(theirs), lengths
    # the trail of a real path, as _send_scene sends it
    P = np.cumsum(rng.normal(scale=0.01, size=(137, 2)), axis=0)
    for _, _, strips in record.trail_chunks(P):
        assert record.strips_array(strips).equals(
            rr.components.LineStrip2DBatch(strips).as_arrow_array())


def test_entities_and_row_counts(result, rrd):
    n = result.t.size
    entities = {c.entity_path for c in _chunks(rrd) if not c.is_static}
    expected = {
        "/wrist/L/force/analytic",
        "/wrist/R/force/analytic",
        "/wrist/L/moment/analytic",
        "/wrist/R/moment/analytic",
        "/F0/raw",
        "/F0/applied",
        "/F0/limit",
        "/neighbourhood",
        "/deviation/P",
        "/torques",
        "/energy",
        "/scene/world/arms",
        "/scene/world/joints",
        "/scene/world/object_planned",
    }  # 0.3 s: no ASC planned or crossed, so no markers; no [checks] limits
    trail = {e for e in entities if e.startswith("/scene/world/path_actual/")}
    assert entities - trail == expected  # no MuJoCo entities for an analytic run
    k = scene_indices(result.t, 50.0)
    assert len(trail) == -(-len(k) // 50)  # one entity per 50 scene frames
    # the chunks' last strips, joined, are the whole travelled path of P (latest-at at the end)
    pts = []
    for e in sorted(trail):
        _, strips = _temporal(rrd, e, "LineStrips2D:strips")
        last = np.array(strips[-1][0])
        pts.append(last if not pts else last[1:])
    np.testing.assert_allclose(np.concatenate(pts), result.q[k, 6:8], rtol=0, atol=1e-7)
    for e in ("/wrist/L/force/analytic", "/F0/raw", "/F0/applied", "/deviation/P", "/torques"):
        t, _ = _temporal(rrd, e, "Scalars:scalars")
        assert len(t) == n, e
    t, lim = _temporal(rrd, "/F0/limit", "Scalars:scalars")  # ±F0* over the run
    np.testing.assert_array_equal(t, _ns(result.t[[0, -1]]))
    assert lim == [[50.0, -50.0]] * 2
    t, st = _temporal(rrd, "/neighbourhood", "StateChange:state")
    assert st == [["outside"]] and list(t) == [0]
    k = scene_indices(result.t, 50.0)
    assert k[0] == 0 and k[-1] == n - 1 and np.all(np.diff(result.t[k]) <= 0.02 + 1e-12)
    t, strips = _temporal(rrd, "/scene/world/arms", "LineStrips2D:strips")
    np.testing.assert_array_equal(t, _ns(result.t[k]))
    assert all(len(s) == 3 for s in strips)  # arm L, arm R, object per row
    assert "LineStrips2D:strips" in _static(rrd, "/scene/world/path_planned")


def test_values_read_back_equal_the_run(result, rrd):
    t, dev = _temporal(rrd, "/deviation/P", "Scalars:scalars")
    np.testing.assert_array_equal(t, _ns(result.t))
    np.testing.assert_allclose(np.ravel(dev), 1e3 * result.path_deviation(), rtol=1e-15,
                               atol=1e-15)  # mm  # fmt: skip
    _, tau = _temporal(rrd, "/torques", "Scalars:scalars")
    np.testing.assert_allclose(np.array(tau), result.tau, rtol=0, atol=1e-12)
    _, lamL = _temporal(rrd, "/wrist/L/force/analytic", "Scalars:scalars")
    np.testing.assert_allclose(np.array(lamL), result.lam[:, :2], rtol=0, atol=1e-12)
    _, f0 = _temporal(rrd, "/F0/applied", "Scalars:scalars")
    np.testing.assert_allclose(np.ravel(f0), result.F0, rtol=0, atol=1e-12)
    # energy so far ends at the summary's energy (np.trapezoid in controller.energy)
    _, e = _temporal(rrd, "/energy", "Scalars:scalars")
    e = np.ravel(e)
    assert e[0] == 0.0 and np.all(np.diff(e) >= 0)
    np.testing.assert_allclose(e[-1], result.summary()["energy_J"], rtol=1e-12)


def test_scene_geometry_is_the_chain(result, rrd):
    """Each drawn arm has link lengths a1, a2 from its base; the object strip spans the
    wrists through P with |B-P| = |P-D| = b3 (closure of the chain, to 1e-6 m)."""
    sys_ = result.scenario.system
    _, strips = _temporal(rrd, "/scene/world/arms", "LineStrips2D:strips")
    for row in strips[:: max(1, len(strips) // 5)]:
        L, R, obj = (np.array(s) for s in row)
        # stored as float32: 1e-6 m
        np.testing.assert_allclose(L[0], [0, 0], atol=1e-6)
        np.testing.assert_allclose(R[0], [sys_.a0, 0], atol=1e-6)
        for arm in (L, R):
            seg = np.linalg.norm(np.diff(arm, axis=0), axis=1)
            np.testing.assert_allclose(seg, [sys_.a1, sys_.a2], atol=1e-6)
        np.testing.assert_allclose(
            np.linalg.norm(np.diff(obj, axis=0), axis=1), [sys_.b3, sys_.b3], atol=1e-6
        )
    # the static transform flips y for rerun's y-down 2D view
    m = np.array(_static(rrd, "/scene/world")["Transform3D:mat3x3"]).reshape(3, 3)
    assert np.linalg.det(m) == pytest.approx(-1.0, abs=1e-12)


def test_properties_and_name(result, rrd):
    p = _static(rrd, "/__properties/parameters")
    assert p["F0_max_N"] == [50.0] and p["width_s"] == [0.4]
    assert p["window_s"] == [""] and p["weights"] == [1.0, 2.0, 3.0]
    s = _static(rrd, "/__properties/summary")
    assert s["source"] == ["analytic"] and s["completed"] == [True]
    assert s["energy_J"] == [pytest.approx(result.summary()["energy_J"], rel=1e-15)]
    assert _static(rrd, "/__properties")["RecordingInfo:name"] == [rrd.parent.name]


def test_no_global_recording(result, tmp_path):
    assert rr.get_global_data_recording() is None
    write_recording(result, tmp_path / RECORDING_NAME, PROPS, recording_name="x")
    assert rr.get_global_data_recording() is None
    assert rr.get_thread_local_data_recording() is None


def test_non_finite_F0_raw_becomes_a_hole(result, tmp_path):
    r = dataclasses.replace(result, F0_raw=result.F0_raw.copy())
    r.F0_raw[[10, 11, 40]] = [np.inf, -np.inf, np.nan]
    p = write_recording(r, tmp_path / RECORDING_NAME, PROPS)
    t, v = _temporal(p, "/F0/raw", "Scalars:scalars")
    keep = np.ones(r.t.size, bool)
    keep[[10, 11, 40]] = False
    np.testing.assert_array_equal(t, _ns(r.t[keep]))
    np.testing.assert_allclose(np.ravel(v), r.F0_raw[keep], rtol=0, atol=1e-12)
    tc, _ = _temporal(p, "/F0/raw", "Clear:is_recursive")
    np.testing.assert_array_equal(tc, _ns(r.t[[10, 11, 40]]))


def test_interrupted_write_leaves_no_file(result, tmp_path, monkeypatch):
    def boom(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(record, "_send_scene", boom)
    with pytest.raises(RuntimeError):
        write_recording(result, tmp_path / RECORDING_NAME, PROPS)
    assert list(tmp_path.iterdir()) == []


def test_mujoco_wrist_forces_side_by_side(tmp_path):
    from experiments.sim.simulate import run_mujoco

    np.seterr(all="ignore")
    res = run_mujoco(_short(0.1))
    p = write_recording(res, tmp_path / RECORDING_NAME, PROPS)
    for arm in ("L", "R"):
        _, mj = _temporal(p, f"/wrist/{arm}/force/mujoco", "Scalars:scalars")
        want = np.column_stack([res.extra[f"mj_lam_{arm}_x"], res.extra[f"mj_lam_{arm}_y"]])
        np.testing.assert_allclose(np.array(mj), want, rtol=0, atol=1e-12)
        _, an = _temporal(p, f"/wrist/{arm}/moment/analytic", "Scalars:scalars")
        np.testing.assert_allclose(
            np.ravel(an), res.lam[:, LAMBDA_NAMES.index(f"lam_{arm}_m")], rtol=0, atol=1e-12
        )
    assert _static(p, "/__properties/summary")["source"] == ["mujoco"]


def test_energy_so_far_matches_trapezoid_on_a_closed_form():
    """τ = 1 N m, ω = 2t rad/s on one joint: E(t) = t² (trapezoid exact to 1e-6 on 1 ms)."""
    r = simulate(_short(0.01))
    t = np.linspace(0, 1, 1001)
    n = t.size
    r = dataclasses.replace(
        r,
        t=t,
        tau=np.column_stack([np.ones(n), np.zeros(n), np.zeros(n)]),
        dq=np.zeros((n, 9)),
    )
    r.dq[:, 0] = 2 * t  # joint L1
    te, e = energy_so_far(r)
    np.testing.assert_allclose(e, t**2, atol=1e-6)


def test_view_dry_run_and_errors(result, tmp_path, capsys):
    sweep = tmp_path / "sweep"
    for name in ("w2", "w1"):
        write_recording(result, sweep / name / RECORDING_NAME, PROPS)
    (sweep / "w1" / "timeseries.csv").write_text("t\n0\n")
    assert view([sweep], dry_run=True) == 0
    out = capsys.readouterr().out.split()
    assert out[1:5] == ["-m", "rerun", "--bind", "127.0.0.1"]  # the loopback only
    assert out[5:] == [str(sweep / "w1" / RECORDING_NAME), str(sweep / "w2" / RECORDING_NAME)]
    assert find_recordings([sweep / "w2"]) == [sweep / "w2" / RECORDING_NAME]
    # a sweep's overlay opens first, then the runs; a file stands for itself
    write_recording(result, sweep / "sweep.rrd", PROPS)
    assert find_recordings([sweep])[0] == sweep / "sweep.rrd"
    assert find_recordings([sweep / "sweep.rrd"]) == [sweep / "sweep.rrd"]
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(TestbedError, match="no recording.rrd"):
        view([empty], dry_run=True)
    with pytest.raises(TestbedError, match="no such file"):
        view([tmp_path / "missing"], dry_run=True)


def test_view_without_a_display_is_one_line(result, tmp_path, monkeypatch, capsys):
    """No display on Linux: exit 3 (the environment) with one line saying what to do, not
    rerun's own error from the viewer's process; --print needs no display."""
    import sys

    from experiments.cli import main

    if not sys.platform.startswith("linux"):
        pytest.skip("the display variables are Linux's")
    write_recording(result, tmp_path / "run" / RECORDING_NAME, PROPS)
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    capsys.readouterr()
    assert main(["view", str(tmp_path / "run")]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: no display") and "xvfb-run" in err[0]
    assert main(["view", "--print", str(tmp_path / "run")]) == 0


def test_view_cli(result, tmp_path, capsys):
    from experiments.cli import main

    write_recording(result, tmp_path / "run" / RECORDING_NAME, PROPS)
    assert main(["view", "--print", str(tmp_path / "run")]) == 0
    assert capsys.readouterr().out.strip().endswith(str(tmp_path / "run" / RECORDING_NAME))
    (tmp_path / "none").mkdir()
    assert main(["view", "--print", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "no recording.rrd" in err and len(err.splitlines()) == 1


def test_markers_limits_and_states_of_a_run_through_the_asc(tmp_path):
    """The paper run to 3.5 s: the planned ASC and the actual crossing as markers on F0 = 0,
    the neighbourhood's two transitions, the [checks] limits as lines."""
    scn = _short(3.5)
    scn = dataclasses.replace(
        scn, sim=dataclasses.replace(scn.sim, plan_timestep=0.002),
        checks=dataclasses.replace(scn.checks, max_abs_torque_Nm=25.0, max_path_deviation_m=0.3),
    )
    r = simulate(scn)
    p = write_recording(r, tmp_path / RECORDING_NAME, PROPS)
    t, v = _temporal(p, "/F0/asc", "Scalars:scalars")
    np.testing.assert_array_equal(t, _ns(r.t_asc)) and np.testing.assert_array_equal(v, [[0.0]])
    cross = [c["t_s"] for c in r.summary()["asc_crossings"]]
    t, _ = _temporal(p, "/F0/crossing", "Scalars:scalars")
    np.testing.assert_array_equal(t, _ns(cross))
    assert 2.9 < cross[0] < 3.0
    t, st = _temporal(p, "/neighbourhood", "StateChange:state")
    assert st == [["outside"], ["inside"], ["outside"]]
    (a, b), = r.windows
    assert a <= t[1] * 1e-9 <= a + 0.002 and b <= t[2] * 1e-9 <= b + 0.002  # sample after edge
    _, dl = _temporal(p, "/deviation/limit", "Scalars:scalars")
    assert np.ravel(dl).tolist() == [300.0, 300.0]  # mm
    _, tl = _temporal(p, "/torques/limit", "Scalars:scalars")
    assert tl == [[25.0, -25.0]] * 2
    assert "**completed**" in _static(p, "/summary")["TextDocument:text"][0]


def test_sweep_overlay_holds_every_run_and_overlays_them(tmp_path):
    """Issue 11.4: one recording with every run under runs/<name>/, one view per quantity
    listing every run, each run's neighbourhood as a lane; a thinned large study."""
    from experiments.output.folders import write_outputs
    from experiments.output.overlay import write_overlay

    runs = []
    for F in (50.0, 80.0):
        scn = _short(3.5)
        scn = dataclasses.replace(
            scn, control=dataclasses.replace(scn.control, F0_max=F),
            sim=dataclasses.replace(scn.sim, plan_timestep=0.002),
        )
        name = f"F0star_{F:g}"
        runs.append((name, write_outputs(simulate(scn), tmp_path / name, record=False)))
    runs.append(("missing", tmp_path / "missing"))  # not complete: left out
    p = write_overlay(runs, tmp_path / "sweep.rrd", title="test sweep")
    entities = {c.entity_path for c in _chunks(p) if not c.is_static}
    for name, folder in runs[:2]:
        for q in ("F0/raw", "F0/applied", "deviation/P", "torques", "wrist/L", "wrist/R",
                  "neighbourhood"):  # fmt: skip
            assert f"/runs/{name}/{q}" in entities, (name, q)
        cols = np.genfromtxt(folder / "timeseries.csv", delimiter=",", names=True)
        t, f0 = _temporal(p, f"/runs/{name}/F0/applied", "Scalars:scalars")
        np.testing.assert_array_equal(t, _ns(cols["t"]))
        np.testing.assert_allclose(np.ravel(f0), cols["F0"], rtol=1e-15, atol=1e-12)
        _, states = _temporal(p, f"/runs/{name}/neighbourhood", "StateChange:state")
        assert states == [["outside"], ["inside"], ["outside"]]
    assert not any("missing" in e for e in entities)
    views = _views(p)
    assert views["neighbourhood of each run (eq. 58 active: inside)"][0] == "StateTimeline"
    assert views["runs"] == ("TextDocument", "runs_table")
    contents = [c for c in _blueprint_component(p, "ViewContents:query") for c in c]
    assert "runs/F0star_50/F0/applied/**" in contents
    assert "runs/F0star_80/F0/applied/**" in contents
    # thinned: one run drawn (max_runs), 1751 samples, at most 1000 points -> one in 2
    p2 = write_overlay(runs, tmp_path / "thin.rrd", title="thin", max_points=1000, max_runs=1)
    t, _ = _temporal(p2, "/runs/F0star_50/F0/applied", "Scalars:scalars")
    assert len(t) == 1751 // 2 + 1
    table = _static(p2, "/runs_table")["TextDocument:text"][0]
    assert "one in 2" in table and "1 more runs are not drawn" in table


def test_a_user_controllers_recording(tmp_path):
    """A controller of the contract: MuJoCo's wrist forces only (no analytic model), the
    judge's F0 (no eq. 57 series), commanded beside applied torques, its own diagnostics."""
    from controller.scenario import load_scenario
    from experiments.sim.contract_run import run_contract

    class C:
        diagnostics = ("gain",)

        def __init__(self, spec):
            self.n = spec.n_actuated

        def reset(self, seed):
            pass

        def step(self, obs):
            return np.full(self.n, 0.5), {"gain": 2.0}

    s = load_scenario(overrides=["trajectory.duration=0.05", "control.rate_hz=1000",
                                 "control.controller=x.py:C"])  # fmt: skip
    r = run_contract(s, controller=C)
    p = write_recording(r, tmp_path / RECORDING_NAME, PROPS)
    entities = {c.entity_path for c in _chunks(p) if not c.is_static}
    assert "/F0/raw" not in entities and "/F0/applied" in entities
    assert not any("analytic" in e for e in entities)
    assert {"/wrist/L/force/mujoco", "/torques/commanded", "/controller/gain"} <= entities
    _, g = _temporal(p, "/controller/gain", "Scalars:scalars")
    np.testing.assert_array_equal(np.ravel(g), 2.0)
    _, cmd = _temporal(p, "/torques/commanded", "Scalars:scalars")
    np.testing.assert_array_equal(np.array(cmd), 0.5)


def test_a_run_folder_holds_only_the_files_of_its_last_run(result, tmp_path):
    """Writing a run into a folder that holds an earlier run's: the earlier run's recording
    (this one with --no-record), video and controller traceback go (a stranger's audit found
    a failed controller's traceback beside the next run's completed summary, and an old
    video and recording beside a new --no-record run's files)."""
    from experiments.output.folders import write_outputs
    from experiments.output.video import VIDEO_NAME

    out = tmp_path / "run"
    failed = dataclasses.replace(result, files={"controller_traceback.txt": b"Traceback ..."})
    write_outputs(failed, out, record=True)
    (out / VIDEO_NAME).write_bytes(b"an earlier run's video")
    assert {"controller_traceback.txt", RECORDING_NAME, VIDEO_NAME} <= {
        p.name for p in out.iterdir()}
    write_outputs(dataclasses.replace(result, files={}), out, record=False)
    assert sorted(p.name for p in out.iterdir()) == [
        "provenance.json", "scenario.toml", "summary.json", "timeseries.csv"]
