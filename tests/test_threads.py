"""Runs started from several threads of one process do not drive each other's arms: each
takes the process-wide run lock while it steps (MuJoCo's control callback and warning hook
are process-global), so every thread's result equals the same run alone, bit for bit.

The built-in runs use the Python law in a Python callback (fast=False), which writes the
controls of the MjData it is handed: without the lock it would write into the other thread's
arms (checked by removing the lock: the user run's torques then differ)."""

from __future__ import annotations

import threading

import numpy as np

from controller.methods.pd import JointPD
from controller.scenario import load_scenario
from experiments.sim.contract_run import run_contract
from experiments.sim.simulate import run_mujoco


def PD(spec):
    """The baseline's joint PD (controller/methods/pd.py) as the user controller."""
    return JointPD(spec, 3.0, 0.3)


def test_two_threads_give_the_results_of_two_serial_runs():
    builtin = load_scenario(overrides=["trajectory.duration=0.4"])
    user = load_scenario(overrides=["trajectory.duration=1.0", "control.rate_hz=1000",
                                    "control.controller=x.py:X"])  # fmt: skip
    alone = {"builtin": run_mujoco(builtin, fast=False), "user": run_contract(user, controller=PD)}
    got: dict = {}
    errors: list = []

    def go(name, fn):
        if name.startswith("builtin"):  # start while the user runs are stepping
            import time

            time.sleep(0.6)
        try:
            got[name] = fn()
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    jobs = [("builtin", lambda: run_mujoco(builtin, fast=False)),
            ("user", lambda: run_contract(user, controller=PD)),
            ("builtin2", lambda: run_mujoco(builtin, fast=False)),
            ("user2", lambda: run_contract(user, controller=PD))]  # fmt: skip
    threads = [threading.Thread(target=go, args=j) for j in jobs]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    for name, r in got.items():
        ref = alone[name.rstrip("2")]
        np.testing.assert_array_equal(r.q, ref.q, err_msg=name)
        np.testing.assert_array_equal(r.tau, ref.tau, err_msg=name)
        assert r.completed and ref.completed
