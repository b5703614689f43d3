"""The law of a scenario's ``control.method`` (paper section 7: the three remedies of an ASC;
"optimal" and "lqr" after Bordalba et al., T-RO 2023 and IROS 2018).

=============  =========================================  ======================================
method         law                                        what it does
=============  =========================================  ======================================
"paper"        :class:`controller.law.ASCLaw`             bounded F0 (eq. 58), deviations (56)
"none"         :class:`controller.law.ASCLaw`             plain PD, any set (fails at an ASC)
"redundant"    :class:`.redundant.RedundantLaw`           4-6 joints, weighted minimum norm
"switch"       :class:`.switching.SwitchLaw`              hand over between non-redundant sets
"consistent"   :class:`.consistent.ConsistentLaw`         plan corrected to satisfy eq. 49
"optimal"      :class:`.optimal.OptimalLaw`               collocation passage, computed torque
"lqr"          :class:`.lqr.LqrLaw`                       time-varying LQR on a consistent plan
=============  =========================================  ======================================

Every law has the same interface (``evaluate(t, θR, θ̇R) -> LawOutput``, ``plan``, ``S``,
``windows``, ``in_window``, ``extra_columns``, ``extra_summary``), so the analytic planner and
the MuJoCo control callback run all of them unchanged.
"""

from __future__ import annotations

from controller.law import ASCLaw
from controller.params import Scenario

__all__ = ["make_law"]


def make_law(scenario: Scenario) -> ASCLaw:
    """A fresh law for the scenario's method (stateful laws: one per run)."""
    method = scenario.control.method
    if method == "pd":
        from controller.errors import ScenarioError

        raise ScenarioError(
            "control.method = 'pd' runs as a controller of the contract "
            "(controller/methods/pd.py through experiments.sim.dispatch.run_scenario), not as "
            "a law of the control callback"
        )
    if method == "redundant":
        from controller.methods.redundant import RedundantLaw

        return RedundantLaw(scenario)
    if method == "switch":
        from controller.methods.switching import SwitchLaw

        return SwitchLaw(scenario)
    if method == "consistent":
        from controller.methods.consistent import ConsistentLaw

        return ConsistentLaw(scenario)
    if method == "optimal":
        from controller.methods.optimal import OptimalLaw

        return OptimalLaw(scenario)
    if method == "lqr":
        from controller.methods.lqr import LqrLaw

        return LqrLaw(scenario)
    return ASCLaw(scenario)
