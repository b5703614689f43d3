r"""rerun recordings of one run (one ``.rrd`` per run).

Each run gets its own :class:`rerun.RecordingStream` (never the global recording) with a
common application id, a recording id derived from the run's parameters (uuid5, so a rerun of
the same scenario gets the same id), the swept parameters as recording properties, and a
default blueprint in which each view answers one question (docs/recordings.md, with
screenshots of the real viewer). Every entity is sent as buffered columns, one
``send_columns`` call per entity, on the duration timeline ``time``:

=================================  ========================================================
entity                             content
=================================  ========================================================
``wrist/{L,R}/force/analytic``     λx, λy of each wrist from the analytic law, N
``wrist/{L,R}/force/mujoco``       the same from MuJoCo's wrist sensors (MuJoCo runs only), N
``wrist/{L,R}/moment/...``         λm, analytic and MuJoCo, N m
``F0/raw``                         F0 of eq. 57, N. Non-finite samples (±inf at an ASC) are
                                   not sent as values: each is a ``Clear`` at its time, which
                                   rerun's plots draw as a hole in the line.
``F0/applied``                     F0 acting (eq. 58 inside the neighbourhood), N
``F0/limit``                       +F0*, −F0* (methods that bound F0), N
``F0/asc``, ``F0/crossing``        markers at the planned ASC and at the chain's actual
                                   crossings (from the per-step monitor), on F0 = 0
``neighbourhood``                  state lane: "inside" while eq. 58 (or the method's
                                   guard) is active, "outside" otherwise
``deviation/P``                    path deviation \|P − P*\|, mm; ``deviation/limit`` the
                                   [checks] limit if one is set
``torques``                        actuator torques, one series per motor, N m;
                                   ``torques/limit`` the [checks] limit(s)
``energy``                         energy so far ∫Σ\|τω\|dt (as ``controller.energy``), J
``summary``                        the run's summary and checks as a text document
``scene/world/arms``               both arms and the object (B-P-D) as 2D line strips, m
``scene/world/joints``             joint axes, wrists and P as points, m
``scene/world/object_planned``     the object at its planned pose (grey), m
``scene/world/path_actual``        the path of P travelled so far, m
``scene/world/path_planned``       the planned path of P (static), m
=================================  ========================================================

The 2D drawing is down-sampled to ``scene_rate_hz`` (50 Hz). The data are logged in world
coordinates (y up); ``scene/world`` carries a static transform that flips y, because rerun's
2D view draws +y downwards.
"""

from __future__ import annotations

import errno
import json
import os
import uuid
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from controller.energy import power
from controller.kinematics import joint_positions
from controller.result import LAMBDA_NAMES, RunResult
from controller.scenario import scenario_to_toml

__all__ = [
    "RECORDING_NAME",
    "time_column",
    "APPLICATION_ID",
    "write_recording",
    "write_stream",
    "recording_id",
    "energy_so_far",
    "scene_indices",
]

RECORDING_NAME = "recording.rrd"
"""File name of the recording inside a run folder."""

APPLICATION_ID = "asc-testbed"
"""Common application id of every recording (one blueprint for all runs in the viewer)."""

_NAMESPACE = uuid.UUID("6f1d3c9e-2b4a-5c8d-9e0f-a1b2c3d4e5f6")
"""uuid5 namespace of the recording ids (arbitrary, fixed)."""

_ARM_COLOURS = {"L": (31, 119, 180), "R": (214, 39, 40), "object": (60, 60, 60)}


def recording_id(
    result: RunResult, properties: Mapping[str, object], application_id: str = APPLICATION_ID
) -> str:
    """Deterministic recording id: uuid5 of the application id, the properties, the fully
    resolved scenario and the simulator (analytic or MuJoCo)."""
    key = json.dumps(
        {
            "application_id": application_id,
            "properties": {k: _jsonable(v) for k, v in properties.items()},
            "scenario": scenario_to_toml(result.scenario),
            "source": _source(result),
        },
        sort_keys=True,
    )
    return str(uuid.uuid5(_NAMESPACE, key))


def energy_so_far(result: RunResult) -> tuple[np.ndarray, np.ndarray]:
    """(t, E(t)): cumulative ∫Σ|τ_i ω_i| dt by the trapezoidal rule, J.

    Over the samples with finite torques, as :func:`controller.energy.actuator_energy` in the
    summary, so E at the last sample equals summary()["energy_J"].
    """
    ok = np.all(np.isfinite(result.tau), axis=1)
    t = result.t[ok]
    p = np.abs(power(result.tau[ok], result.omega()[ok])).sum(axis=-1)
    e = np.zeros_like(t)
    if t.size > 1:
        e[1:] = np.cumsum(0.5 * (p[1:] + p[:-1]) * np.diff(t))
    return t, e


def write_recording(
    result: RunResult,
    path: Path,
    properties: dict[str, object],
    application_id: str = APPLICATION_ID,
    recording_name: str | None = None,
    *,
    scene_rate_hz: float = 50.0,
    summary: dict[str, object] | None = None,
) -> Path:
    """Write one run as a rerun recording to ``path`` (.rrd). Returns the path.

    Args:
        result: the run.
        path: the .rrd file; written under a temporary name beside it and renamed when
            complete, so a half-written file never exists under this name.
        properties: the swept parameters (name → number, string, bool or list), stored as
            the recording property ``parameters``.
        application_id: rerun application id shared by all runs.
        recording_name: name shown in the viewer (default: the name of path's folder).
        scene_rate_hz: rate of the 2D drawing, Hz.
        summary: ``result.summary()`` if the caller has it already (write_outputs computes
            it once for the recording and summary.json), else computed here.
    """
    import rerun as rr

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    name = recording_name or path.resolve().parent.name
    rec = rr.RecordingStream(
        application_id, recording_id=recording_id(result, properties, application_id)
    )

    s = summary if summary is not None else result.summary()

    def send() -> None:
        rec.send_recording_name(name)
        rec.send_property("parameters", rr.AnyValues(**_property_values(properties)))
        rec.send_property("summary", rr.AnyValues(**_summary_values(result, s)))
        _send_series(rec, result, s)
        _send_scene(rec, result, scene_rate_hz)

    return write_stream(rec, path, _blueprint(result), send)


def write_stream(rec, path: Path, blueprint, send) -> Path:
    """Encode what ``send()`` sends to rec, with blueprint as its default, in memory and write
    it to path atomically (experiments.output.atomic); rec is disconnected after. A write that
    fails is an OSError naming why (:func:`_writer_failure`).

    In memory, not through rerun's file sink (``RecordingStream.save``): that sink writes from
    a thread of its own, which on a full disk died and left ``flush`` waiting for good (the
    test suite hung twice so); here a full disk is the write's own OSError."""
    from experiments.output.atomic import atomic_write

    path = Path(path)
    try:
        stream = rec.binary_stream()
        rec.send_blueprint(blueprint, make_active=False, make_default=True)
        send()
        data = stream.read(flush=True, flush_timeout_sec=FLUSH_TIMEOUT_S)
    finally:
        rec.disconnect()
    if not data:
        raise OSError(errno.EIO, "the rerun recording came out empty", str(path))
    try:
        atomic_write(path, data)
    except OSError as exc:
        raise _writer_failure(path, exc) from None
    return path


FLUSH_TIMEOUT_S = 600.0
"""At most this long for rerun to encode a recording in memory (seconds; a 10 s run takes
about 0.1 s): a stuck encoder becomes an error, never a hang."""


def _writer_failure(path: Path, exc: OSError) -> OSError:
    """The OSError of a recording that could not be written, naming why: no space, no
    folder, or no permission."""
    import shutil

    folder = path.parent
    if not folder.is_dir():
        return OSError(errno.ENOENT, "the output folder vanished while the recording was "
                       "written", str(folder))  # fmt: skip
    if exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS) or not os.access(folder, os.W_OK):
        return OSError(errno.EACCES, "the output folder is not writable", str(folder))
    try:
        free = shutil.disk_usage(folder).free
    except OSError:
        free = 0
    if exc.errno in (errno.ENOSPC, errno.EDQUOT) or free < 16 << 20:
        return OSError(errno.ENOSPC, f"No space left on device ({free} bytes free; the rerun "
                       "recording could not be written)", str(path))  # fmt: skip
    return OSError(exc.errno or errno.EIO, f"the rerun recording could not be written: "
                   f"{exc.strerror or exc}", str(path))  # fmt: skip


# --- series -----------------------------------------------------------------------------


C_RAW, C_APPLIED, C_LIMIT, C_ASC, C_CROSS = (
    (31, 119, 180), (214, 39, 40), (150, 150, 150), (255, 191, 0), (148, 103, 189)
)
"""Series colours: F0 raw (eq. 57), applied (eq. 58), limits, planned ASC, actual crossings."""


def time_column(t):
    """rerun's duration timeline "time" at the times t (s), rounded to the nearest ns
    (rerun truncates float seconds: 2.05 s would become 2.049999999 s)."""
    import rerun as rr

    ns = np.round(np.asarray(t, dtype=float) * 1e9).astype("timedelta64[ns]")
    return rr.TimeColumn("time", duration=ns)


def f0_reference(result: RunResult) -> tuple[float, bool]:
    """(F_ref in N, bounded): the bound F0* of the run's method if it bounds F0 (method
    "paper": control.F0_max; "consistent", "optimal": its guard), else the 99th percentile of |F0|
    over the samples (the axis of the F0 view is ±3 F_ref either way). A controller of the
    contract (its summary names it) bounds nothing the testbed knows: its [checks]
    max_abs_F0_N if given, else the percentile."""
    method = result.scenario.control.method
    if "controller" in result.extra_summary:
        lim = result.scenario.checks.max_abs_F0_N
        if lim is not None:
            return float(lim), True
        f0 = np.abs(result.F0[np.isfinite(result.F0)])
        return (float(np.percentile(f0, 99)) if f0.size else 1.0) or 1.0, False
    if method == "paper":
        return float(result.scenario.control.F0_max), True
    guard = result.extra_summary.get("guard_F0_N")
    if method in ("consistent", "optimal") and guard:
        return float(guard), True
    f0 = np.abs(result.F0[np.isfinite(result.F0)])
    return (float(np.percentile(f0, 99)) if f0.size else 1.0) or 1.0, False


def neighbourhood_changes(t: np.ndarray, inside: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """(times, states): the first sample and every sample where the flag changes."""
    inside = np.asarray(inside, dtype=bool)
    if t.size == 0:
        return np.zeros(0), []
    k = np.r_[0, np.flatnonzero(inside[1:] != inside[:-1]) + 1]
    return t[k], ["inside" if inside[i] else "outside" for i in k]


def _send_series(rec, result: RunResult, s: dict[str, object]) -> None:
    import rerun as rr

    t = result.t
    idx = [time_column(t)]
    t_span = [time_column(np.array([t[0], t[-1]]) if t.size else t)]

    def scalars(entity, values, names, index=None, colors=None, width=None) -> None:
        values = np.asarray(values, dtype=float)
        rec.send_columns(entity, indexes=index or idx, columns=rr.Scalars.columns(scalars=values))
        rec.log(entity, rr.SeriesLines(names=list(names), colors=colors, widths=width),
                static=True)  # fmt: skip

    def markers(entity, times, name, color) -> None:
        times = np.asarray(times, dtype=float)
        if not times.size:
            return
        rec.send_columns(entity, indexes=[time_column(times)],
                         columns=rr.Scalars.columns(scalars=np.zeros(times.size)))  # fmt: skip
        rec.log(entity, rr.SeriesPoints(names=[name], colors=[color], markers=["diamond"],
                                        marker_sizes=[6.0]), static=True)  # fmt: skip

    user = "controller" in result.extra_summary  # a controller of the contract
    lam = {n: result.lam[:, i] for i, n in enumerate(LAMBDA_NAMES)}
    sources = (("mujoco", _mujoco_lambda(result) or lam),) if user else (
        ("analytic", lam), ("mujoco", _mujoco_lambda(result)))
    for src, cols in sources:
        if cols is None:
            continue
        for arm in ("L", "R"):
            scalars(
                f"wrist/{arm}/force/{src}",
                np.column_stack([cols[f"lam_{arm}_x"], cols[f"lam_{arm}_y"]]),
                [f"λx {arm} {src} (N)", f"λy {arm} {src} (N)"],
            )
            scalars(
                f"wrist/{arm}/moment/{src}",
                cols[f"lam_{arm}_m"],
                [f"λm {arm} {src} (N m)"],
            )

    if user:
        _send_controller(rec, result, scalars)
    raw = np.asarray(result.F0_raw, dtype=float)
    fin = np.isfinite(raw)
    if not user:  # a user controller: the judge's F0 from the wrist sensors only (below)
        scalars(
            "F0/raw",
            raw[fin],
            ["F0 raw, eq. 57 (N)"],
            index=[time_column(t[fin])],
            colors=[C_RAW],
        )
    if (~fin).any() and not user:  # holes in the plotted line where eq. 57 is not finite
        rec.send_columns(
            "F0/raw",
            indexes=[time_column(t[~fin])],
            columns=rr.Clear.columns(is_recursive=np.zeros(int((~fin).sum()), dtype=bool)),
        )
    scalars("F0/applied", result.F0, ["F0 of the actuated set from MuJoCo's wrist sensors (N)"
            if user else "F0 applied, eq. 58 (N)"], colors=[C_APPLIED], width=[2.0])  # fmt: skip
    F_ref, bounded = f0_reference(result)
    if bounded and t.size:
        what = "[checks] max_abs_F0_N" if user else "F0*"
        scalars("F0/limit", np.array([[F_ref, -F_ref]] * 2), [f"+{what} = {F_ref:g} N",
                f"−{what} = {-F_ref:g} N"], index=t_span, colors=[C_LIMIT, C_LIMIT])  # fmt: skip
    asc = ", ".join(f"{x:.3f}" for x in result.t_asc) or "none"
    markers("F0/asc", result.t_asc, f"planned ASC (t = {asc} s)", C_ASC)
    cross = [c["t_s"] for c in s.get("asc_crossings", [])]
    txt = ", ".join(f"{x:.3f}" for x in cross) or "none"
    markers("F0/crossing", cross, f"actual ASC crossing (t = {txt} s)", C_CROSS)
    tn, states = neighbourhood_changes(t, result.in_window)
    if states:
        rec.send_columns("neighbourhood", indexes=[time_column(tn)],
                         columns=rr.StateChange.columns(state=states))  # fmt: skip
    scalars("deviation/P", 1e3 * result.path_deviation(), ["|P − P*| (mm)"], colors=[C_RAW])
    chk = result.scenario.checks
    if chk.max_path_deviation_m is not None and t.size:
        lim = 1e3 * chk.max_path_deviation_m
        scalars("deviation/limit", np.full(2, lim), [f"[checks] limit {lim:g} mm"],
                index=t_span, colors=[C_LIMIT])  # fmt: skip
    joints = result.actuation.joints
    scalars("torques", result.tau, [f"τ {j} (N m)" for j in joints])
    if chk.max_abs_torque_Nm is not None and t.size:
        table = dict(chk.max_abs_torque_Nm) if isinstance(chk.max_abs_torque_Nm, tuple) else {
            "all": float(chk.max_abs_torque_Nm)}  # fmt: skip
        vals = [v for v in table.values() for v in (v, -v)]
        names = [f"{sgn}limit {j} {v:g} N m" for j, v in table.items() for sgn in "+−"]
        scalars("torques/limit", np.array([vals] * 2), names, index=t_span,
                colors=[C_LIMIT] * len(vals))  # fmt: skip
    te, e = energy_so_far(result)
    scalars("energy", e, ["energy ∫Σ|τω|dt (J)"], index=[time_column(te)])
    _send_grasp(result, scalars, t_span)
    rec.log("summary", rr.TextDocument(summary_markdown(s), media_type="text/markdown"),
            static=True)  # fmt: skip


def _send_grasp(result: RunResult, scalars, t_span) -> None:
    """The frictional grasp per gripper (experiments/sim/gripper.py): the pads' slip over the
    object (mm, with the slip tolerance) and the grasp margin (1 - the used fraction of the
    friction capacity; 0: the limit), grasp/<side>/slip and grasp/<side>/margin."""
    if "grasp_slip_L_m" not in result.extra:
        return
    g = result.scenario.grasp
    for side in ("L", "R"):
        scalars(f"grasp/slip/{side}", 1e3 * result.extra[f"grasp_slip_{side}_m"],
                [f"slip {side} (mm)"])  # fmt: skip
        scalars(f"grasp/margin/{side}", result.extra[f"grasp_margin_{side}"],
                [f"margin {side}"])  # fmt: skip
        scalars(f"grasp/force/{side}", result.extra[f"grasp_force_{side}_N"],
                [f"|F| transmitted {side} (N)"])  # fmt: skip
    if len(result.t):
        tol = 1e3 * g.slip_tolerance_m
        scalars("grasp/slip/tolerance", np.full(2, tol), [f"slip tolerance {tol:g} mm"],
                index=t_span, colors=[C_LIMIT])  # fmt: skip
        scalars("grasp/margin/limit", np.zeros(2), ["capacity (margin 0)"], index=t_span,
                colors=[C_LIMIT])  # fmt: skip
        cap = 2.0 * g.friction * g.grip_force_N
        scalars("grasp/force/capacity", np.full(2, cap), [f"2 μ F_g = {cap:g} N"],
                index=t_span, colors=[C_LIMIT])  # fmt: skip


def _send_controller(rec, result: RunResult, scalars) -> None:
    """A user controller's commanded torques (before the motors' clip) and its own
    diagnostics (controller/<name>), beside the applied torques."""
    joints = result.actuation.joints
    cmd = [result.extra.get(f"tau_cmd_{j}") for j in joints]
    if all(c is not None for c in cmd):
        scalars("torques/commanded", np.column_stack(cmd),
                [f"τ {j} commanded (N m)" for j in joints])  # fmt: skip
    for key in sorted(k for k in result.extra if k.startswith("diag_")):
        name = key[len("diag_"):]
        scalars(f"controller/{name}", result.extra[key], [f"{name} (controller's own)"])


def grasp_line(s: dict) -> str | None:
    """The frictional grasp's verdict in one line (docs/grasp.md), or None for the welds."""
    if "max_slip_m" not in s:
        return None
    what = ("dropped by " + str(s["drop_gripper"]) + f" at {s['drop_s']:.3f} s" if s["dropped"]
            else f"slipped ({s['slip_gripper']}) at {s['slip_onset_s']:.3f} s" if s["slipped"]
            else "held")  # fmt: skip
    return (f"grasp {what}: max slip {1e3 * s['max_slip_m']:.3g} mm, min margin "
            f"{s['min_grasp_margin']:.3f} (capacity {s['grasp_force_capacity_N']:g} N, "
            f"{s['grasp_moment_capacity_Nm']:g} N m)")


def summary_markdown(s: dict) -> str:
    """The run's summary as a short markdown document (the "run summary" view)."""

    def num(v, fmt=".4g"):
        return "–" if v is None else format(v, fmt)

    tau = ", ".join(f"{j} {num(v, '.3f')}" for j, v in (s.get("max_abs_torque_Nm") or {}).items())
    wins = "; ".join(f"{a:.4f}–{b:.4f}" for a, b in s.get("windows_s") or []) or "none"
    cross = "; ".join(f"{c['t_s']:.4f} s ({'covered' if c['covered'] else 'NOT covered'})"
                      for c in s.get("asc_crossings", [])) or "none"  # fmt: skip
    dev = s.get("max_path_deviation_m")
    lines = [
        f"**{'completed' if s['completed'] else 'NOT completed'}**"
        + (f": {s['error']}" if s.get("error") else ""),
        "",
        f"- method `{s['method']}`, motors {'-'.join(s['actuated'])}",
        f"- planned ASC t = {', '.join(f'{x:.4f}' for x in s['t_asc_s']) or 'none'} s; "
        f"neighbourhood {wins} s",
        f"- actual crossings: {cross}",
        f"- energy ∫Σ|τω|dt = {num(s['energy_J'], '.3f')} J",
        f"- peak |τ| (N m, every law call): {tau}",
        f"- peak |F0| = {num(s.get('max_abs_F0_N'), '.3f')} N; peak |P − P*| = "
        f"{num(None if dev is None else 1e3 * dev, '.2f')} mm",
    ]
    if s.get("max_weld_violation_m") is not None and "simulator" in s:
        lines.append(f"- weld violation ≤ {s['max_weld_violation_m']:.2g} m")
    if "max_slip_m" in s:
        lines.append(f"- {grasp_line(s)}")
    checks = [c for c in s.get("checks", []) if c["name"] != "require_completed"]
    if checks:
        lines += ["", "| check | limit | value | passed |", "|---|---|---|---|"]
        for c in checks:
            name = c["name"] + (f" {c['joint']}" if "joint" in c else "")
            lines.append(f"| {name} | {c['limit']:g} {c['unit']} | {num(c['value'])} | "
                         f"{c['passed']} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def _mujoco_lambda(result: RunResult) -> dict[str, np.ndarray] | None:
    keys = [f"mj_{n}" for n in LAMBDA_NAMES]
    if not all(k in result.extra for k in keys):
        return None
    return {n: np.asarray(result.extra[f"mj_{n}"], dtype=float) for n in LAMBDA_NAMES}


# --- 2D scene ---------------------------------------------------------------------------


def scene_indices(t: np.ndarray, rate_hz: float) -> np.ndarray:
    """Sample indices of the 2D drawing: every k-th sample for about rate_hz, and the last."""
    n = len(t)
    if n == 0:
        return np.zeros(0, dtype=int)
    dt = float(np.median(np.diff(t))) if n > 1 else 1.0
    step = max(1, int(round(1.0 / (rate_hz * dt)))) if dt > 0 else 1
    idx = np.arange(0, n, step)
    return idx if idx[-1] == n - 1 else np.append(idx, n - 1)


TRAIL_CHUNK = 50
"""Scene frames per entity of the travelled path (scene/world/path_actual/NNNN)."""


def trail_chunks(P: np.ndarray, chunk: int = TRAIL_CHUNK):
    """The travelled path of P as chunks: for chunk c (frames c0..c1-1) the growing strips
    P[s:k+1], k = c0..c1-1, s = max(c0 - 1, 0) (each chunk joins the previous one's last
    point). Under the viewer's latest-at query every chunk entity shows its last strip from
    its end on, so the union at any time is P[:k+1]: O(n · chunk) points in all instead of
    the O(n²) of one growing strip, with rerun's public API only."""
    n = len(P)
    for c0 in range(0, n, chunk):
        c1 = min(n, c0 + chunk)
        s = max(c0 - 1, 0)
        yield c0, c1, [np.ascontiguousarray(P[s:k + 1]) for k in range(c0, c1)]


def strips_array(strips: list[np.ndarray]):
    """Strips of 2D points (each (n_i, 2), m) as one Arrow array of rerun's LineStrip2D type,
    built at once: given a list, rerun converts it one strip at a time in Python (~50 µs a
    strip: 25 ms of the 10 s run's 501 trail frames). The same values (float32, as rerun
    stores them); tests/test_record.py compares it with rerun's own conversion."""
    import pyarrow as pa
    import rerun as rr

    dtype = rr.components.LineStrip2DBatch._ARROW_DATATYPE
    offsets = np.zeros(len(strips) + 1, dtype=np.int32)
    np.cumsum([len(x) for x in strips], out=offsets[1:])
    flat = (np.concatenate(strips) if strips else np.zeros((0, 2))).astype(np.float32).ravel()
    points = pa.FixedSizeListArray.from_arrays(pa.array(flat, type=pa.float32()),
                                               type=dtype.value_type)  # fmt: skip
    return pa.ListArray.from_arrays(pa.array(offsets), points, type=dtype)


def send_trail(rec, P: np.ndarray, t: np.ndarray, color, radius: float) -> None:
    """The travelled path P (n, 2) at the scene frames' times t (s) as
    scene/world/path_actual/NNNN, one entity per :func:`trail_chunks` chunk (the mechanisms'
    recordings too, experiments/output/mech_record.py)."""
    import rerun as rr

    for c0, c1, strips in trail_chunks(P):
        entity = f"scene/world/path_actual/{c0 // TRAIL_CHUNK:04d}"
        rec.send_columns(entity, indexes=[time_column(t[c0:c1])],
                         columns=rr.LineStrips2D.columns(strips=strips_array(strips)))  # fmt: skip
        rec.log(entity, rr.LineStrips2D.from_fields(colors=[color], radii=radius),
                static=True)  # fmt: skip


def _send_scene(rec, result: RunResult, rate_hz: float) -> None:
    import rerun as rr

    sys_ = result.scenario.system
    rec.log(
        "scene/world",
        rr.Transform3D(mat3x3=[[1, 0, 0], [0, -1, 0], [0, 0, 1]]),
        static=True,
    )
    pose, _ = result.planned()
    if len(pose):
        rec.log(
            "scene/world/path_planned",
            rr.LineStrips2D([pose[:, :2]], colors=[(150, 150, 150)], radii=0.002),
            static=True,
        )
    k = scene_indices(result.t, rate_hz)
    if k.size == 0:
        return
    q = result.q[k]
    jp = joint_positions(sys_, q)
    n = len(k)
    # (3 n, 3, 2): arm L, arm R, the object per frame, one array (rerun's numpy fast path)
    strips = np.stack([np.stack([jp["L1"], jp["L2"], jp["L3"]], axis=1),
                       np.stack([jp["R1"], jp["R2"], jp["R3"]], axis=1),
                       np.stack([jp["L3"], jp["P"], jp["R3"]], axis=1)], axis=1).reshape(-1, 3, 2)
    idx = [time_column(result.t[k])]
    rec.send_columns(
        "scene/world/arms",
        indexes=idx,
        columns=rr.LineStrips2D.columns(strips=strips).partition([3] * n),
    )
    rec.log(
        "scene/world/arms",
        rr.LineStrips2D.from_fields(
            colors=[_ARM_COLOURS["L"], _ARM_COLOURS["R"], _ARM_COLOURS["object"]],
            radii=0.005,
            labels=["arm L", "arm R", "object"],
        ),
        static=True,
    )
    names = ("L1", "L2", "L3", "R1", "R2", "R3", "P")
    pts = np.stack([jp[j] for j in names], axis=1).reshape(-1, 2)
    rec.send_columns(
        "scene/world/joints",
        indexes=idx,
        columns=rr.Points2D.columns(positions=pts).partition([len(names)] * n),
    )
    rec.log("scene/world/joints", rr.Points2D.from_fields(radii=0.008), static=True)
    P = q[:, 6:8]
    send_trail(rec, P, result.t[k], (44, 160, 44), 0.002)
    # the object at its planned pose: B* - P* - D* (grey, behind the actual one)
    pose = result.planned()[0][k]
    e = np.stack([np.cos(pose[:, 2]), np.sin(pose[:, 2])], axis=-1)
    ghost = np.stack([pose[:, :2] - sys_.b3 * e, pose[:, :2] + sys_.b3 * e], axis=1)
    rec.send_columns(
        "scene/world/object_planned",
        indexes=idx,
        columns=rr.LineStrips2D.columns(strips=ghost),
    )
    rec.log(
        "scene/world/object_planned",
        rr.LineStrips2D.from_fields(colors=[(170, 170, 170)], radii=0.003,
                                    labels=["object, planned"]),  # fmt: skip
        static=True,
    )


# --- blueprint, properties ----------------------------------------------------------------


def scene_bounds(result: RunResult, margin: float = 0.05) -> tuple[list[float], list[float]]:
    """(x_range, y_range) of the 2D view, m: every joint, wrist and P over the run and the
    planned path, with a margin; y in the view's downward axis (the scene flips y)."""
    jp = joint_positions(result.scenario.system, result.q) if result.t.size else {}
    pts = [v.reshape(-1, 2) for v in jp.values()] + [result.planned()[0][:, :2]]
    xy = np.concatenate(pts) if pts else np.zeros((1, 2))
    # x and y as columns of their own: numpy's reductions over an (n, 2) array's short axis
    # took 9 ms for the 80,000 points of a 10 s run, these 0.3 ms (the same numbers)
    x, y = xy[:, 0], xy[:, 1]
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = (x[ok], y[ok]) if ok.any() else (np.zeros(1), np.zeros(1))
    x0, x1, y0, y1 = x.min() - margin, x.max() + margin, y.min() - margin, y.max() + margin
    return [float(x0), float(x1)], [float(-y1), float(-y0)]


def _blueprint(result: RunResult):
    import rerun.blueprint as rrb

    def ts(origin: str, name: str, contents="$origin/**", axis_y=None):
        return rrb.TimeSeriesView(origin=origin, contents=contents, name=name, axis_y=axis_y,
                                  plot_legend=rrb.PlotLegend("LeftTop"))  # fmt: skip

    F_ref, bounded = f0_reference(result)
    f0_name = (f"F0 (N): raw eq. 57 (axis ±3 F0*), applied eq. 58, ±F0* = {F_ref:g} N"
               if bounded else "F0 = λR along link 2R (N)")  # fmt: skip
    if "controller" in result.extra_summary:
        f0_name = ("F0 of the actuated set from MuJoCo's wrist sensors (N)"
                   + (f", ±[checks] max_abs_F0_N = {F_ref:g} N" if bounded else ""))  # fmt: skip
    x_range, y_range = scene_bounds(result)
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(
                    origin="scene", name="arms, object (planned: grey), path of P (m)",
                    visual_bounds=rrb.VisualBounds2D(x_range=x_range, y_range=y_range),
                ),
                rrb.Tabs(
                    # a frictional grasp's slip and margin first: what such a run is about
                    *([ts("grasp/slip", "grasp: slip of the object per gripper (mm)"),
                       ts("grasp/margin", "grasp: margin per gripper (0 = friction limit)"),
                       ts("grasp/force", "grasp: force each gripper transmits (N)")]
                      if "grasp_slip_L_m" in result.extra else []),
                    ts("deviation", "path deviation |P − P*| (mm)"),
                    rrb.TextDocumentView(origin="summary", name="run summary"),
                    ts("energy", "energy so far (J)"),
                    *([ts("controller", "controller's diagnostics (its own claims)")]
                      if "controller" in result.extra_summary else []),
                ),
                row_shares=[3, 2],
            ),
            rrb.Vertical(
                rrb.Tabs(
                    ts("wrist/L/force", "wrist L force (N)"),
                    ts("wrist/R/force", "wrist R force (N)"),
                    ts("wrist", "wrist moments (N m)", "$origin/*/moment/**"),
                ),
                ts("F0", f0_name, axis_y=rrb.ScalarAxis(range=(-3 * F_ref, 3 * F_ref))),
                rrb.StateTimelineView(origin="neighbourhood", name="neighbourhood (eq. 58)"),
                ts("torques", "actuator torques (N m)"),
                row_shares=[3, 3, 1, 3],
            ),
            column_shares=[2, 3],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed"),
    )


def _jsonable(v: object) -> object:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_jsonable(x) for x in v]
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    return v


def _property_values(properties: Mapping[str, object]) -> dict[str, object]:
    """Property values as Arrow arrays: bool, float64 (numbers), list of float64 (lists of
    numbers) or string (None as "none", anything else as its JSON text).

    Passing Arrow arrays bypasses rerun's process-wide AnyValues type cache, which would drop
    a value whose type differs from an earlier recording's (e.g. window "" then [t0, t1]).
    """
    import pyarrow as pa

    out: dict[str, object] = {}
    for k, v in properties.items():
        v = _jsonable(v)
        if isinstance(v, bool):
            out[k] = pa.array([v], type=pa.bool_())
        elif isinstance(v, (int, float)):
            out[k] = pa.array([float(v)], type=pa.float64())
        elif (
            isinstance(v, list)
            and v
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
        ):
            out[k] = pa.array([float(x) for x in v], type=pa.float64())
        else:
            text = "none" if v is None else v if isinstance(v, str) else json.dumps(v)
            out[k] = pa.array([text], type=pa.string())
    return out


def _source(result: RunResult) -> str:
    return "mujoco" if _mujoco_lambda(result) is not None else "analytic"


def _summary_values(result: RunResult, s: dict[str, object]) -> dict[str, object]:
    win = s["window_s"]
    return _property_values(
        {
            "source": _source(result),
            "completed": bool(s["completed"]),
            "n_samples": int(s["n_samples"]),
            "energy_J": float(s["energy_J"]),
            "max_path_deviation_m": s["max_path_deviation_m"],
            "max_abs_F0_N": s["max_abs_F0_N"],
            "t_asc_s": ", ".join(f"{x:.4f}" for x in s["t_asc_s"]) or "none",
            "neighbourhood_s": f"{win[0]:.4f}-{win[1]:.4f}" if win else "none",
            "error": s["error"],
        }
    )
