"""MuJoCo runs of a mechanism: the built-in numerical law (experiments/mechanism/law.py) or a
controller of the contract, on the plant and judge of experiments/mechanism/plant.py.

:func:`run_mechanism` is the built-in law's run: the law
(experiments.mechanism.contract.NumericalLaw) at every simulator step (a controller at the
simulator's rate: rate_hz = 0, its torques held over the step), driven by the same loop as a
user controller (experiments.sim.contract_run.drive). Per step the verdict from the new
state: finite, no MuJoCo warning, the ASC measure of the actuated set and its sign changes,
the task deviation |x − x*|, the closure residual. A crossing with method "none" ends the
run as an error (the torques there are unbounded); with "paper" it is reported and the run
goes on. Peaks are over every step. :func:`run_contract_mechanism` runs a scenario's
control.controller (or a given Python controller) on the same plant.
"""

from __future__ import annotations

from dataclasses import replace

from experiments.mechanism.law import start_state
from experiments.mechanism.result import MechanismRun, run_summary
from experiments.mechanism.route import Plan

__all__ = ["MechanismRun", "run_mechanism", "run_contract_mechanism", "mechanism_run",
           "write_run", "run_summary", "start_state"]  # fmt: skip


def plan_scenario(mech, plan: Plan, scenario=None):
    """A scenario of the mechanism and the plan (start, velocity padded to three numbers):
    the given one with its system.mjcf and [trajectory] replaced, else the defaults'."""
    from controller.params import Scenario

    scn = Scenario() if scenario is None else scenario
    pad = lambda v: tuple(float(x) for x in v) + (0.0,) * (3 - len(v))  # noqa: E731
    return replace(
        scn, system=replace(scn.system, mjcf=str(mech.path), task_site=mech.task_site),
        trajectory=replace(scn.trajectory, start=pad(plan.start), velocity=pad(plan.velocity),
                           duration=float(plan.duration)),
    )  # fmt: skip


def run_mechanism(mech, plan: Plan, method: str = "paper", F0_max: float = 5.0,
                  kp: float = 100.0, kd: float = 20.0, record_every: int = 4,
                  torque_weights=None, scenario=None, law=None) -> MechanismRun:  # fmt: skip
    """Simulate the plan in MuJoCo with the numerical law (module text; method "redundant":
    law.evaluate_redundant with torque_weights, one per motor, default all 1).

    Args:
        law: an experiments.mechanism.options.MechanismLaw of this mechanism, plan and
            method (its PD's coordinates, neighbourhood, bound and internal force) instead
            of the task PD's law of kp, kd, F0_max.
        scenario: a resolved scenario whose [plant] (torque_limit, mass_scale, mjcf,
            joint_damping) and [sensors] apply (its system.mjcf and [trajectory] are replaced
            by mech and plan, its clock by the simulator's rate); default: none.
    """
    if law is not None and law.method != method:
        raise ValueError(f"run_mechanism: law.method {law.method!r} is not {method!r}")
    scn = plan_scenario(mech, plan, scenario)
    scn = replace(scn, control=replace(scn.control, rate_hz=0.0, delay_s=0.0, params={},
                                       controller=None, method=method, F0_max=F0_max,
                                       kp=kp, kd=kd))  # fmt: skip
    return _builtin_run(mech, scn, record_every, torque_weights, law)


def _builtin_run(mech, scn, record_every: int, torque_weights=None, law=None) -> MechanismRun:
    """The numerical law of scn.control (method, F0_max, kp, kd; or law, a MechanismLaw) as a
    contract controller on the plant of scn, at scn's clock (rate_hz = 0: every simulator
    step); the F0 column the law's own, a crossing with method "none" an error."""
    from experiments.mechanism.contract import NumericalLaw
    from experiments.mechanism.plant import MechanismPlant
    from experiments.plugins.base import PythonSupplier
    from experiments.sim.contract_run import drive

    c = scn.control
    from experiments.mechanism import model as _model

    if hasattr(_model, "check_method"):  # more motors than dof: method "redundant" only
        _model.check_method(mech, c.method)
    scn = replace(scn, control=replace(c, params={}, controller=None))
    plant = MechanismPlant(scn, mech, record_every=record_every, law_F0=True,
                           stop_at_crossing=(c.method == "none"), table=False)  # fmt: skip
    keys = dict(method=c.method, F0_max=float(c.F0_max), kp=c.kp, kd=c.kd)
    if torque_weights is not None:
        keys["torque_weights"] = torque_weights
    ctrl = NumericalLaw(plant.spec, keys, mech=mech, law=law)
    sup = PythonSupplier(ctrl, plant.spec, "NumericalLaw")
    plant.f0_index = sup.diagnostics.index("F0")
    return drive(plant, sup)


def run_contract_mechanism(scenario, controller=None, record_every: int = 4,
                           mech=None) -> MechanismRun:  # fmt: skip
    """One MuJoCo run of a mechanism's scenario with a controller of the contract: the
    given Python controller (an instance, or a class called with the spec), else the
    scenario's control.controller (Python, C library, ZeroMQ endpoint).

    Raises:
        ControllerLoadError: the controller cannot be loaded or created.
        ScenarioError: a [plant] or [checks] key does not fit the file.
    """
    from experiments.mechanism.model import load_mechanism
    from experiments.mechanism.plant import MechanismPlant
    from experiments.plugins.base import open_controller
    from experiments.sim.contract_run import drive

    if mech is None:
        mech = load_mechanism(scenario.system.mjcf, scenario.system.task_site)
    plant = MechanismPlant(scenario, mech, record_every=record_every)
    sup = open_controller(plant.scenario, plant.spec, controller)
    try:
        return drive(plant, sup)
    finally:
        sup.close()


def write_run(run: MechanismRun, mech, scenario, out, summary: dict | None = None, *,
              timeseries: bool = True) -> None:
    """A mechanism run's folder: scenario.toml (the resolved scenario), provenance.json (the
    code version, the controller's reference and sha256), timeseries.csv (t, every joint's
    q, the motors' applied τ, F0, F0_judge, tau_cmd_<motor>, the controller's diag_<name>,
    the task deviation, the closure residual), the run's extra files
    (controller_traceback.txt) and, last, summary.json (summary, default
    :func:`run_summary`; a folder without it is not a result). timeseries=False leaves out
    timeseries.csv (a large study's ``--no-timeseries``)."""
    from pathlib import Path

    from experiments.output.atomic import atomic_write
    from experiments.output.folders import write_json

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    extra = dict(run.extra)
    judge = ["F0_judge"] if run.F0_judge is not None else []
    head = ["t", *(f"q_{j}" for j in mech.joints), *(f"tau_{j}" for j in mech.actuated),
            "F0", *judge, *extra, "dev_task_m", "closure_residual"]  # fmt: skip
    lines = [",".join(head)]
    for k in range(len(run.t)):
        vals = [run.t[k], *run.q[k], *run.tau[k], run.F0[k]]
        if judge:
            vals.append(run.F0_judge[k])
        vals += [c[k] for c in extra.values()]
        vals += [run.deviation[k], run.closure[k]]
        lines.append(",".join(repr(float(v)) for v in vals))
    if timeseries:
        atomic_write(out / "timeseries.csv", ("\n".join(lines) + "\n").encode())
    else:
        (out / "timeseries.csv").unlink(missing_ok=True)
    for name, data in run.files.items():
        atomic_write(out / name, data)
    from controller.scenario import scenario_to_toml

    atomic_write(out / "scenario.toml", scenario_to_toml(scenario).encode())
    from experiments.output.folders import json_bytes, provenance

    atomic_write(out / "provenance.json", json_bytes(provenance(scenario)))
    write_json(out / "summary.json", run_summary(run, mech, scenario) if summary is None
               else summary)  # fmt: skip


def mechanism_run(scenario, controller=None, record_dt: float | None = None) -> MechanismRun:
    """A mechanism scenario's run as the run command makes it: control.controller (or the
    given Python controller) on the contract, else the built-in numerical law of
    control.method; record_dt (s) in whole simulator steps (default every 4th step)."""
    from experiments.mechanism.contract import check_mechanism_keys
    from experiments.mechanism.model import load_mechanism

    mech = load_mechanism(scenario.system.mjcf, scenario.system.task_site)
    scenario = check_mechanism_keys(scenario, mech)
    every = 4 if record_dt is None else max(1, round(record_dt / mech.model.opt.timestep))
    if scenario.control.controller is None and controller is None:
        from experiments.mechanism.options import law_for_scenario
        from experiments.mechanism.route import mechanism_plan

        law = law_for_scenario(mech, mechanism_plan(mech, scenario.trajectory), scenario)
        return _builtin_run(mech, scenario, every, law=law)
    return run_contract_mechanism(scenario, controller=controller, record_every=every, mech=mech)
