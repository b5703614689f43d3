"""The batch runner (experiments/sim/batch.py) against run_mujoco, the callback runner: the same
discretisation, so the same samples bit for bit; failures redone by run_mujoco.

Short runs (0.4 s of motion; one 2.9 s run for the failure path): about 10 s of CPU.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from controller.errors import TestbedError
from experiments.commands.sweep_spec import default_sweep
from experiments.sim.batch import run_batch
from experiments.sim.simulate import run_mujoco

pytest.importorskip("numba")

COLUMNS = ("t", "q", "dq", "tau", "lam", "F0_raw", "F0", "in_window", "alpha_hat")


def _short(sc, T: float, **control):
    return replace(
        sc, trajectory=replace(sc.trajectory, duration=T), control=replace(sc.control, **control)
    )


def _assert_same(a, b) -> None:
    """Bitwise equal samples, MuJoCo columns and summary (atol = 0: same discretisation)."""
    for k in COLUMNS:
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
    assert a.extra.keys() == b.extra.keys()
    for k in a.extra:
        np.testing.assert_array_equal(a.extra[k], b.extra[k], err_msg=k)
    assert a.summary() == b.summary()


def test_batch_equals_callback_runs() -> None:
    base = default_sweep().runs[0].scenario
    # differ in F0* (4 N bounds F0 ≈ 3.6 N to 3.0 N: eq. 58 and the deviations of eq. 56
    # act), in the window, in the method and in the gains, as a sweep's runs do
    scs = [
        _short(base, 0.4, window=(0.1, 0.12), F0_max=4.0),
        _short(base, 0.4, window=(0.05, 0.15), F0_max=50.0),
        _short(base, 0.4, method="none", kp=80.0),
    ]
    timing: dict[str, float] = {}
    got = run_batch(scs, nthread=2, timing=timing)
    assert timing["n_rerun"] == 0  # all three ran in the batch
    for sc, b in zip(scs, got, strict=True):
        _assert_same(b, run_mujoco(sc))
    bounded = got[0]
    assert bounded.in_window.any() and np.abs(bounded.alpha_hat).max() > 1.0  # measured 3.55
    assert np.abs(bounded.F0[bounded.in_window]).max() <= 4.0  # eq. 58: |F0| ≤ F0*


def test_failed_run_is_redone_by_run_mujoco() -> None:
    # F0* = 0.5 N with the paper's window: arm L leaves its reach at t ≈ 2.87 s
    sc = _short(default_sweep().runs[0].scenario, 2.9)
    ref = run_mujoco(sc)
    assert not ref.completed and "out of reach" in ref.error
    timing: dict[str, float] = {}
    (got,) = run_batch([sc], nthread=1, timing=timing)
    assert timing["n_rerun"] == 1
    assert got.error == ref.error
    np.testing.assert_array_equal(got.q, ref.q)


def test_scenarios_must_share_a_model() -> None:
    base = default_sweep().runs[0].scenario
    other = replace(base, system=replace(base.system, m3=base.system.m3 * 2))
    with pytest.raises(TestbedError, match="share one MuJoCo model"):
        run_batch([_short(base, 0.01), _short(other, 0.01)])
