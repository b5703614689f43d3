"""The C controller builds and passes its scenario's [checks] in asc-testbed (pytest -q; CI)."""

import os
import shlex
import subprocess
from pathlib import Path

import asc_testbed

HERE = Path(__file__).resolve().parent


def build() -> Path:
    """controller.c -> libcontroller.so beside it ($CC, else cc; $CFLAGS added)."""
    lib = HERE / "libcontroller.so"
    cmd = [os.environ.get("CC", "cc"), "-O2", "-shared", "-fPIC", "-Wall", "-Wextra",
           "-I", asc_testbed.include_dir(), *shlex.split(os.environ.get("CFLAGS", "")),
           str(HERE / "controller.c"), "-o", str(lib), "-lm"]
    subprocess.run(cmd, check=True)
    return lib


def test_the_checks_of_scenario_toml_pass():
    build()
    scenario = asc_testbed.load_scenario(HERE / "scenario.toml")
    result = asc_testbed.run(scenario)
    summary = result.summary()
    assert result.completed, result.error
    failed = [c for c in summary["checks"] if c["passed"] is False]
    assert summary["checks_passed"], failed
