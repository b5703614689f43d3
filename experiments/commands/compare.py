"""``asc-testbed compare``: every ASC remedy on the same motion in MuJoCo, in one table.

    asc-testbed compare [SCENARIO.toml] [--set ...] --out DIR [--methods paper,none,...]
                        [--redundant-set L1-L2-R1-R2] [--no-record] [--quiet]

The scenario gives the motion, the system and the nominal (non-redundant) actuation set; each
method overrides only ``control.method`` (and, for "redundant", ``control.actuated``):

* "consistent": derived for L1-L2-R1 (eq. 49); left out for another nominal set ("paper"
  works for every 3-joint set, controller/internal_force.py);
* "none": the plain PD law on the nominal set: expected to fail at its ASC;
* "redundant": ``--redundant-set`` or, by default, the nominal set plus the passive joint that
  keeps it best conditioned over the planned motion
  (:func:`controller.methods.redundant.best_extra_joint`; L1-L2-R1 + R2 on the paper motion);
* "switch": the nominal set with ``control.switch_sets`` as candidates;
* "optimal": the collocation passage of each ASC window (any 3-joint set; solved once and
  cached, controller/methods/optimal.py);
* "lqr": the time-varying LQR on ``control.lqr_reference`` ("consistent" needs L1-L2-R1: left
  out for another nominal set).

Writes ``DIR/<method>/`` (a run folder of :func:`experiments.output.folders.write_run`, plus
``recording.rrd`` from :func:`experiments.output.record.write_recording`),
``DIR/compare.csv`` with the columns of :data:`COLUMNS` (also printed), ``DIR/compare.json``
(the rows with each run's error and per-joint peaks), ``DIR/compare.png`` and ``DIR/compare.rrd``
(every method overlaid, experiments/output/overlay.py). Exit status 0
when the table is written, whatever the runs' completion (a failed "none" is a result), 2 for
bad input.

For a mechanism of system.mjcf (docs/mechanisms.md) the methods are "none", "paper" and, where
the mechanism has an extra motor and the numerical route its law, "redundant"
(:func:`compare_mechanism`): the same files, with the mechanism's columns
(:data:`MECH_COLUMNS`).
"""

from __future__ import annotations

import argparse
import errno
import os
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np

from controller.actuation import ActuationSet
from controller.errors import ScenarioError, TestbedError
from controller.grasp import TABLE_KEYS
from controller.law import PAPER_SET
from controller.methods.redundant import best_extra_joint
from controller.params import Scenario
from controller.result import RunResult
from controller.scenario import load_scenario, scenario_to_toml

__all__ = [
    "METHODS",
    "COLUMNS",
    "method_overrides",
    "method_scenarios",
    "parse_controllers",
    "table_row",
    "compare",
    "format_table",
    "add_compare_parser",
    "cmd_compare",
]

METHODS = ("paper", "none", "redundant", "switch", "consistent", "optimal", "lqr", "pd")
"""The methods compared, in table order."""

COLUMNS = (
    "method",
    "completed",
    "energy_J",
    "max_abs_torque_Nm",
    "max_path_deviation_m",
    "rms_path_deviation_m",
    "max_abs_F0_N",
    "checks_passed",
)
"""Columns of compare.csv: energy ∫Σ|τω|dt (J), largest |τ| over all joints (N m), peak and
RMS over the samples of |P - P*| (m), peak |F0| (N); checks_passed: the run passed the checks
of its [checks] (controller/checks.py). Peaks are over every step and law call."""


def method_overrides(
    base: Scenario, methods=METHODS, redundant_set: ActuationSet | None = None,
    controllers: dict[str, str] | None = None,
) -> tuple[dict[str, list[str]], dict[str, str]]:
    """The --set overrides that turn base into each method's scenario, and the methods left
    out with the reason; controllers (name -> control.controller reference) are rows of their
    own beside the methods, on the nominal set."""
    nominal = ActuationSet(tuple(base.control.actuated))
    if nominal.redundant:
        raise ScenarioError(
            f"compare needs a non-redundant nominal set in control.actuated, got {nominal.name}"
        )
    out, skipped = {}, {}
    for m in methods:
        if m not in METHODS:
            raise ScenarioError(
                f"--methods: unknown method {m!r}; methods are {', '.join(METHODS)}"
            )
        if m == "consistent" and nominal != PAPER_SET:
            skipped[m] = f"derived for {PAPER_SET.name} only (nominal set {nominal.name})"
            continue
        if m == "lqr" and base.control.lqr_reference == "consistent" and nominal != PAPER_SET:
            skipped[m] = (f"lqr_reference = 'consistent' is derived for {PAPER_SET.name} only "
                          f"(nominal set {nominal.name})")  # fmt: skip
            continue
        sets = [f"control.method={m}"]
        if m == "redundant":
            R = redundant_set or ActuationSet((*nominal.joints, best_extra_joint(base)))
            if not R.redundant:
                raise ScenarioError(f"--redundant-set {R.name}: needs 4-6 joints")
            sets.append(f"control.actuated={list(R.joints)!r}".replace("'", '"'))
        out[m] = sets
    for name, ref in (controllers or {}).items():
        if name in out or name in METHODS:
            raise ScenarioError(f"--controller {name}: the name of a built-in method; choose "
                                "another")  # fmt: skip
        if not name.replace("-", "_").isidentifier():
            raise ScenarioError(f"--controller {name}={ref}: the name must be a plain word")
        out[name] = [f"control.controller={_quote(ref)}"]
    return out, skipped


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def parse_controllers(items: list[str] | None) -> dict[str, str]:
    """--controller NAME=REF options as a mapping; relative files made absolute (from the
    working directory)."""
    from controller.contract import controller_kind, with_base_dir

    out: dict[str, str] = {}
    for item in items or []:
        name, eq, ref = item.partition("=")
        if not eq or not name.strip() or not ref.strip():
            raise ScenarioError(f"--controller {item!r}: expected NAME=REF, e.g. "
                                "mine=my_law.py:MyLaw")  # fmt: skip
        try:
            controller_kind(ref.strip())
        except ValueError as exc:
            raise ScenarioError(f"--controller {item}: {exc}") from None
        out[name.strip()] = with_base_dir(ref.strip(), Path.cwd())
    return out


def method_scenarios(
    base: Scenario, methods=METHODS, redundant_set: ActuationSet | None = None,
    controllers: dict[str, str] | None = None,
) -> tuple[dict[str, Scenario], dict[str, str]]:
    """The scenario of each method and controller (validated by load_scenario), and the
    methods left out with the reason."""
    sets, skipped = method_overrides(base, methods, redundant_set, controllers)
    # the built-in methods' rows run the built-in laws, never the base's own controller
    c = base.control
    plain = replace(base, control=replace(c, controller=None, launch=(), launch_dir=None,
                                          allow_network=False))  # fmt: skip
    texts = {False: scenario_to_toml(plain), True: scenario_to_toml(base)}
    return {m: load_scenario(texts[m in (controllers or {})], f"compare ({m})", s)
            for m, s in sets.items()}, skipped  # fmt: skip


def table_row(method: str, result: RunResult) -> dict[str, object]:
    """One row of compare.csv from a run (NaN where nothing finite was sampled)."""
    s = result.summary()
    dev = result.path_deviation()
    peaks = [v for v in s["max_abs_torque_Nm"].values() if v is not None]
    nan = float("nan")
    return {
        "method": method,
        "completed": bool(s["completed"]),
        "energy_J": float(s["energy_J"]),
        "max_abs_torque_Nm": max(peaks) if peaks else nan,
        "max_path_deviation_m": nan if s["max_path_deviation_m"] is None
        else float(s["max_path_deviation_m"]),
        "rms_path_deviation_m": float(np.sqrt(np.mean(dev**2))) if dev.size else nan,
        "max_abs_F0_N": nan if s["max_abs_F0_N"] is None else float(s["max_abs_F0_N"]),
        "checks_passed": bool(s["checks_passed"]),
        **({k: s[k] for k in GRASP_COLUMNS} if "max_slip_m" in s else {}),
    }


GRASP_COLUMNS = TABLE_KEYS
"""The frictional grasp's columns (controller.grasp.TABLE_KEYS, docs/grasp.md), added to the
rows and compare.csv when [grasp] model = "friction"."""


def compare(
    base: Scenario,
    out: Path,
    methods=METHODS,
    redundant_set: ActuationSet | None = None,
    record: bool = True,
    progress: bool = False,
    t_end: float | None = None,
    video: bool = False,
    controllers: dict[str, str] | None = None,
) -> tuple[list[dict[str, object]], dict[str, RunResult], dict[str, str]]:
    """Run every method in MuJoCo, write the folders, the table and the figure.

    Returns:
        (rows, results by method, skipped methods with the reason).
    """
    from experiments.output.compare_figure import write_figure
    from experiments.output.folders import write_json, write_outputs
    from experiments.sim.dispatch import run_scenario

    out = Path(out)
    scenarios, skipped = method_scenarios(base, methods, redundant_set, controllers)
    from experiments.output.progress import Progress
    from experiments.plugins.base import check_loadable

    for scn in scenarios.values():  # an unloadable controller: one line before any run
        check_loadable(scn)
    rows_by, results_by, details_by = {}, {}, {}
    bar = Progress(len(scenarios), "compare", enabled=progress)
    from experiments.commands.study import WorkerDied, _native_code, run_isolated
    from experiments.commands.sweep_spec import RunSpec

    _check_rows(out, scenarios)
    _clean_stages(out)
    final, stage = out, _stage(out)
    out = stage
    try:
        # the controllers' rows first: what only their runs can find out (a constructor
        # that raises, a ZeroMQ controller that does not answer) stops the command before
        # the built-ins have run; nothing reaches --out unless every row ran (_promote)
        order = sorted(scenarios, key=lambda m: scenarios[m].control.controller is None)
        for m in order:
            scn = scenarios[m]
            if _native_code(RunSpec(m, (), {}, scn)):  # a C library: a crash costs its row
                try:
                    result = run_isolated(scn, t_end)
                except WorkerDied as exc:
                    rows_by[m] = _dead_row(m, str(exc))
                    details_by[m] = {**rows_by[m], "error": str(exc)}
                    bar.update(1, failed=True, note=f"{m}: {exc}")
                    continue
            else:
                result = run_scenario(scn, t_end=t_end)
            props = {"method": m, "actuated": result.actuation.name}
            write_outputs(result, out / m, record=record, properties=props, name=m,
                          video=video)  # fmt: skip
            results_by[m] = result
            rows_by[m] = table_row(m, result)
            s = result.summary()
            details_by[m] = {**rows_by[m], "actuated": s["actuated"], "error": s["error"],
                             "max_abs_torque_Nm_per_joint": s["max_abs_torque_Nm"]}  # fmt: skip
            bar.update(1, failed=not result.completed,
                       note=f"{m}: {'ok' if result.completed else 'not completed'}")
        bar.close()  # (again in finally for a stop: close is idempotent)
        rows = [rows_by[m] for m in scenarios]  # the table in the methods' order
        details = [details_by[m] for m in scenarios]
        results = {m: results_by[m] for m in scenarios if m in results_by}
        _write_csv(out / "compare.csv", rows)
        if record:
            from experiments.output.overlay import write_overlay

            write_overlay([(m, out / m) for m in results], out / "compare.rrd",
                          title="compare", F0_ref=base.control.F0_max,
                          kind="compare")  # fmt: skip
        write_json(out / "compare.json", {"rows": details, "skipped": skipped})
        write_figure(results, out / "compare.png")
        _promote(stage, final)
        if not record:  # an earlier compare's overlay would show rows this one does not have
            (final / "compare.rrd").unlink(missing_ok=True)
    finally:
        bar.close()
        shutil.rmtree(stage, ignore_errors=True)
    return rows, results, skipped


def _stage(out: Path) -> Path:
    """An empty folder that compare writes into: ``out/.compare-tmp-<pid>`` where out is a
    folder already (on its file system, and writable where out is), else
    ``.<name>.compare-tmp-<pid>`` in out's nearest existing parent (check_out_dir found it
    writable), so that a compare stopped by bad input leaves no new folder."""
    if out.is_dir():
        stage = out / f".compare-tmp-{os.getpid()}"
    else:
        parent = out.parent
        while not parent.exists():
            parent = parent.parent
        stage = parent / f".{out.name}.compare-tmp-{os.getpid()}"
    shutil.rmtree(stage, ignore_errors=True)
    stage.mkdir()
    return stage


def _promote(stage: Path, out: Path) -> None:
    """Move what compare wrote into stage to out. A run folder goes into out/<row> file by
    file, as a run writes its folder: each file replaces an earlier run's of that name, the
    earlier run's files this one did not write (experiments.output.folders.RUN_FILES: its
    recording with --no-record, its video, a traceback) are removed, summary.json comes last,
    and any other file there (a user's own, e.g. the controller's source in a folder of its
    row's name) stays. A file of compare's (compare.csv, ...) replaces the earlier one."""
    from experiments.output.folders import RUN_FILES

    out.mkdir(parents=True, exist_ok=True)
    for entry in sorted(stage.iterdir()):  # (a stage inside out is no entry of its own)
        dst = out / entry.name
        if not entry.is_dir():
            _move(entry, dst)
            continue
        dst.mkdir(exist_ok=True)
        (dst / "summary.json").unlink(missing_ok=True)
        for name in RUN_FILES:
            if not (entry / name).exists():
                (dst / name).unlink(missing_ok=True)
        files = sorted(entry.iterdir(), key=lambda f: f.name == "summary.json")
        for f in files:
            _move(f, dst / f.name)


def _move(src: Path, dst: Path) -> None:
    """src to dst, replacing it (a copy where they are on other devices)."""
    try:
        os.replace(src, dst)
    except OSError as exc:
        if exc.errno != errno.EXDEV:
            raise
        shutil.move(str(src), str(dst))


def _check_rows(out: Path, names) -> None:
    """Refuse before any run a row whose folder in out is a file (compare writes its run
    folder there)."""
    for m in names:
        p = out / m
        if p.exists() and not p.is_dir():
            raise TestbedError(f"--out {out}: {p} exists and is not a folder (compare writes "
                               f"its row {m!r} there)")  # fmt: skip


def _clean_stages(out: Path) -> None:
    """Remove the staging folders a compare killed before its clean-up left in out (their
    process is gone), so that no later view or compare finds them."""
    for p in out.glob(".compare-tmp-*") if out.is_dir() else ():
        try:
            pid = int(p.name.rsplit("-", 1)[1])
            os.kill(pid, 0)
        except (ValueError, ProcessLookupError):
            shutil.rmtree(p, ignore_errors=True)
        except PermissionError:  # another user's live process
            pass


MECH_METHODS = ("none", "paper", "redundant")
"""The methods compared for a mechanism of system.mjcf, in table order ("redundant" where
the mechanism has more motors than degrees of freedom and the numerical route has its law)."""

MECH_COLUMNS = ("method", "completed", "max_abs_torque", "max_abs_F0_N", "max_task_deviation_m",
                "rms_task_deviation_m", "asc_crossings_s", "error")  # fmt: skip
"""Columns of a mechanism's compare.csv (then max_abs_torque_<motor joint>): peaks over every
step (max_abs_torque N m, max_abs_F0_N N, max_task_deviation_m m); per motor and the RMS of
|x − x*| over the samples of timeseries.csv."""


def redundant_problem(mech) -> str | None:
    """Why method "redundant" cannot run on the mechanism (None: it can): it needs more motors
    than the chain's degrees of freedom (Mechanism.redundant) and the numerical route's
    redundant law (experiments.mechanism.law.evaluate_redundant, issue 27)."""
    from experiments.mechanism import law

    if not hasattr(law, "evaluate_redundant"):
        return "the numerical route has no redundant law yet (law.evaluate_redundant)"
    dof = getattr(mech, "dof", None) or len(mech.actuated)
    if len(mech.actuated) <= dof:
        return (f"{len(mech.actuated)} motors for {dof} degrees of freedom: no extra motor "
                "(a file with one more motor takes it, e.g. mjcf/five_bar_redundant.xml)")
    return None


def method_problem(mech, method: str) -> str | None:
    """Why a method cannot run on the mechanism (None: it can): "redundant" as
    :func:`redundant_problem`; "none" and "paper" solve one torque per degree of freedom, so a
    redundantly actuated file takes neither."""
    if method == "redundant":
        return redundant_problem(mech)
    if getattr(mech, "redundant", False):
        return (f"{len(mech.actuated)} motors on {mech.dof} degrees of freedom: method "
                f"{method!r} takes one motor per degree of freedom")
    return None


def compare_mechanism(base: Scenario, out: Path, methods=MECH_METHODS, record: bool = True,
                      progress: bool = False, video: bool = False
                      ) -> tuple[list[dict[str, object]], dict, dict[str, str]]:  # fmt: skip
    """compare for a mechanism of system.mjcf: one MuJoCo run per method
    (experiments/output/mechanism.py), DIR/<method>/, compare.csv (MECH_COLUMNS),
    compare.json, compare.png, compare.rrd. Returns (rows, runs by method, left out)."""
    from experiments.mechanism.model import load_mechanism
    from experiments.output.folders import write_json
    from experiments.output.mech_figures import compare_figure
    from experiments.output.mechanism import mechanism_result, write_mechanism_outputs
    from experiments.output.progress import Progress

    out = Path(out)
    mech = load_mechanism(base.system.mjcf, base.system.task_site)
    skipped: dict[str, str] = {}
    todo = []
    for m in methods:
        if m not in MECH_METHODS:
            skipped[m] = (f"a method of the paper's pair (a mechanism of system.mjcf takes "
                          f"{', '.join(MECH_METHODS)})")  # fmt: skip
        elif (why := method_problem(mech, m)) is not None:
            skipped[m] = why
        else:
            todo.append(m)
    rows: list[dict[str, object]] = []
    runs: dict = {}
    planned: list[float] = []
    bar = Progress(len(todo), "compare", enabled=progress)
    for m in todo:
        # the built-in methods' rows run the built-in laws, never the base's own controller
        scn = replace(base, control=replace(base.control, method=m, controller=None))
        mech, run, planned = mechanism_result(scn)
        s = write_mechanism_outputs(run, mech, scn, out / m, record=record, video=video,
                                    planned=planned, properties={"method": m}, name=m)
        runs[m] = (run, mech.actuated)
        dev = run.deviation
        rows.append({
            "method": m, "completed": run.completed, "max_abs_torque": run.max_abs_tau,
            "max_abs_F0_N": run.max_abs_F0 if np.isfinite(run.F0).any() else None,
            "max_task_deviation_m": run.max_deviation,
            "rms_task_deviation_m": float(np.sqrt(np.mean(dev**2))) if dev.size else None,
            "asc_crossings_s": list(run.crossings), "error": run.error,
            **{f"max_abs_torque_{j}": v for j, v in s["max_abs_torque_per_motor"].items()},
        })  # fmt: skip
        bar.update(1, failed=not run.completed,
                   note=f"{m}: {'ok' if run.completed else 'not completed'}")  # fmt: skip
    bar.close()
    from experiments.output.folders import write_rows_csv

    motors = [f"max_abs_torque_{j}" for j in mech.actuated]
    write_rows_csv(out / "compare.csv", rows, list(MECH_COLUMNS) + motors)
    write_json(out / "compare.json", {"rows": rows, "skipped": skipped,
                                      "asc_planned_s": planned})  # fmt: skip
    if runs:
        compare_figure(runs, planned, out / "compare.png",
                       f"compare on {Path(base.system.mjcf).name} ({'-'.join(mech.actuated)})")
        if record:
            from experiments.output.mech_overlay import write_mechanism_overlay

            write_mechanism_overlay([(m, out / m) for m in runs], out / "compare.rrd",
                                    "compare", F0_ref=float(base.control.F0_max),
                                    kind="compare")  # fmt: skip
    if not (runs and record):  # none of an earlier compare's overlay (or figure) stays
        (out / "compare.rrd").unlink(missing_ok=True)
        if not runs:
            (out / "compare.png").unlink(missing_ok=True)
    return rows, runs, skipped


def format_mechanism_table(rows: list[dict[str, object]]) -> str:
    """A mechanism's compare table: peak |τ| (over every step; per motor over the samples),
    peak |F0|, task deviation (mm), crossings."""
    motors = [k for k in (rows[0] if rows else {}) if k.startswith("max_abs_torque_")]
    head = ("method", "completed", "max|τ|", *(f"|τ| {k[15:]}" for k in motors), "max|F0| N",
            "max dev mm", "rms dev mm", "crossings s")  # fmt: skip

    def g(v, fmt=".4g", scale=1.0):
        return "-" if v is None else format(scale * float(v), fmt)

    body = [(str(r["method"]), "true" if r["completed"] else "false", g(r["max_abs_torque"]),
             *(g(r[k]) for k in motors), g(r["max_abs_F0_N"]),
             g(r["max_task_deviation_m"], scale=1e3), g(r["rms_task_deviation_m"], scale=1e3),
             " ".join(f"{x:.4f}" for x in r["asc_crossings_s"]) or "none")
            for r in rows]  # fmt: skip
    w = [max(len(x[i]) for x in [head, *body]) for i in range(len(head))]
    return "\n".join("  ".join(c.rjust(w[i]) for i, c in enumerate(x)) for x in [head, *body])


def _cmd_compare_mechanism(args, base: Scenario, out: Path, video: bool) -> int:
    given = args.methods != ",".join(METHODS)  # the default list is the pair's
    methods = tuple(m.strip() for m in args.methods.split(",") if m.strip()) if given \
        else MECH_METHODS
    if args.controller or args.redundant_set:
        raise ScenarioError("compare on a mechanism of system.mjcf takes --methods only "
                            "(--controller, --redundant-set are the pair's)")  # fmt: skip
    rows, runs, skipped = compare_mechanism(base, out, methods, record=not args.no_record,
                                            progress=not args.quiet, video=video)  # fmt: skip
    print(format_mechanism_table(rows))
    for r in rows:
        if not r["completed"]:
            print(f"  {r['method']}: not completed: {r['error']}")
    for m, why in skipped.items():
        print(f"  {m}: left out: {why}")
    print(f"{out / 'compare.csv'}; figure {out / 'compare.png'}; run folders {out}/<method>/")
    _note_others(out, [r["method"] for r in rows])
    return 0


def _note_others(out: Path, names) -> None:
    """One line naming the run folders in out that are not rows of this compare (an earlier
    compare's, left as they were: they are in neither compare.csv nor compare.rrd, but
    ``asc-testbed view out`` opens their recordings too)."""
    names = set(names)
    others = sorted(d.name for d in Path(out).iterdir()
                    if d.is_dir() and not d.name.startswith(".") and d.name not in names
                    and (d / "summary.json").is_file())  # fmt: skip
    if others:
        print(f"  also in {out}, not rows of this compare (an earlier run's, left as they "
              f"were; `asc-testbed view {out}` opens them too): "
              + ", ".join(f"{n}/" for n in others))


def _dead_row(method: str, reason: str) -> dict[str, object]:
    """The row of a run whose process died: not completed, no numbers."""
    nan = float("nan")
    return {"method": method, "completed": False, "energy_J": nan, "max_abs_torque_Nm": nan,
            "max_path_deviation_m": nan, "rms_path_deviation_m": nan, "max_abs_F0_N": nan,
            "checks_passed": False, "error": reason}  # fmt: skip


def _write_csv(path: Path, rows: list[dict[str, object]]) -> None:
    from experiments.output.folders import write_rows_csv

    grasp = any("max_slip_m" in r for r in rows)
    write_rows_csv(path, rows, list(COLUMNS) + (list(GRASP_COLUMNS) if grasp else []))


def format_table(rows: list[dict[str, object]]) -> str:
    """The rows as an aligned text table (deviations in mm)."""
    head = ("method", "completed", "energy J", "max|tau| N m", "max dev mm", "rms dev mm",
            "max|F0| N")  # fmt: skip
    body = [
        (
            str(r["method"]),
            "true" if r["completed"] else "false",
            f"{r['energy_J']:.4g}",
            f"{r['max_abs_torque_Nm']:.4g}",
            f"{1e3 * r['max_path_deviation_m']:.4g}",
            f"{1e3 * r['rms_path_deviation_m']:.4g}",
            f"{r['max_abs_F0_N']:.4g}",
        )
        for r in rows
    ]
    if any("max_slip_m" in r for r in rows):  # the frictional grasp
        head = (*head, "slip mm", "margin", "slipped s", "dropped")

        def g(r, k, fmt):
            v = r.get(k)
            return "–" if v is None or v != v else format(v, fmt)

        body = [(*b, g(r, "max_slip_m", ".3g") if r.get("max_slip_m") is None
                 else f"{1e3 * r['max_slip_m']:.3g}", g(r, "min_grasp_margin", ".3f"),
                 g(r, "slip_onset_s", ".3f"), "yes" if r.get("dropped") else "no")
                for b, r in zip(body, rows, strict=True)]  # fmt: skip
    w = [max(len(x[i]) for x in [head, *body]) for i in range(len(head))]
    return "\n".join("  ".join(c.rjust(w[i]) for i, c in enumerate(x)) for x in [head, *body])


def add_compare_parser(sub) -> None:
    """Register ``compare`` on an argparse subparsers object."""
    p = sub.add_parser(
        "compare", help="all ASC remedies on the same motion in MuJoCo",
        description="For a mechanism of system.mjcf (docs/mechanisms.md) the methods are "
        "none, paper and, where it has an extra motor and the numerical route its law, "
        "redundant; the table has its motors' peaks, F0, the task deviation and the "
        "crossings.",
    )  # fmt: skip
    p.add_argument("scenario", nargs="?", help="scenario TOML (default: the paper scenario)")
    p.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE",
                   help="override one key (TOML value syntax; repeatable)")  # fmt: skip
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--methods", default=",".join(METHODS),
                   help=f"comma-separated subset of {','.join(METHODS)}")  # fmt: skip
    p.add_argument("--redundant-set", metavar="SET",
                   help="joints of method redundant, e.g. L1-L2-R1-R2 (default: nominal set "
                   "+ the best-conditioned extra joint)")  # fmt: skip
    p.add_argument("--controller", action="append", metavar="NAME=REF",
                   help="a controller of your own beside the methods (a row NAME; REF as "
                   "control.controller; repeatable)")  # fmt: skip
    p.add_argument("--no-record", action="store_true", help="no rerun recordings")
    from experiments.commands.common import add_video_args

    add_video_args(p)
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=cmd_compare)


def cmd_compare(args: argparse.Namespace) -> int:
    """Run the comparison; print the table and where it is."""
    from experiments.commands.common import early_video_backend, scenario_from_args

    early_video_backend(args)
    base = scenario_from_args(args, mechanism=True)
    if base.system.mjcf is not None:  # a mechanism of the user's (docs/mechanisms.md)
        from experiments.commands.common import prepare_video
        from experiments.output.folders import check_out_dir

        out = check_out_dir(args.out)
        return _cmd_compare_mechanism(args, base, out, prepare_video(args))
    methods = tuple(m.strip() for m in args.methods.split(",") if m.strip())
    controllers = parse_controllers(args.controller)
    if not methods and not controllers:
        raise TestbedError("--methods: no method given")
    red = None
    if args.redundant_set:
        try:
            red = ActuationSet.parse(args.redundant_set)
        except TestbedError as exc:
            raise TestbedError(f"--redundant-set {args.redundant_set}: {exc}") from None
    from experiments.output.folders import check_out_dir

    out = check_out_dir(args.out)
    from experiments.commands.common import prepare_video

    video = prepare_video(args)
    rows, results, skipped = compare(
        base, out, methods, red, record=not args.no_record, progress=not args.quiet,
        video=video, controllers=controllers,
    )
    print(format_table(rows))
    for m, r in results.items():
        if not r.completed:
            print(f"  {m}: not completed: {r.error}")
    for row in rows:
        if row["method"] not in results:
            print(f"  {row['method']}: {row['error']}")
    for m, why in skipped.items():
        print(f"  {m}: left out: {why}")
    print(f"{out / 'compare.csv'}; figure {out / 'compare.png'}; run folders {out}/<method>/")
    _note_others(out, [row["method"] for row in rows])
    return 0
