"""The compiled analytic planner (controller/compiled/plan.py) against the Python loop of
controller/planner.py: the same samples, peaks, crossings and errors."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import from_time

from controller.compiled import fast
from controller.planner import simulate
from controller.scenario import load_scenario

pytestmark = pytest.mark.skipif(not fast.AVAILABLE, reason="numba not installed")

PLANNER_CASES = {
    "paper": [], "state-window": ['control.window="state"'],
    "L1-R1-R2": ['control.actuated=["L1","R1","R2"]'],
    "masses-gains": ["system.m1=0.6", "system.I3=0.012", "control.F0_max=80",
                     "control.weights=[2, 0.5, 1]"],
    "none-fails": ['control.method="none"'], "out-of-reach": ["control.F0_max=20"],
    "consistent": ['control.method="consistent"'], "switch": ['control.method="switch"'],
    "redundant": ['control.method="redundant"', 'control.actuated=["L1","L2","R1","R2"]'],
    "lqr": ['control.method="lqr"'],
}  # fmt: skip
PLANNER_FROM = {"L1-R1-R2": 1.2}
"""Where each case's motion starts on the paper motion (from_time, 1.2 s long): 2.4 s, whose
ASC of L1-L2-R1 falls at 0.638 s, its window and the crossing inside; 1.2 s for L1-R1-R2
(its ASC at 1.845 s). The Python loop's plan is 1.2 s instead of the 3.6 s from t = 0 it was
(its first 2.4 s held nothing the cases check); each case asserts that its run still does
what it is there for (a covered crossing, the failure, the switch)."""


@pytest.mark.parametrize("name", list(PLANNER_CASES))
def test_compiled_planner_equals_the_python_loop(name):
    extra = PLANNER_CASES[name]
    sc = load_scenario("", "test", [*from_time(PLANNER_FROM.get(name, 2.4)), *extra])
    from controller.methods import make_law
    from controller.planner import _simulate_compiled

    # the compiled loop answers itself, except where the kernel needs the Python law (reach)
    assert (_simulate_compiled(sc, make_law(sc)) is None) == ("control.F0_max=20" in extra)
    a, b = simulate(sc, fast=True), simulate(sc, fast=False)
    assert a.completed == b.completed and a.error == b.error
    crossed = [c["covered"] for c in b.summary()["asc_crossings"]]
    if name == "none-fails":
        assert not b.completed and crossed == [False]
    elif name == "out-of-reach":
        assert not b.completed and "out of reach" in b.error and crossed == [True]
    elif name == "switch":
        assert b.completed and crossed == [False]  # passed on a candidate set, no window
    elif name == "redundant":
        assert b.completed and crossed == []  # four motors: no ASC
    else:
        assert b.completed and crossed == [True] and b.in_window.any(), (b.error, crossed)
    assert np.array_equal(a.t, b.t)
    for x, y in ((a.q, b.q), (a.dq, b.dq), (a.tau, b.tau), (a.lam, b.lam), (a.F0, b.F0),
                 (a.alpha_hat, b.alpha_hat)):  # fmt: skip
        np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-9)
    assert np.array_equal(a.in_window, b.in_window)
    sa, sb = a.summary(), b.summary()
    assert [c["covered"] for c in sa["asc_crossings"]] == [c["covered"] for c in
                                                            sb["asc_crossings"]]  # fmt: skip
    np.testing.assert_allclose([c["t_s"] for c in sa["asc_crossings"]],
                               [c["t_s"] for c in sb["asc_crossings"]], atol=1e-9)  # fmt: skip
    for j, v in sb["max_abs_torque_Nm"].items():
        assert sa["max_abs_torque_Nm"][j] == pytest.approx(v, rel=1e-9)
    assert sa["max_path_deviation_m"] == pytest.approx(sb["max_path_deviation_m"], rel=1e-9)
    ea, eb = (r.extra_summary.get("switch_events", []) for r in (a, b))
    assert [(e["to"], e["t_s"]) for e in ea] == [(e["to"], e["t_s"]) for e in eb]
    if "switch" in str(extra):
        assert ea and np.array_equal(a.extra["active_set"], b.extra["active_set"])
