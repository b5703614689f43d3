"""C controllers through asc_testbed/include/asc_controller.h (experiments/plugins/c_abi.py,
c_native.py, experiments/commands/build_controller.py, examples/paper-law-c/).

References: the built-in "paper" law (controller/law.py ASCLaw.evaluate, Python) for the C
law's torques on replayed observations; the built-in run in MuJoCo at 1 kHz
(experiments/sim/simulate.py run_mujoco) for the closed loop; the Python loop of
experiments/sim/contract_run.py (MujocoPlant + CSupplier) for the native loop, bit for bit;
the spec's own fields for what the C side reads through the struct; exact one-line messages
for bad libraries; the child's exit signal for a crash.

Every library is compiled with the system C compiler in a temporary folder (skipped without
one).
"""

from __future__ import annotations

import ctypes
import shutil
import signal
import subprocess
import sys
import textwrap
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from controller.contract import ABI_VERSION
from controller.errors import ControllerError, ControllerLoadError
from controller.scenario import load_scenario
from experiments.commands.build_controller import build_controller

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "paper-law-c"
HEADER = ROOT / "asc_testbed" / "include" / "asc_controller.h"

pytestmark = pytest.mark.skipif(
    shutil.which("cc") is None, reason="no C compiler 'cc' on PATH: cannot build C controllers"
)

# A test library: every misbehaviour switched on by a -D flag.
TEST_C = r"""
#include "asc_controller.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#ifndef ABI
#define ABI ASC_ABI_VERSION
#endif
ASC_EXPORT int destroyed = 0;
ASC_EXPORT double echo[32];
ASC_EXPORT char echo_str[128];
typedef struct { char err[64]; } inst_t;

ASC_EXPORT int asc_abi_version(void) { return ABI; }

ASC_EXPORT void* asc_create(const asc_spec* s, char* err, int n) {
#ifdef CREATE_FAILS
    snprintf(err, (size_t)n, "no way:\n kp missing");
    return NULL;
#endif
    int c = asc_spec_plan_column(s, "q_R2");
    echo[0] = s->abi_version; echo[1] = s->n_joints; echo[2] = s->n_actuated;
    echo[3] = s->actuated_joint[0]; echo[4] = s->actuated_joint[1]; echo[5] = s->actuated_joint[2];
    echo[6] = s->period_s; echo[7] = s->delay_s; echo[8] = s->timestep_s;
    echo[9] = asc_spec_system(s, "I3", -1); echo[10] = asc_spec_system(s, "a3", -1);
    echo[11] = asc_spec_trajectory(s, "elbows[1]", -9);
    echo[12] = asc_spec_trajectory(s, "velocity[2]", -9);
    echo[13] = asc_spec_param(s, "gain", -1); echo[14] = asc_spec_param(s, "flag", -1);
    echo[15] = asc_spec_param(s, "v[1]", -1); echo[16] = s->plan_rows; echo[17] = s->plan_cols;
    echo[18] = c >= 0 ? s->plan[2 * s->plan_cols + c] : -1; echo[19] = s->n_obs;
    echo[20] = s->privileged; echo[21] = (double)s->seed; echo[22] = asc_spec_joint(s, "R3");
    echo[23] = s->n_params; echo[24] = s->n_string_params;
    const char* mode = asc_spec_string_param(s, "mode");
    snprintf(echo_str, sizeof echo_str, "%s|%s|%s|%s", s->joint_names[5], s->actuated_names[2],
             s->plan_columns[s->plan_cols - 1], mode ? mode : "(none)");
    return calloc(1, sizeof(inst_t));
}

ASC_EXPORT int asc_reset(void* p, uint64_t seed) {
    (void)seed;
#ifdef RESET_FAILS
    snprintf(((inst_t*)p)->err, 64, "not today");
    return 9;
#endif
    (void)p;
    return ASC_OK;
}

#ifndef NO_STEP
ASC_EXPORT int asc_step(void* p, const double* obs, int n_obs, double* tau, int n_tau,
                        double* diag, int n_diag) {
    long tick = (long)obs[ASC_OBS_TICK];
    (void)n_obs;
    (void)tick;
#ifdef SEGV_AT
    if (tick == SEGV_AT) { volatile int* z = NULL; *z = 1; }
#endif
#ifdef CODE_AT
    if (tick == CODE_AT) { snprintf(((inst_t*)p)->err, 64, "bad tick %ld", tick); return 7; }
#endif
    (void)p;
    for (int i = 0; i < n_tau; ++i) tau[i] = 0.01 * i;
#ifdef NAN_AT
    if (tick == NAN_AT) tau[1] = NAN;
#endif
#ifdef HUGE_AT
    if (tick >= HUGE_AT) tau[0] = 1e300;
#endif
    if (n_diag > 0) diag[0] = 2.0 * obs[ASC_OBS_T];
    return ASC_OK;
}
#endif

ASC_EXPORT void asc_destroy(void* p) { destroyed++; free(p); }
#if defined(DIAG) || defined(HALF_DIAG)
ASC_EXPORT int asc_n_diagnostics(void* p) { (void)p; return 1; }
#endif
#ifdef DIAG
ASC_EXPORT const char* asc_diagnostic_name(void* p, int i) {
    (void)p;
    return i == 0 ? "twice_t" : NULL;
}
#endif
ASC_EXPORT const char* asc_last_error(void* p) { return ((inst_t*)p)->err; }
"""

VARIANTS = {
    "ok": (), "diag": ("-DDIAG",), "nostep": ("-DNO_STEP",), "abi2": ("-DABI=2",),
    "nocreate": ("-DCREATE_FAILS",), "nan": ("-DNAN_AT=3",), "code": ("-DCODE_AT=5",),
    "reset": ("-DRESET_FAILS",), "huge": ("-DHUGE_AT=2",), "halfdiag": ("-DHALF_DIAG",),
    "segv": ("-DSEGV_AT=2",),
}  # fmt: skip


@pytest.fixture(scope="module")
def libs(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("c_controllers")
    src = d / "test_controller.c"
    src.write_text(TEST_C)
    jobs = {name: (src, d / f"lib{name}.so", ("-Wall", "-Werror", *flags))
            for name, flags in VARIANTS.items()}  # fmt: skip
    strict = ("-Wall", "-Wextra", "-Werror")
    jobs["paper"] = (EXAMPLE / "paper_law.c", d / "libpaper_law.so", strict)
    with ThreadPoolExecutor(max_workers=2) as pool:  # the compiler runs in its own processes
        futures = {k: pool.submit(build_controller, *job[:2], cflags=job[2])
                   for k, job in jobs.items()}  # fmt: skip
        return {k: f.result() for k, f in futures.items()}


def _scenario(lib: Path, *extra: str, t_end: float | None = None):
    over = [f"control.controller={lib}", "control.rate_hz=1000", *extra]
    if t_end is not None:
        over.append(f"trajectory.duration={t_end}")
    return load_scenario(overrides=over)


def _paper_c_scenario(lib: Path, *extra: str):
    """examples/paper-law-c/scenario.toml with the library built here."""
    path = EXAMPLE / "scenario.toml"
    return load_scenario(path.read_text(), str(path), [f"control.controller={lib}", *extra])


@pytest.fixture(scope="module")
def builtin_run():
    """The built-in method "paper" in MuJoCo at 1 kHz (the reference of (a) and (b))."""
    from experiments.sim.simulate import run_mujoco

    return run_mujoco(load_scenario(overrides=["control.rate_hz=1000"]))


# -- the header and the struct ----------------------------------------------------------------
def test_header_version_is_the_contracts():
    text = HEADER.read_text()
    line = next(x for x in text.splitlines() if x.startswith("#define ASC_ABI_VERSION"))
    assert int(line.split()[2]) == ABI_VERSION == 1


def test_the_spec_reaches_c_field_by_field(libs):
    from experiments.plugins.base import make_spec
    from experiments.plugins.c_abi import CSupplier

    sc = _scenario(libs["ok"], "control.params.gain=2.5", "control.params.flag=true",
                   "control.params.v=[4, 5.5, 6]", 'control.params.mode="fast"',
                   "control.privileged=true", "sensors.seed=77",
                   "control.delay_s=0.0005")  # fmt: skip
    spec = make_spec(sc)
    sup = CSupplier(str(libs["ok"]), spec, sc)
    lib = ctypes.CDLL(str(libs["ok"]))
    echo = np.ctypeslib.as_array((ctypes.c_double * 32).in_dll(lib, "echo"))
    try:
        c = spec.plan_columns.index("q_R2")
        expect = [1, 6, 3, 0, 1, 3, 0.001, 0.0005, 0.00025, spec.system["I3"], spec.system["a3"],
                  1, 0.05, 2.5, 1.0, 5.5, spec.plan_table.shape[0], spec.plan_table.shape[1],
                  spec.plan_table[2, c], spec.n_obs, 1, 77, 5, 5, 1]  # fmt: skip
        np.testing.assert_allclose(echo[:25], expect, rtol=0, atol=0)
        assert spec.n_obs == 2 + 12 + 6 + 3 + 12
        text = ctypes.string_at(ctypes.addressof(ctypes.c_char.in_dll(lib, "echo_str")))
        assert text.decode() == "R3|R1|ddq_theta_b|fast"
    finally:
        sup.close()


# -- (a) the C paper law on replayed observations = the built-in law ------------------------
def test_paper_law_c_equals_builtin_on_replayed_observations(libs, builtin_run):
    from controller.law import ASCLaw
    from experiments.plugins.base import make_spec
    from experiments.plugins.c_abi import CSupplier

    r = builtin_run
    sc = _paper_c_scenario(libs["paper"])
    spec = make_spec(sc)
    law = ASCLaw(load_scenario(overrides=["control.rate_hz=1000"]))
    sup = CSupplier(str(libs["paper"]), spec, sc)
    assert sup.diagnostics == ("active", "F0", "F0_raw", "z")
    try:
        sup.reset(0)
        ticks = np.round(r.t / spec.period_s).astype(int)
        assert np.array_equal(ticks, np.arange(len(ticks)))  # one sample per tick
        obs = np.zeros(spec.n_obs)
        tau, diag = np.zeros(3), np.zeros(4)
        got, want, act_c, act_py, f_c, f_py = [], [], [], [], [], []
        for i in range(len(ticks)):
            t = i * spec.period_s
            obs[0], obs[1] = i, t
            obs[2:8], obs[8:14] = r.q[i, :6], r.dq[i, :6]
            obs[14:20], obs[20:23] = r.lam[i], r.tau[i]
            sup.step(obs, tau, diag)
            out = law.evaluate(t, r.q[i, 3:6], r.dq[i, 3:6])
            got.append(tau.copy())
            want.append(out.tau)
            act_c.append(diag[0] != 0.0)
            act_py.append(out.in_window)
            f_c.append(diag[1])
            f_py.append(out.F0)
    finally:
        sup.close()
    got, want = np.array(got), np.array(want)
    scale = np.max(np.abs(want))
    assert scale > 5.0  # N m: the real torques of the run, not zeros
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * scale)
    assert act_c == act_py and 350 < sum(act_c) < 450  # the 2.84-3.24 s neighbourhood
    np.testing.assert_allclose(f_c, f_py, rtol=0, atol=1e-9 * 50.0)


def test_explicit_window_param_equals_builtin_window(libs, builtin_run):
    from controller.law import ASCLaw
    from experiments.plugins.base import make_spec
    from experiments.plugins.c_abi import CSupplier

    r = builtin_run
    keys = ("window=[2.64, 3.44]", "F0_max=40", "weights=[1, 2, 0.5]")
    sc = _paper_c_scenario(libs["paper"], *(f"control.params.{k}" for k in keys))
    spec = make_spec(sc)
    law = ASCLaw(load_scenario(overrides=["control.rate_hz=1000", *(f"control.{k}" for k in keys)]))
    sup = CSupplier(str(libs["paper"]), spec, sc)
    try:
        obs, tau, diag = np.zeros(spec.n_obs), np.zeros(3), np.zeros(4)
        rows = range(2500, 3600, 7)
        got, want, active = [], [], []
        for i in rows:
            obs[0], obs[1] = i, i * spec.period_s
            obs[2:8], obs[8:14] = r.q[i, :6], r.dq[i, :6]
            sup.step(obs, tau, diag)
            out = law.evaluate(obs[1], r.q[i, 3:6], r.dq[i, 3:6])
            got.append(tau.copy())
            want.append(out.tau)
            active.append((diag[0] != 0.0, out.in_window))
    finally:
        sup.close()
    want = np.array(want)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * np.max(np.abs(want)))
    assert all(a == b for a, b in active)
    assert any(a for a, _ in active) and not all(a for a, _ in active)


# -- (b) closed loop at 1 kHz: native C = built-in; native = Python loop bit for bit -----------
def test_paper_law_c_closed_loop_equals_builtin(libs, builtin_run):
    from experiments.plugins.c_native import run_c_native

    timing: dict[str, float] = {}
    rc = run_c_native(_paper_c_scenario(libs["paper"]), timing=timing)
    assert timing["native"] == 1.0 and timing["steps"] == 40000
    assert rc.completed, rc.error
    a, b = rc.summary(), builtin_run.summary()
    for key in ("energy_J", "max_path_deviation_m"):
        assert a[key] == pytest.approx(b[key], rel=1e-6, abs=0), key
    assert a["max_abs_torque_Nm"].keys() == b["max_abs_torque_Nm"].keys() == {"L1", "L2", "R1"}
    for j, v in b["max_abs_torque_Nm"].items():
        assert a["max_abs_torque_Nm"][j] == pytest.approx(v, rel=1e-6, abs=0), j
    assert b["energy_J"] > 10.0 and b["max_path_deviation_m"] > 0.1  # the real passage
    np.testing.assert_allclose(rc.tau, builtin_run.tau, rtol=0, atol=1e-6)


def _assert_same_result(x, y):
    for name in ("t", "q", "dq", "tau", "lam", "F0_raw", "F0", "in_window"):
        a, b = getattr(x, name), getattr(y, name)
        assert a.shape == b.shape and np.array_equal(a, b, equal_nan=True), name
    assert x.extra.keys() == y.extra.keys()
    for k in x.extra:
        assert np.array_equal(x.extra[k], y.extra[k], equal_nan=True), k
    assert (x.completed, x.error) == (y.completed, y.error)
    assert _plain(x.summary()) == _plain(y.summary())


def _plain(x):
    """A summary with NaN made comparable (NaN != NaN under ==; JSON keeps every float)."""
    import json

    return json.loads(json.dumps(x, default=str).replace("NaN", '"nan"'))


def test_native_loop_equals_python_loop_bit_for_bit(libs):
    from experiments.plugins.c_native import run_c_native
    from experiments.sim.contract_run import run_contract

    sc = _paper_c_scenario(libs["paper"], "trajectory.duration=3.3", "sensors.seed=5",
                           "sensors.position_noise_rad=1e-4", "sensors.wrist_force_noise_N=0.1",
                           "control.delay_s=0.0005", "plant.torque_limit=17.5")  # fmt: skip
    timing: dict[str, float] = {}
    native = run_c_native(sc, timing=timing)
    assert timing["native"] == 1.0
    python = run_contract(sc)
    assert native.completed and native.summary()["controller_ticks"] == 3301
    assert native.summary()["saturated_fraction"]["L1"] > 0  # the clip is exercised
    assert np.any(native.extra["diag_active"] == 1.0)
    _assert_same_result(native, python)


@pytest.mark.parametrize("extra", [(), ("grasp.grip_force_N=20", "grasp.drop_slip_m=0.003")],
                         ids=["held", "drops"])  # fmt: skip
def test_native_loop_judges_the_frictional_grasp_as_the_python_loop(libs, extra):
    """The frictional grasp's judge inside the compiled loop (samples and every step; a drop
    stops the run): the grasp's columns, summary and verdict of the Python loop, bit for bit."""
    from conftest import from_time

    from experiments.plugins.c_native import run_c_native
    from experiments.sim.contract_run import run_contract

    sc = _paper_c_scenario(libs["paper"], 'grasp.model="friction"', *extra,
                           *from_time(2.6, 0.4))  # fmt: skip
    timing: dict[str, float] = {}
    native = run_c_native(sc, timing=timing)
    assert timing["native"] == 1.0
    python = run_contract(sc)
    s = native.summary()
    assert "grasp_slip_L_m" in native.extra and s["max_slip_m"] > 0.0
    if extra:
        assert not native.completed and "gripper dropped the object" in native.error
    else:
        assert native.completed and not s["slipped"], native.error
    _assert_same_result(native, python)


def test_a_run_cut_while_F0_rises_keeps_the_final_states_peak(libs):
    """t_end mid-motion, |F0| still rising: the final sample's |F0| is the run's peak in both
    loops (a review found the compiled loop leaving it out: 3.702815 against 3.703043 N)."""
    from experiments.plugins.c_native import run_c_native
    from experiments.sim.contract_run import run_contract

    sc = _paper_c_scenario(libs["paper"])
    native, python = run_c_native(sc, t_end=0.5371), run_contract(sc, t_end=0.5371)
    f0 = np.abs(python.extra["F0_judge"]) if "F0_judge" in python.extra else np.abs(python.F0)
    assert python.summary()["max_abs_F0_N"] == pytest.approx(f0[-1], rel=1e-12)  # the last
    _assert_same_result(native, python)


# -- (c) bad libraries: one line each ---------------------------------------------------------
def _spec():
    from experiments.plugins.base import make_spec

    return make_spec(load_scenario(overrides=["control.rate_hz=1000"]))


@pytest.mark.parametrize(
    "name, message",
    [
        ("nostep", "libnostep.so: no symbol asc_step (a controller exports asc_abi_version, "
                   "asc_create, asc_reset, asc_step, asc_destroy; asc_controller.h)"),
        ("abi2", "libabi2.so: ABI version 2, the testbed speaks 1"),
        ("nocreate", "libnocreate.so: asc_create failed: no way: kp missing"),
        ("halfdiag", "libhalfdiag.so: exports asc_n_diagnostics but not asc_diagnostic_name "
                     "(both or neither)"),
    ],
)  # fmt: skip
def test_bad_library_is_one_line(libs, name, message):
    from experiments.plugins.c_abi import CSupplier

    with pytest.raises(ControllerLoadError) as e:
        CSupplier(str(libs[name]), _spec())
    assert str(e.value) == message


def test_missing_and_broken_library(tmp_path, libs):
    from experiments.plugins.c_abi import CSupplier
    from experiments.plugins.c_native import run_c_native

    missing = tmp_path / "libnone.so"
    with pytest.raises(ControllerLoadError) as e:
        run_c_native(_scenario(missing))
    assert str(e.value) == f"control.controller = '{missing}': no file {missing}"
    junk = tmp_path / "libjunk.so"
    junk.write_bytes(b"not an ELF file")
    with pytest.raises(ControllerLoadError) as e:
        CSupplier(str(junk), _spec())
    assert str(e.value).startswith("libjunk.so: cannot load the library: ")
    assert "\n" not in str(e.value)


@pytest.mark.parametrize(
    "name, error",
    [
        ("nan", "libnan.so: step returned a non-finite torque (nan at index 1) at tick 3, "
                "t = 0.0030 s (MuJoCo run stopped at t = 0.0030 s)"),
        ("code", "libcode.so: step returned error code 7 at tick 5, t = 0.0050 s: bad tick 5 "
                 "(MuJoCo run stopped at t = 0.0050 s)"),
        ("reset", "libreset.so: reset returned error code 9: not today (before the run)"),
    ],
)  # fmt: skip
def test_controller_errors_end_the_run_with_one_line(libs, name, error):
    from experiments.plugins.c_native import run_c_native
    from experiments.sim.contract_run import run_contract

    sc = _scenario(libs[name], t_end=0.02)
    timing: dict[str, float] = {}
    native = run_c_native(sc, timing=timing)
    assert timing["native"] == 1.0
    python = run_contract(sc)
    assert not native.completed and native.error == error
    _assert_same_result(native, python)


def test_a_mujoco_warning_ends_the_run_alike(libs):
    """Huge torques from tick 2 on: MuJoCo warns (through the warning hook, called from the
    compiled loop as from the Python one) and the plant's health check stops the run."""
    from experiments.plugins.c_native import run_c_native
    from experiments.sim.contract_run import run_contract

    sc = _scenario(libs["huge"], t_end=0.02)
    native, python = run_c_native(sc), run_contract(sc)
    assert not native.completed
    assert native.error.startswith("MuJoCo warning mjWARN_BADCTRL at t = 0.0023 s")
    _assert_same_result(native, python)


def test_step_error_from_the_supplier_and_destroy_once(libs):
    from experiments.plugins.c_abi import CSupplier

    spec = _spec()
    lib = ctypes.CDLL(str(libs["code"]))
    destroyed = ctypes.c_int.in_dll(lib, "destroyed")
    before = destroyed.value
    sup = CSupplier(str(libs["code"]), spec)
    obs, tau, diag = np.zeros(spec.n_obs), np.zeros(3), np.zeros(0)
    sup.step(obs, tau, diag)
    np.testing.assert_array_equal(tau, [0.0, 0.01, 0.02])
    obs[0], obs[1] = 5, 0.005
    with pytest.raises(ControllerError) as e:
        sup.step(obs, tau, diag)
    want = "libcode.so: step returned error code 7 at tick 5, t = 0.0050 s: bad tick 5"
    assert str(e.value) == want
    sup.close()
    sup.close()
    assert destroyed.value == before + 1


def test_diagnostics_are_recorded(libs):
    from experiments.plugins.c_native import run_c_native

    r = run_c_native(_scenario(libs["diag"], t_end=0.05))
    assert r.completed and r.summary()["controller_diagnostics"] == ["twice_t"]
    ticks = np.round(r.t / 0.001)
    np.testing.assert_allclose(r.extra["diag_twice_t"], 2e-3 * ticks, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(r.extra["tau_cmd_L2"], 0.01)


# -- (d) a crash is the process's signal -------------------------------------------------------
def test_segfault_kills_the_process_with_signal_11(libs):
    """A library that writes to NULL in step kills its process with SIGSEGV through either
    loop (the native one and the Python one); both children run at once."""
    procs = {}
    for path in ("native", "python"):
        code = textwrap.dedent(f"""
            from controller.scenario import load_scenario
            from experiments.plugins.c_native import run_c_native
            from experiments.sim.contract_run import run_contract
            s = load_scenario(overrides=["control.controller={libs['segv']}",
                                         "control.rate_hz=1000", "trajectory.duration=0.01"])
            r = (run_c_native if {path!r} == "native" else run_contract)(s)
            print("survived", r.error)
        """)
        procs[path] = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, text=True,
                                       stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    for path, p in procs.items():
        out, err = p.communicate(timeout=120)
        assert p.returncode == -signal.SIGSEGV, (path, p.returncode, out, err[-2000:])
        assert "survived" not in out


# -- build-controller ---------------------------------------------------------------------------
def test_build_controller_command(tmp_path):
    import argparse

    from experiments.commands.build_controller import add_build_controller_parser

    src = tmp_path / "my_law.c"
    src.write_text(TEST_C)
    p = argparse.ArgumentParser()
    add_build_controller_parser(p.add_subparsers(dest="command"))
    args = p.parse_args(["build-controller", str(src)])
    assert args.func(args) == 0
    lib = tmp_path / "libmy_law.so"
    assert ctypes.CDLL(str(lib)).asc_abi_version() == ABI_VERSION
    args = p.parse_args(["build-controller", str(src), "-o", str(tmp_path / "sub" / "libx.so"),
                         "--cflags=-DABI=3"])  # fmt: skip
    assert args.func(args) == 0
    assert ctypes.CDLL(str(tmp_path / "sub" / "libx.so")).asc_abi_version() == 3


def test_build_controller_errors(tmp_path):
    bad = tmp_path / "broken.c"
    bad.write_text('#include "asc_controller.h"\n\nint x = ;\n')
    with pytest.raises(ControllerLoadError) as e:
        build_controller(bad)
    msg = str(e.value)
    assert msg.startswith(f"build-controller: cc failed on {bad}: {bad}:3:")
    assert "error" in msg and "\n" not in msg
    with pytest.raises(ControllerLoadError) as e:
        build_controller(bad, cc="no-such-cc-1234")
    assert str(e.value) == ("build-controller: no C compiler 'no-such-cc-1234' on PATH (install "
                            "gcc or clang, or pass --cc)")  # fmt: skip
    with pytest.raises(ControllerLoadError) as e:
        build_controller(tmp_path / "nothing.c")
    assert str(e.value) == f"build-controller: no file {tmp_path / 'nothing.c'}"


def test_without_the_native_path_the_python_loop_runs(libs, monkeypatch):
    from experiments.plugins import c_native
    from experiments.sim.contract_run import run_contract

    sc = _scenario(libs["diag"], t_end=0.03)
    monkeypatch.setattr(c_native, "_mujoco_functions", lambda: None)
    timing: dict[str, float] = {}
    fallback = c_native.run_c_native(sc, timing=timing)
    assert timing["native"] == 0.0
    _assert_same_result(fallback, run_contract(sc))
