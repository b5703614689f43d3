r"""rerun recording of a mechanism's run (``system.mjcf``, docs/mechanisms.md).

One :class:`rerun.RecordingStream` per recording (application id ``asc-testbed``, the
recording id a uuid5 of the resolved scenario and the simulator), every entity sent as
columns on the duration timeline ``time``, one ``send_columns`` call per entity. The series
are the run's samples, the same as timeseries.csv (tests/test_mechanism_commands.py compares
them):

=================================  ========================================================
entity                             content
=================================  ========================================================
``joints``                         q of every joint, one series per joint (rad; m for a slide)
``torques``                        the motors' τ, one series per motor (N m; N for a slide)
``F0/applied``                     F0 along the passive block's singular direction, N
``F0/limit``                       ±F0* (method "paper")
``F0/asc``, ``F0/crossing``        markers at the planned ASC times and at the run's own
                                   crossings, on F0 = 0
``asc/measure``                    the ASC measure of the actuated set (route.asc_measure:
                                   det Φ_P / Π‖columns‖, zero at the ASC), from q
``deviation/task``                 \|x − x*\| of the task point, mm
``closure/residual``               the largest \|Φ\| of the closure, m (rad)
``summary``                        the run's summary as a text document
``scene/world/links``              the mechanism drawn: each capsule, cylinder or box geom of
                                   the file as a segment (its long axis, from MuJoCo's
                                   geom_xpos and geom_xmat), in the geom's (or its
                                   material's) colour; a file
                                   without such geoms: the body tree (parent to child xpos)
``scene/world/joints``             the joints' anchors (xanchor) as points
``scene/world/task``               the task site, and ``task_planned`` its planned point x*(t)
``scene/world/path_planned``       the planned path of the task point (static)
``scene/world/path_actual``        the path travelled so far (chunks, record.send_trail)
=================================  ========================================================

The drawing is the x-y plane of the file (the plane of a planar mechanism,
docs/mechanisms.md), down-sampled to 50 Hz, with y flipped by a static transform (rerun's 2D
view draws +y downwards).
"""

from __future__ import annotations

import contextlib
import json
import os
import uuid
from pathlib import Path

import mujoco
import numpy as np

from controller.scenario import scenario_to_toml
from experiments.output.record import (
    APPLICATION_ID,
    _property_values,
    _writer_failure,
    scene_indices,
    send_trail,
    time_column,
)

__all__ = ["write_mechanism_recording", "asc_measures", "scene_segments", "series"]

_NAMESPACE = uuid.UUID("0b6e9f0c-5a7d-4e0b-9d55-3c1f7a2e8b41")
_LINK_TYPES = (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER,
               mujoco.mjtGeom.mjGEOM_BOX)  # fmt: skip
C_F0, C_LIMIT, C_ASC, C_CROSS, C_PATH = ((214, 39, 40), (150, 150, 150), (255, 191, 0),
                                         (148, 103, 189), (44, 160, 44))  # fmt: skip


def asc_measures(mech, q: np.ndarray) -> np.ndarray:
    """The ASC measure (route.asc_measure) at each row of q."""
    from experiments.mechanism.route import asc_measure

    data = mujoco.MjData(mech.model)
    return np.array([asc_measure(mech, data, qk) for qk in q])


def series(run, mech) -> dict[str, np.ndarray]:
    """The recorded series by timeseries.csv's column name (t, q_<joint>, tau_<motor joint>,
    F0, dev_task_m, closure_residual) and asc_measure."""
    out = {"t": run.t}
    out.update({f"q_{j}": run.q[:, i] for i, j in enumerate(mech.joints)})
    out.update({f"tau_{j}": run.tau[:, i] for i, j in enumerate(mech.actuated)})
    out.update({"F0": run.F0, "dev_task_m": run.deviation, "closure_residual": run.closure,
                "asc_measure": asc_measures(mech, run.q)})  # fmt: skip
    return out


def scene_segments(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """(segments (k, 2, 2) in x-y, colours (k, 3) uint8) of the mechanism at data's
    kinematics (module text)."""
    segs, cols = [], []
    for g in range(model.ngeom):
        if mujoco.mjtGeom(int(model.geom_type[g])) not in _LINK_TYPES or model.geom_bodyid[g] == 0:
            continue
        R = data.geom_xmat[g].reshape(3, 3)
        size = model.geom_size[g]
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:  # its longest axis
            axis = int(np.argmax(size))
            half = R[:, axis] * size[axis]
        else:  # capsule, cylinder: half-length size[1] along the local z
            half = R[:, 2] * size[1]
        c = data.geom_xpos[g]
        segs.append([(c + half)[:2], (c - half)[:2]])  # (a fromto geom: from, to)
        mat = int(model.geom_matid[g])  # a material's colour wins over the geom's default
        rgba = model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[g]
        cols.append((np.clip(rgba[:3], 0, 1) * 255).astype(np.uint8))
    if not segs:  # no link-like geoms: the body tree
        for b in range(1, model.nbody):
            p = int(model.body_parentid[b])
            if p != 0:
                segs.append([data.xpos[p, :2], data.xpos[b, :2]])
                cols.append(np.array([90, 110, 190], np.uint8))
    return np.array(segs, float).reshape(-1, 2, 2), np.array(cols, np.uint8).reshape(-1, 3)


def _recording_id(scenario, source: str) -> str:
    key = json.dumps({"application_id": APPLICATION_ID, "scenario": scenario_to_toml(scenario),
                      "source": source}, sort_keys=True)  # fmt: skip
    return str(uuid.uuid5(_NAMESPACE, key))


def write_mechanism_recording(run, mech, scenario, path: Path, summary: dict,
                              properties: dict | None = None, name: str | None = None,
                              planned_asc: list[float] | None = None,
                              scene_rate_hz: float = 50.0) -> Path:  # fmt: skip
    """Write the run as a rerun recording at path (a temporary name, renamed when complete).

    Args:
        summary: the run's summary (summary.json's content; its "simulator" names the source).
        planned_asc: the planned motion's ASC times, s (markers on F0).
    """
    import rerun as rr

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    source = str(summary.get("simulator", "mujoco"))
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=_recording_id(scenario, source))
    tmp = path.parent / f".{path.name}.tmp-{os.getpid()}"
    cols = series(run, mech)
    try:
        rec.save(tmp, default_blueprint=_blueprint(run, mech, scenario, cols))
        rec.send_recording_name(name or path.resolve().parent.name)
        props = properties or {"method": scenario.control.method,
                               "actuated": "-".join(mech.actuated)}  # fmt: skip
        rec.send_property("parameters", rr.AnyValues(**_property_values(props)))
        keep = ("mechanism", "method", "completed", "error", "max_abs_torque", "max_abs_F0",
                "max_task_deviation_m", "simulator")  # fmt: skip
        rec.send_property("summary", rr.AnyValues(**_property_values(
            {k: summary.get(k) for k in keep})))  # fmt: skip
        _send_series(rec, run, mech, scenario, cols, summary, planned_asc or [])
        _send_scene(rec, run, mech, scenario, scene_rate_hz)
        rec.flush()
        rec.disconnect()
        os.replace(tmp, path)
    except RuntimeError as exc:
        with contextlib.suppress(Exception):
            rec.disconnect()
        tmp.unlink(missing_ok=True)
        if "File-writer" in str(exc):
            raise _writer_failure(path, exc) from None
        raise
    except BaseException:
        rec.disconnect()
        tmp.unlink(missing_ok=True)
        raise
    return path


def _unit(model: mujoco.MjModel, joint: str, rot: str, lin: str) -> str:
    slide = model.jnt_type[model.joint(joint).id] == mujoco.mjtJoint.mjJNT_SLIDE
    return lin if slide else rot


def _send_series(rec, run, mech, scenario, cols, summary, planned_asc) -> None:
    import rerun as rr

    t = run.t
    idx = [time_column(t)]
    span = [time_column(np.array([t[0], t[-1]]) if t.size else t)]

    def scalars(entity, values, names, index=None, colors=None, width=None) -> None:
        rec.send_columns(entity, indexes=index or idx,
                         columns=rr.Scalars.columns(scalars=np.asarray(values, float)))
        rec.log(entity, rr.SeriesLines(names=list(names), colors=colors, widths=width),
                static=True)  # fmt: skip

    def markers(entity, times, label, color) -> None:
        times = np.asarray(times, float)
        if times.size:
            rec.send_columns(entity, indexes=[time_column(times)],
                             columns=rr.Scalars.columns(scalars=np.zeros(times.size)))
            rec.log(entity, rr.SeriesPoints(names=[label], colors=[color], markers=["diamond"],
                                            marker_sizes=[6.0]), static=True)  # fmt: skip

    m = mech.model
    scalars("joints", np.column_stack([cols[f"q_{j}"] for j in mech.joints]),
            [f"q {j} ({_unit(m, j, 'rad', 'm')})" for j in mech.joints])  # fmt: skip
    scalars("torques", np.column_stack([cols[f"tau_{j}"] for j in mech.actuated]),
            [f"τ {j} ({_unit(m, j, 'N m', 'N')})" for j in mech.actuated])  # fmt: skip
    scalars("F0/applied", cols["F0"], ["F0 along the singular direction (N)"], colors=[C_F0],
            width=[2.0])  # fmt: skip
    if scenario.control.method == "paper" and t.size:
        F = float(scenario.control.F0_max)
        scalars("F0/limit", np.array([[F, -F]] * 2), [f"+F0* = {F:g} N", f"−F0* = {-F:g} N"],
                index=span, colors=[C_LIMIT, C_LIMIT])  # fmt: skip
    txt = ", ".join(f"{x:.3f}" for x in planned_asc) or "none"
    markers("F0/asc", planned_asc, f"planned ASC (t = {txt} s)", C_ASC)
    txt = ", ".join(f"{x:.3f}" for x in run.crossings) or "none"
    markers("F0/crossing", run.crossings, f"crossing of this run (t = {txt} s)", C_CROSS)
    scalars("asc/measure", cols["asc_measure"], [f"ASC measure of {'-'.join(mech.actuated)} "
            "(det Φ_P / Π‖cols‖)"], colors=[C_F0])  # fmt: skip
    if t.size:
        scalars("asc/zero", np.zeros(2), ["ASC (measure 0)"], index=span, colors=[C_LIMIT])
    markers("asc/crossing", run.crossings, "crossing of this run", C_CROSS)
    scalars("deviation/task", 1e3 * cols["dev_task_m"], ["|x − x*| of the task point (mm)"],
            colors=[(31, 119, 180)])  # fmt: skip
    scalars("closure/residual", cols["closure_residual"], ["largest |Φ| of the closure (m)"])
    rec.log("summary", rr.TextDocument(_markdown(summary), media_type="text/markdown"),
            static=True)  # fmt: skip


def _markdown(s: dict) -> str:
    lines = ["| key | value |", "|---|---|"]
    for k, v in s.items():
        if isinstance(v, float):
            v = f"{v:.6g}"
        elif isinstance(v, list):
            v = ", ".join(f"{x:.6g}" if isinstance(x, float) else str(x) for x in v) or "none"
        lines.append(f"| {k} | {v} |")
    return "\n".join(lines)


def _frames(run, mech, k: np.ndarray):
    """Per drawn frame: the segments, the joints' anchors and the task site (x-y)."""
    model = mech.model
    data = mujoco.MjData(model)
    sid = model.site(mech.task_site).id
    segs, anchors, site = [], [], []
    cols = None
    for i in k:
        data.qpos[:] = run.q[i]
        mujoco.mj_kinematics(model, data)
        s, cols = scene_segments(model, data)
        segs.append(s)
        anchors.append(data.xanchor[:, :2].copy())
        site.append(data.site_xpos[sid, :2].copy())
    return segs, anchors, np.array(site).reshape(-1, 2), cols


def _send_scene(rec, run, mech, scenario, rate_hz: float) -> None:
    import rerun as rr

    from experiments.mechanism.route import mechanism_plan

    rec.log("scene/world", rr.Transform3D(mat3x3=[[1, 0, 0], [0, -1, 0], [0, 0, 1]]),
            static=True)  # fmt: skip
    plan = mechanism_plan(mech, scenario.trajectory)
    tp = np.linspace(0.0, plan.duration, 201)
    planned = np.array([plan.target(x)[:2] for x in tp])
    rec.log("scene/world/path_planned", rr.LineStrips2D([planned], colors=[(150, 150, 150)],
            radii=0.0015), static=True)  # fmt: skip
    k = scene_indices(run.t, rate_hz)
    if k.size == 0:
        return
    segs, anchors, site, colours = _frames(run, mech, k)
    n, ns = len(k), segs[0].shape[0]
    idx = [time_column(run.t[k])]
    if ns:
        rec.send_columns("scene/world/links", indexes=idx,
                         columns=rr.LineStrips2D.columns(strips=np.concatenate(segs))
                         .partition([ns] * n))  # fmt: skip
        rec.log("scene/world/links", rr.LineStrips2D.from_fields(
            colors=colours, radii=0.004), static=True)  # fmt: skip
    na = anchors[0].shape[0]
    rec.send_columns("scene/world/joints", indexes=idx,
                     columns=rr.Points2D.columns(positions=np.concatenate(anchors))
                     .partition([na] * n))  # fmt: skip
    rec.log("scene/world/joints", rr.Points2D.from_fields(radii=0.005, colors=[(40, 40, 40)]),
            static=True)  # fmt: skip
    rec.send_columns("scene/world/task", indexes=idx,
                     columns=rr.Points2D.columns(positions=site))
    rec.log("scene/world/task", rr.Points2D.from_fields(radii=0.007, colors=[(214, 39, 40)],
            labels=[mech.task_site]), static=True)  # fmt: skip
    target = np.array([plan.target(x)[:2] for x in run.t[k]])
    rec.send_columns("scene/world/task_planned", indexes=idx,
                     columns=rr.Points2D.columns(positions=target))
    rec.log("scene/world/task_planned", rr.Points2D.from_fields(
        radii=0.006, colors=[(160, 160, 160)], labels=["planned"]), static=True)  # fmt: skip
    send_trail(rec, site, run.t[k], C_PATH, 0.0015)


def scene_bounds(run, mech, scenario, margin: float = 0.03) -> tuple[list[float], list[float]]:
    """(x_range, y_range) of the 2D view: every drawn point over the run and the planned
    path, with a margin; y in the view's downward axis."""
    from experiments.mechanism.route import mechanism_plan

    k = scene_indices(run.t, 10.0)
    pts = [np.array([mechanism_plan(mech, scenario.trajectory).target(x)[:2]
                     for x in (0.0, scenario.trajectory.duration)])]  # fmt: skip
    if k.size:
        segs, anchors, site, _ = _frames(run, mech, k)
        pts += [s.reshape(-1, 2) for s in segs] + anchors + [site]
    xy = np.concatenate(pts)
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    (x0, y0), (x1, y1) = xy.min(axis=0) - margin, xy.max(axis=0) + margin
    return [float(x0), float(x1)], [float(-y1), float(-y0)]


def _blueprint(run, mech, scenario, cols):
    import rerun.blueprint as rrb

    def ts(origin, name, contents="$origin/**", axis_y=None):
        return rrb.TimeSeriesView(origin=origin, contents=contents, name=name, axis_y=axis_y,
                                  plot_legend=rrb.PlotLegend("LeftTop"))  # fmt: skip

    x_range, y_range = scene_bounds(run, mech, scenario)
    if scenario.control.method == "paper":
        F = float(scenario.control.F0_max)
        f0_axis = rrb.ScalarAxis(range=(-3 * F, 3 * F))
        f0_name = f"F0 (N), ±F0* = {F:g} N (axis ±3 F0*)"
    else:
        f0 = np.abs(cols["F0"][np.isfinite(cols["F0"])])
        F = (float(np.percentile(f0, 99)) if f0.size else 1.0) or 1.0
        f0_axis = rrb.ScalarAxis(range=(-1.2 * F, 1.2 * F))
        f0_name = "F0 (N), method none: unbounded"
    name = Path(str(mech.path)).name
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(origin="scene", name=f"{name}: links, joints, task point "
                                  "(planned: grey) (m)",
                                  visual_bounds=rrb.VisualBounds2D(x_range=x_range,
                                                                   y_range=y_range)),
                rrb.Tabs(
                    ts("deviation", "task deviation |x − x*| (mm)"),
                    rrb.TextDocumentView(origin="summary", name="run summary"),
                    ts("closure", "closure residual |Φ| (m)"),
                ),
                row_shares=[3, 2],
            ),
            rrb.Vertical(
                ts("F0", f0_name, axis_y=f0_axis),
                ts("asc", f"ASC measure of {'-'.join(mech.actuated)} (0: the ASC)"),
                rrb.Tabs(ts("torques", "motor torques (N m)"), ts("joints", "joints q (rad)")),
                row_shares=[3, 2, 4],
            ),
            column_shares=[2, 3],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed"),
    )
