"""The compiled analytic planner (controller/compiled/plan.py) against the Python loop of
controller/planner.py: the same samples, peaks, crossings and errors."""

from __future__ import annotations

import numpy as np
import pytest

from controller.compiled import fast
from controller.planner import simulate
from controller.scenario import load_scenario

pytestmark = pytest.mark.skipif(not fast.AVAILABLE, reason="numba not installed")

SHORT = ["trajectory.duration=3.6"]  # the ASC at 3.038 s and the window after it


@pytest.mark.parametrize("extra", [
    [], ['control.window="state"'], ['control.actuated=["L1","R1","R2"]'],
    ["system.m1=0.6", "system.I3=0.012", "control.F0_max=80", "control.weights=[2, 0.5, 1]"],
    ['control.method="none"'], ["control.F0_max=20"], ['control.method="consistent"'],
    ['control.method="switch"'], ['control.method="redundant"',
                                  'control.actuated=["L1","L2","R1","R2"]'],
    ['control.method="lqr"'],
], ids=["paper", "state-window", "L1-R1-R2", "masses-gains", "none-fails", "out-of-reach",
        "consistent", "switch", "redundant", "lqr"])  # fmt: skip
def test_compiled_planner_equals_the_python_loop(extra):
    sc = load_scenario("", "test", [*SHORT, *extra])
    from controller.methods import make_law
    from controller.planner import _simulate_compiled

    # the compiled loop answers itself, except where the kernel needs the Python law (reach)
    assert (_simulate_compiled(sc, make_law(sc)) is None) == ("control.F0_max=20" in extra)
    a, b = simulate(sc, fast=True), simulate(sc, fast=False)
    assert a.completed == b.completed and a.error == b.error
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
