"""A mechanism's run folder with everything a run folder of the pair holds.

:func:`write_mechanism_outputs` writes, in this order: ``recording.rrd`` (unless record is
False; experiments/output/mech_record.py), ``video.mp4`` (with video;
experiments/output/mech_video.py), ``scenario.toml`` (the resolved scenario: what a study
compares to resume), ``provenance.json``, then experiments.mechanism.run.write_run's
``timeseries.csv`` and ``summary.json``, whose summary is then completed by the keys below
(summary.json stays the last file written: a folder without it is not a result):

- ``asc_planned_s``: the planned motion's ASC times (route.crossings: what ``asc`` prints), s;
- ``max_abs_torque_per_motor``: {motor joint: peak |τ|}, over every step where the run
  records it per motor (MechanismRun.max_abs_torque_joint), else over the samples of
  timeseries.csv (every 4th step of a MuJoCo run; max_abs_torque is over every step);
- ``kind``: "mujoco" (a MuJoCo run) or "model" (``plan``: the law on its model, no mj_step).

:func:`mechanism_result` runs one scenario of system.mjcf (experiments.mechanism.run's
``mechanism_run`` where it exists: the run command's own run, with [plant] and
controllers); :func:`write_study_member` is the study engine's run of one member
(experiments/commands/study.py run_one calls it for a scenario with system.mjcf, in the
temporary folder it renames when complete, as for the pair).
"""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["mechanism_result", "write_mechanism_outputs", "write_study_member", "summary_line"]

MODEL_SIMULATOR = "none (plan: the law integrated on its model, MuJoCo's functions, no mj_step)"


def mechanism_result(scenario, kind: str = "mujoco"):
    """(mech, run, planned ASC times) of a scenario with system.mjcf: a MuJoCo run
    (experiments.mechanism.run.run_mechanism) or, kind "model", the model run of ``plan``
    (experiments.mechanism.plan.plan_mechanism at sim.plan_timestep)."""
    from experiments.mechanism.model import load_mechanism
    from experiments.mechanism.route import crossings, mechanism_plan

    mech = load_mechanism(scenario.system.mjcf, scenario.system.task_site)
    plan = mechanism_plan(mech, scenario.trajectory)
    c = scenario.control
    # (method "redundant" with its default weights, as `run` calls it: control.torque_weights
    # are the pair's six joints')
    extra: dict = {}
    if kind == "model":
        from experiments.mechanism.plan import plan_mechanism

        run = plan_mechanism(mech, plan, method=c.method, F0_max=float(c.F0_max), kp=c.kp,
                             kd=c.kd, dt=float(scenario.sim.plan_timestep),
                             **extra)  # fmt: skip
    else:
        from experiments.mechanism import run as runs

        if hasattr(runs, "mechanism_run"):  # the run command's own ([plant], controllers)
            run = runs.mechanism_run(scenario)
        else:
            run = runs.run_mechanism(mech, plan, method=c.method, F0_max=float(c.F0_max),
                                     kp=c.kp, kd=c.kd, **extra)  # fmt: skip
    planned = crossings(mech, plan, dt=float(scenario.sim.plan_timestep) * 10)
    return mech, run, planned


def _extra(run, mech, planned: list[float], kind: str) -> dict[str, Any]:
    """The keys added to run_summary's (module text)."""
    every = getattr(run, "max_abs_torque_joint", None)  # over every step, where the run has it
    peaks = dict(every) if every else {
        j: (float(np.max(np.abs(run.tau[:, i]))) if len(run.t) else None)
        for i, j in enumerate(mech.actuated)}  # fmt: skip
    out: dict[str, Any] = {"asc_planned_s": [round(float(t), 9) for t in planned],
                           "max_abs_torque_per_motor": peaks, "kind": kind}  # fmt: skip
    if kind == "model":
        out["simulator"] = MODEL_SIMULATOR
        out["timestep_s"] = float(np.median(np.diff(run.t))) if len(run.t) > 1 else None
    return out


def write_mechanism_outputs(run, mech, scenario, out: Path, *, record: bool = True,
                            video: bool = False, planned: list[float] | None = None,
                            kind: str = "mujoco", properties: dict | None = None,
                            name: str | None = None, timeseries: bool = True) -> dict:  # fmt: skip
    """Write the run folder (module text); returns the summary written."""
    from experiments.mechanism.run import run_summary, write_run

    out = Path(out)
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").unlink(missing_ok=True)
    from experiments.output.folders import remove_stale

    remove_stale(out, record=record, video=video and len(run.t) > 0, files=run.files)
    summary = {**run_summary(run, mech, scenario), **_extra(run, mech, planned or [], kind)}
    written: list[Path] = []
    try:
        if record:
            from experiments.output.mech_record import write_mechanism_recording
            from experiments.output.record import RECORDING_NAME

            written.append(out / RECORDING_NAME)
            write_mechanism_recording(run, mech, scenario, out / RECORDING_NAME, summary,
                                      properties, name, planned)  # fmt: skip
        if video and len(run.t):
            from experiments.output.mech_video import write_mechanism_video
            from experiments.output.video import VIDEO_NAME

            written.append(out / VIDEO_NAME)
            write_mechanism_video(run, mech, scenario, out / VIDEO_NAME)
        write_run(run, mech, scenario, out, summary=summary,
                  timeseries=timeseries)  # summary.json last
    except BaseException:
        for p in [*written, *(out / n for n in ("timeseries.csv", "scenario.toml",
                                                "provenance.json", "summary.json"))]:
            with contextlib.suppress(OSError):
                p.unlink(missing_ok=True)
        if created:
            with contextlib.suppress(OSError):
                out.rmdir()
        raise
    return summary


def write_study_member(spec, folder: Path, *, record: bool = True, video: bool = False,
                       timeseries: bool = True) -> dict:
    """One member of a study (a sweep's width) for a scenario with system.mjcf: the MuJoCo
    run written into folder with the files asked for (experiments.commands.study.Outputs;
    study.run_one writes it under a temporary name and renames it); returns its summary."""
    mech, run, planned = mechanism_result(spec.scenario)
    props = {"run": spec.name, **{k: v for k, v in spec.params.items() if v is not None}}
    return write_mechanism_outputs(run, mech, spec.scenario, folder, record=record,
                                   video=video, planned=planned, properties=props,
                                   name=spec.name, timeseries=timeseries)  # fmt: skip


def summary_line(out, mech, run, summary: dict, what: str) -> str:
    """The printed line of a mechanism run or plan (what: "method paper", "controller REF", or
    a method's name alone)."""
    cross = ", ".join(f"{t:.4f}" for t in run.crossings) or "none"
    f0 = (f"{run.max_abs_F0:.4g} N" if np.isfinite(run.F0).any() or not len(run.F0)
          else "- (no force is bounded)")  # method redundant: F0 NaN
    planned = ", ".join(f"{t:.4f}" for t in summary.get("asc_planned_s", []))
    planned = f"{planned} s" if planned else "none"
    tau = ", ".join(f"{j} {v:.3f}" for j, v in summary["max_abs_torque_per_motor"].items()
                    if v is not None)  # fmt: skip
    return (f"{out}: completed={run.completed} mechanism {Path(str(mech.path)).name} "
            f"({'-'.join(mech.actuated)}, {what}) planned ASC t={planned} "
            f"(crossed: {cross}); max|tau| {run.max_abs_tau:.4g} ({tau}); max|F0| {f0}; "
            f"max task deviation {1e3 * run.max_deviation:.3g} mm")
