"""One entry for every run: a built-in method or a controller of the contract, in MuJoCo or
on the analytic model.

``control.controller`` set: the user's controller through its supplier (Python, C, ZeroMQ;
experiments/plugins), judged by :mod:`experiments.sim.contract_run` (MuJoCo) or
:mod:`experiments.sim.analytic_plant` (the model); a C library runs in native code where the
native path is available. Not set: the built-in ``control.method`` through
:func:`experiments.sim.simulate.run_mujoco` or :func:`controller.planner.simulate`.
"""

from __future__ import annotations

from controller.contract import controller_kind
from controller.params import Scenario
from controller.result import RunResult

__all__ = ["run_scenario", "is_user_controller", "uses_contract"]


def is_user_controller(scenario: Scenario) -> bool:
    """True if the scenario names a controller of its own (control.controller)."""
    return scenario.control.controller is not None


def uses_contract(scenario: Scenario) -> bool:
    """True if the run goes through the contract's loop and judge: a user controller, or the
    baseline method "pd" (controller/methods/pd.py)."""
    return is_user_controller(scenario) or scenario.control.method == "pd"


def _baseline(scenario: Scenario):
    """The factory of method "pd" (a controller of the contract)."""
    from controller.methods.pd import JointPD

    c = scenario.control

    def pd(spec):
        return JointPD(spec, c.pd_kp, c.pd_kd)

    pd.__qualname__ = f"method pd (kp {c.pd_kp:g} N m/rad, kd {c.pd_kd:g} N m s/rad)"
    return pd


def run_scenario(scenario: Scenario, simulator: str = "mujoco", progress: bool = False,
                 t_end: float | None = None, record_dt: float = 0.001) -> RunResult:  # fmt: skip
    """The run of a scenario: simulator "mujoco" (run) or "analytic" (plan).

    Raises:
        ControllerLoadError: a user controller cannot be loaded (bad input).
    """
    if scenario.control.method == "pd" and not is_user_controller(scenario):
        if simulator == "analytic":
            from experiments.sim.analytic_plant import run_analytic

            return run_analytic(scenario, controller=_baseline(scenario), record_dt=record_dt,
                                t_end=t_end)  # fmt: skip
        from experiments.sim.contract_run import run_contract

        return run_contract(scenario, controller=_baseline(scenario), record_dt=record_dt,
                            t_end=t_end, progress=progress)  # fmt: skip
    if not is_user_controller(scenario):
        if simulator == "analytic":
            from controller.planner import simulate

            return simulate(scenario)
        from experiments.sim.simulate import run_mujoco

        return run_mujoco(scenario, progress=progress, t_end=t_end, record_dt=record_dt)
    if simulator == "analytic":
        from experiments.sim.analytic_plant import run_analytic

        return run_analytic(scenario, record_dt=record_dt, t_end=t_end)
    if controller_kind(scenario.control.controller) == "c":
        try:
            from experiments.plugins.c_native import run_c_native
        except ImportError:
            run_c_native = None
        if run_c_native is not None:
            return run_c_native(scenario, record_dt=record_dt, t_end=t_end)
    from experiments.sim.contract_run import run_contract

    return run_contract(scenario, record_dt=record_dt, t_end=t_end, progress=progress)
