"""A controller in another process over ZeroMQ (experiments/plugins/zmq_link.py,
asc_testbed/zmq_client.py).

References: the same PD class run in the testbed's process (PythonSupplier) for the results,
bit for bit; a client written from the documented wire protocol alone (raw pyzmq, no helper)
for the byte layout; the analytic plan (make_spec's plan function) for the client's plan
interpolated from the table; the wall clock for the timeouts.
"""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import zmq

from asc_testbed.zmq_client import spec_from_hello
from controller.errors import ControllerError, ControllerLoadError
from controller.scenario import load_scenario
from experiments.plugins.base import make_spec
from experiments.plugins.zmq_link import ZmqSupplier, hello_frames, zmq_ticks_per_second
from experiments.sim.contract_run import run_contract

ROOT = Path(__file__).resolve().parents[1]
T_END = 0.1  # s of simulated motion per run: 101 ticks at 1 kHz

PD_SOURCE = '''
import numpy as np


class PD:
    """PD on the actuated joints towards the plan, gains from [control.params]."""

    diagnostics = ("err0",)

    def __init__(self, spec):
        self.spec = spec
        self.idx = [spec.joints.index(j) for j in spec.actuated]
        self.kp = float(spec.params.get("kp", 30.0))
        self.kd = float(spec.params.get("kd", 3.0))

    def reset(self, seed):
        self.seed = seed

    def step(self, obs):
        p = self.spec.plan(obs.t)
        e = p["q"][self.idx] - obs.q[self.idx]
        tau = self.kp * e + self.kd * (p["dq"][self.idx] - obs.dq[self.idx])
        return tau, {"err0": e[0]}
'''

CLIENT_SOURCE = '''
import os, sys, time
import numpy as np
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pd import PD
from asc_testbed.zmq_client import serve

MODE, AT = sys.argv[1], 3


class Bad(PD):
    def step(self, obs):
        out = super().step(obs)
        if obs.tick < AT:
            return out
        if MODE == "stall":
            time.sleep(3600)
        if MODE == "short":
            return out[0][:2]
        if MODE == "nan":
            tau = out[0].copy()
            tau[1] = float("nan")
            return tau
        if MODE == "exit":
            print("the client gives up here", file=sys.stderr, flush=True)
            os._exit(3)
        if MODE == "raise":
            raise ValueError("boom at the third tick")
        if MODE == "text":
            return "three torques"
        return out


serve(sys.argv[2], Bad)
'''


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("zmq")
    (d / "pd.py").write_text(PD_SOURCE)
    (d / "client.py").write_text(CLIENT_SOURCE)
    return d


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def scenario(*overrides: str):
    return load_scenario(overrides=["control.rate_hz=1000", "control.params.kp=40.0",
                                    "control.params.kd=4.0", *overrides])  # fmt: skip


def zmq_scenario(files: Path, mode: str = "pd", endpoint: str = "tcp://127.0.0.1:*",
                 *overrides: str):  # fmt: skip
    launch = json.dumps(["{python}", str(files / "client.py"), mode, "{endpoint}"])
    return scenario(f"control.controller={endpoint}", f"control.params.launch={launch}",
                    *overrides)  # fmt: skip


def test_pd_in_another_process_equals_in_process_and_reuses_its_endpoint(files):
    """The same PD class: in the testbed's process, then served from a launched subprocess
    twice in a row on one fixed port (the endpoint is free again after a run)."""
    ref = run_contract(scenario(f"control.controller={files / 'pd.py'}:PD"), t_end=T_END)
    assert ref.completed, ref.error
    assert np.abs(ref.tau).max() > 0.1  # the PD works: equality below is not of zeros
    endpoint = f"tcp://127.0.0.1:{free_port()}"
    for _ in range(2):
        r = run_contract(zmq_scenario(files, "pd", endpoint), t_end=T_END)
        assert r.completed, r.error
        assert np.array_equal(r.t, ref.t)
        assert np.array_equal(r.tau, ref.tau)
        assert np.array_equal(r.q, ref.q)
        assert np.array_equal(r.extra["diag_err0"], ref.extra["diag_err0"])
        assert np.array_equal(r.extra["tau_cmd_L1"], ref.extra["tau_cmd_L1"])
        assert r.summary()["controller"] == endpoint


def raw_pd_client(endpoint: str, seen: dict) -> None:
    """A client from the documented protocol alone: REP, the hello's JSON and plan bytes, the
    observation at the documented offsets, torques + diagnostics as little-endian float64."""
    ctx = zmq.Context()
    s = ctx.socket(zmq.REP)
    s.connect(endpoint)
    try:
        kind, body, plan = s.recv_multipart()
        spec = json.loads(body)
        seen["hello"] = (kind, spec)
        cols = spec["plan_columns"]
        table = np.frombuffer(plan, dtype="<f8").reshape(spec["plan_rows"], len(cols))
        nj = spec["n_joints"]
        idx = [spec["joints"].index(j) for j in spec["actuated"]]
        cq = [cols.index(f"q_{j}") for j in spec["actuated"]]
        cdq = [cols.index(f"dq_{j}") for j in spec["actuated"]]
        kp, kd = spec["params"]["kp"], spec["params"]["kd"]
        s.send(json.dumps({"abi": 1, "diagnostics": ["err0"]}).encode())
        kind, seed = s.recv_multipart()
        seen["reset"] = (kind, int.from_bytes(seed, "little", signed=True))
        s.send(b"ok")
        seen["n_obs"] = set()
        while True:
            frames = s.recv_multipart()
            assert len(frames) == 1
            if frames[0] == b"close":
                seen["close"] = True
                s.send(b"ok")
                return
            obs = np.frombuffer(frames[0], dtype="<f8")
            seen["n_obs"].add(obs.size)
            row = table[int(obs[0])]
            q, dq = obs[2:2 + nj], obs[2 + nj:2 + 2 * nj]
            e = row[cq] - q[idx]
            tau = kp * e + kd * (row[cdq] - dq[idx])
            s.send(np.append(tau, e[0]).astype("<f8").tobytes())
    finally:
        s.close(0)
        ctx.term()


def test_a_raw_client_of_the_documented_protocol_gives_the_in_process_run(files):
    ref = run_contract(scenario(f"control.controller={files / 'pd.py'}:PD", "sensors.seed=7"),
                       t_end=T_END)  # fmt: skip
    endpoint = f"tcp://127.0.0.1:{free_port()}"
    seen: dict = {}
    th = threading.Thread(target=raw_pd_client, args=(endpoint, seen), daemon=True)
    th.start()
    r = run_contract(scenario(f"control.controller={endpoint}", "sensors.seed=7"), t_end=T_END)
    th.join(timeout=5)
    assert r.completed, r.error
    assert np.array_equal(r.tau, ref.tau) and np.array_equal(r.q, ref.q)
    assert np.array_equal(r.extra["diag_err0"], ref.extra["diag_err0"])
    kind, spec = seen["hello"]
    assert kind == b"hello" and spec["abi"] == 1 and spec["n_obs"] == 2 + 12 + 6 + 3
    assert spec["obs_layout"]["q"] == [2, 8] and spec["obs_layout"]["tau_applied"] == [20, 23]
    assert spec["period_s"] == 0.001 and spec["plan_rows"] == 101  # the ticks of 0.1 s at 1 kHz
    assert seen["reset"] == (b"reset", 7) and seen["n_obs"] == {23} and seen["close"]


def test_the_spec_survives_the_hello_and_the_plan_is_interpolated_to_the_analytic_one():
    sp = make_spec(scenario("control.privileged=true"))
    frames = hello_frames(sp, "tcp://127.0.0.1:1")
    c = spec_from_hello(frames[1], frames[2])
    for name in ("joints", "actuated", "period_s", "delay_s", "timestep_s", "system",
                 "trajectory", "params", "privileged", "plan_columns", "seed", "n_obs"):
        assert getattr(c, name) == getattr(sp, name), name
    assert np.array_equal(c.plan_table, sp.plan_table)
    for t in (0.0, 0.037, 5.0, 10.0):  # tick times: the table's rows exactly
        a, b = sp.plan(t), c.plan(t)
        assert all(np.array_equal(a[k], b[k]) for k in a), t
    # between ticks: quintic Hermite vs the analytic plan (measured 6e-15, 1e-11, 4e-8)
    for t in np.random.default_rng(0).uniform(0.0, 10.0, 300):
        a, b = sp.plan(t), c.plan(t)
        for k, tol in (("q", 1e-12), ("dq", 1e-9), ("ddq", 1e-6), ("pose", 1e-12),
                       ("dpose", 1e-9), ("ddpose", 1e-6)):  # fmt: skip
            np.testing.assert_allclose(b[k], a[k], rtol=0, atol=tol, err_msg=f"{k} t={t}")
    with pytest.raises(ValueError, match="ABI 2"):
        spec_from_hello(frames[1].replace(b'"abi": 1', b'"abi": 2'), frames[2])


def test_a_client_that_never_answers_times_out_within_timeout_s(files):
    sc = zmq_scenario(files, "stall", "tcp://127.0.0.1:*", "control.timeout_s=0.5")
    spec = make_spec(sc)
    sup = ZmqSupplier(sc.control.controller, spec, sc)
    try:
        sup.reset(0)
        obs, tau, diag = np.zeros(spec.n_obs), np.zeros(3), np.zeros(1)
        for i in range(3):
            obs[0], obs[1] = i, i * 1e-3
            sup.step(obs, tau, diag)
        obs[0] = 3
        t0 = time.perf_counter()
        with pytest.raises(ControllerError) as exc:
            sup.step(obs, tau, diag)
        waited = time.perf_counter() - t0
    finally:
        t1 = time.perf_counter()
        sup.close()
        closing = time.perf_counter() - t1
    assert str(exc.value) == f"controller at {sup.endpoint} did not answer tick 3 within 0.5 s"
    assert 0.5 <= waited <= 1.5 and closing < 1.5


@pytest.mark.parametrize("mode, expected", [
    ("short", "the answer to tick 3 holds 3 numbers (24 bytes), expected 3 torques + 1 "
              "diagnostics = 4 float64 (32 bytes)"),
    ("nan", "step returned a non-finite torque (nan at index 1) at tick 3, t = 0.0030 s"),
    ("exit", "the launched client (python"),
    ("raise", "failed tick 3: step raised ValueError: boom at the third tick (tick 3, t = "
              "0.0030 s)"),
    ("text", "failed tick 3: step returned str, not numbers (tick 3, t = 0.0030 s)"),
    ("stall", "did not answer tick 3 within 0.5 s"),
])  # fmt: skip
def test_a_misbehaving_client_fails_the_run_with_one_line(files, mode, expected):
    r = run_contract(zmq_scenario(files, mode, "tcp://127.0.0.1:*", "control.timeout_s=0.5"),
                     t_end=T_END)  # fmt: skip
    assert not r.completed
    assert r.error.startswith("controller at tcp://127.0.0.1:") and "\n" not in r.error
    assert expected in r.error, r.error
    assert r.error.endswith("(MuJoCo run stopped at t = 0.0030 s)")
    assert r.summary()["controller_ticks"] == 3  # ticks 0, 1, 2 answered
    tb = r.files.get("controller_traceback.txt", b"").decode()
    if mode == "raise":  # the client's traceback, sent in the error reply
        assert 'raise ValueError("boom at the third tick")' in tb, tb
    if mode == "exit":  # the client's stderr
        assert tb.strip() == "the client gives up here", tb
        assert (f"the launched client ({Path(sys.executable).name} client.py) exited with "
                "status 3 before answering tick 3; its last line on stderr: the client gives up "
                "here (MuJoCo") in r.error


def test_an_ipc_endpoint_is_free_after_a_failed_run(files):
    endpoint = f"ipc://{files / 'link.ipc'}"
    bad = run_contract(zmq_scenario(files, "stall", endpoint, "control.timeout_s=0.5"),
                       t_end=T_END)  # fmt: skip
    assert not bad.completed
    good = run_contract(zmq_scenario(files, "pd", endpoint), t_end=T_END)
    assert good.completed, good.error


@pytest.mark.parametrize("ref, expected", [
    ("tcp://0.0.0.0:5555", "would listen on 0.0.0.0, beyond this machine"),
    ("tcp://192.168.1.20:5555", "set control.allow_network = true"),
    ("tcp://eth0:5555", "would listen on eth0"),
    ("tcp://127.0.0.1:*", "port * picks a free port that only a launched client learns"),
    ("tcp://127.0.0.1:99999", "port '99999' is not 1-65535"),
])  # fmt: skip
def test_a_refused_endpoint_is_one_line_before_any_socket(ref, expected):
    sc = scenario(f"control.controller={ref}")
    with pytest.raises(ControllerLoadError) as exc:
        ZmqSupplier(ref, make_spec(sc), sc)
    assert expected in str(exc.value) and "\n" not in str(exc.value)


def test_no_client_is_a_load_error_after_timeout_s():
    endpoint = f"tcp://127.0.0.1:{free_port()}"
    sc = scenario(f"control.controller={endpoint}", "control.timeout_s=0.3")
    spec = make_spec(sc)
    t0 = time.perf_counter()
    with pytest.raises(ControllerLoadError) as exc:
        ZmqSupplier(endpoint, spec, sc)
    assert 0.3 <= time.perf_counter() - t0 < 1.3
    assert str(exc.value) == (f"controller at {endpoint} did not answer the hello within 0.3 s "
                              "(no client connected)")  # fmt: skip


def test_a_launch_that_cannot_start_names_the_program(files):
    sc = scenario("control.controller=tcp://127.0.0.1:*",
                  'control.params.launch=["/no/such/client", "{endpoint}"]')  # fmt: skip
    with pytest.raises(ControllerLoadError, match="cannot start '/no/such/client'"):
        run_contract(sc, t_end=T_END)


def test_the_example_over_zmq_equals_the_same_law_in_process():
    """examples/paper-law-zmq (PaperLaw served by client.py, launched by the scenario) and
    examples/paper-law-python (the same class in the testbed's process)."""
    from asc_testbed import load_scenario as load

    ref = run_contract(load(ROOT / "examples/paper-law-python/scenario.toml"), t_end=T_END)
    sc = load(ROOT / "examples/paper-law-zmq/scenario.toml")
    r = run_contract(sc, t_end=T_END)
    assert ref.completed and r.completed, (ref.error, r.error)
    assert np.array_equal(r.tau, ref.tau) and np.array_equal(r.q, ref.q)
    assert r.extra_summary["controller_diagnostics"] == ["F0", "active"]


def test_lockstep_ticks_per_second_is_measured():
    rate = zmq_ticks_per_second(300)
    assert 100.0 < rate < 1e6  # the number itself: the report and `asc-testbed bench`


def test_the_client_helper_runs_as_a_module(files):
    """python -m asc_testbed.zmq_client ENDPOINT path/file.py:Class serves a contract class."""
    endpoint = f"tcp://127.0.0.1:{free_port()}"
    p = subprocess.Popen([sys.executable, "-m", "asc_testbed.zmq_client", endpoint,
                          f"{files / 'pd.py'}:PD"], cwd=ROOT)  # fmt: skip
    try:
        r = run_contract(scenario(f"control.controller={endpoint}"), t_end=T_END)
        assert r.completed, r.error
        assert p.wait(timeout=5) == 0
    finally:
        p.kill()


def _running(pid: int) -> bool:
    """The process exists and is not a zombie (Linux /proc)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return False
    return stat.rpartition(")")[2].split()[0] != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_launched_client_ends_when_the_testbed_is_killed(files):
    """A testbed process killed (SIGKILL) after the hello: its launched client, blocked in
    recv, notices within WATCH_S (1 s) that its parent is gone and exits."""
    parent = textwrap.dedent(f"""
        import os, signal
        from experiments.plugins.zmq_link import LinkOptions, ZmqSupplier, _bench_spec
        opts = LinkOptions(launch=("{{python}}", {str(files / "client.py")!r}, "pd",
                                   "{{endpoint}}"))
        sup = ZmqSupplier("tcp://127.0.0.1:*", _bench_spec(), options=opts)
        print(sup._proc.proc.pid, flush=True)
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    with open(files / "parent.err", "w") as err:  # not a pipe: the client inherits it
        p = subprocess.run([sys.executable, "-c", parent], cwd=ROOT, stdout=subprocess.PIPE,
                           stderr=err, text=True, timeout=30)  # fmt: skip
    assert p.returncode == -9, (files / "parent.err").read_text()
    pid = int(p.stdout.split()[0])
    deadline = time.perf_counter() + 3.0
    while _running(pid) and time.perf_counter() < deadline:
        time.sleep(0.05)
    assert not _running(pid)
