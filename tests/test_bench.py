"""asc-testbed bench: the JSON report's schema with tiny settings (no timed assertions)."""

from __future__ import annotations

import json

import pytest

from experiments.cli import main

KEYS = (
    "bare_steps_per_s",
    "testbed_steps_per_s",
    "ratio",
    "logging_overhead_fraction",
    "sweep_wall_s",
    "n_runs",
    "cores",
)


def test_bench_json_schema_and_table(capsys, monkeypatch):
    """One bench at tiny settings: its JSON report's schema, then the same report as the
    table (the CLI's own printing, with run_bench replaced by that report: a second bench
    would cost 6-8 s of the suite). --method-duration's way into the runs: the CLI hands it
    to run_bench (below), run_bench to method_motion_seconds (its bad values are refused by
    run_bench, test_bench_bad_repeat_and_method_duration), whose motion the method runs
    step (``steps``)."""
    assert main(["bench", "--repeat", "1", "--duration", "0.05", "--no-sweep", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    for k in KEYS:
        assert k in r, k
    assert r["bare_steps_per_s"] > 0 and r["testbed_steps_per_s"] > 0
    assert r["ratio"] == pytest.approx(r["testbed_steps_per_s"] / r["bare_steps_per_s"], rel=1e-12)
    # recording time / run time: can exceed 1 for this 0.05 s run; the wider fraction cannot
    assert r["logging_overhead_fraction"] > 0.0
    assert 0.0 < r["output_overhead_fraction"] < 1.0
    assert r["sweep_wall_s"] is None and r["n_runs"] is None  # --no-sweep
    assert r["cores"] >= 1 and r["repeat"] == 1 and r["steps_per_run"] == 200
    assert r["method_motion_s"] == 0.05  # the method motion cut to --duration
    for key in ("ratio", "bare_1khz_steps_per_s", "rollout_steps_per_s", "end_to_end_1khz_ratio"):
        s = r["spread"][key]
        assert s["min"] <= s["median"] <= s["max"], key
    from experiments.commands.compare import METHODS

    # pd is a controller of the contract, measured with the others under "controllers"
    assert list(r["method_ratios"]) == [m for m in METHODS if m not in ("none", "pd")]
    c = r["controllers"]
    assert 0.0 < c["python_1khz_ratio"] and c["bare_steps_per_s"] > 0.0
    assert c["c_1khz_ratio"] is None or c["c_1khz_ratio"] > 0.0
    for m, v in r["method_steps_per_s"].items():
        assert r["method_ratios"][m] == pytest.approx(
            v["testbed_steps_per_s"] / v["bare_steps_per_s"], rel=1e-12)
    assert 0.0 < r["end_to_end_ratio"]
    # the whole run's wall time holds the outputs' (not a comparison of two timings, which
    # a 200-step run cannot resolve: measured e2e 0.37 against (b)/(a) 0.30 in one repeat)
    lb = r["logging_breakdown_s"]
    assert 0.0 < lb["result_s"] + lb["write_outputs_s"] < lb["run_wall_s"]
    assert lb["write_run_s"] > 0.0 and lb["write_recording_s"] > 0.0  # the parts alone
    for m, v in r["method_steps_per_s"].items():  # every method runs compiled
        assert v["compiled"], m
        assert v["steps"] == 200, m  # the runs step the 0.05 s method motion at 0.25 ms
        assert 0.0 < r["method_end_to_end_ratios"][m] == pytest.approx(
            v["end_to_end_steps_per_s"] / v["bare_steps_per_s"], rel=1e-12)
        # the second baseline, MuJoCo's C loop, and the per-method limit of 4 calls a step
        assert r["method_ratios_rollout"][m] == pytest.approx(
            v["testbed_steps_per_s"] / v["rollout_steps_per_s"], rel=1e-12)
        assert r["method_end_to_end_ratios_rollout"][m] == pytest.approx(
            v["end_to_end_steps_per_s"] / v["rollout_steps_per_s"], rel=1e-12)
        assert r["method_end_to_end_over_method"][m] == pytest.approx(
            v["end_to_end_steps_per_s"] / v["testbed_steps_per_s"], rel=1e-12)
        us, step = r["method_law_us_per_call"][m], 1.0 / v["bare_steps_per_s"]
        assert us > 0.0
        assert r["method_limits"][m] == pytest.approx(step / (step + 4e-6 * us), rel=1e-12)
        assert 0.0 < r["method_limits"][m] < 1.0
    assert r["rollout_steps_per_s"] > 0.0
    assert r["end_to_end_1khz_ratio"] == pytest.approx(  # over its own bare, beside it
        r["end_to_end_1khz_steps_per_s"] / r["bare_1khz_steps_per_s"], rel=1e-12)
    assert r["realtime_1khz_ratio"] == pytest.approx(
        r["realtime_1khz_steps_per_s"] / r["bare_1khz_steps_per_s"], rel=1e-12)
    assert r["end_to_end_1khz_ratio_rollout"] == pytest.approx(
        r["end_to_end_1khz_steps_per_s"] / r["rollout_steps_per_s"], rel=1e-12)
    from experiments.commands import bench

    seen = []
    monkeypatch.setattr(bench, "run_bench", lambda *a: seen.append(a) or r)
    assert main(["bench", "--repeat", "1", "--duration", "0.05", "--method-duration", "0.03",
                 "--no-sweep"]) == 0  # fmt: skip
    assert seen == [(1, False, 0.05, False, False, 0.03)]  # the options reach run_bench
    out = capsys.readouterr().out
    assert "ratio (b)/(a)" in out and "bare mj_step" in out
    assert "0.05 s motion through the ASC" in out  # the report's method_motion_s
    for m in r["method_ratios"]:  # a row per method with its ratio
        assert any(line.split()[:1] == [m] and f"{r['method_ratios'][m]:.3f}" in line
                   for line in out.splitlines()), m  # fmt: skip


def test_method_motion_is_cut_to_the_duration():
    from experiments.commands.bench import method_motion_seconds

    assert method_motion_seconds() == 1.4 and method_motion_seconds(10.0) == 1.4
    assert method_motion_seconds(0.05) == 0.05  # cut to --duration
    assert method_motion_seconds(0.05, 0.03) == 0.03 and method_motion_seconds(None, 7.5) == 7.5


def test_bench_bad_repeat_and_method_duration(capsys):
    assert main(["bench", "--repeat", "0"]) == 2
    assert capsys.readouterr().err.strip() == "error: --repeat must be ≥ 1, got 0"
    for bad in ("0", "7.6"):
        assert main(["bench", "--method-duration", bad]) == 2
        assert capsys.readouterr().err.strip() == (
            "error: --method-duration must be in (0, 7.5] s (the paper motion from 2.5 s to "
            f"its end), got {float(bad):g}")


def test_bench_runs_across_the_asc_at_the_default_duration(capsys):
    """Issue 11.1: the bench at its default 10 s crosses the ASC with two samples per run;
    its closed-loop runs must complete (a sample-based check once failed them at 5.0 s)."""
    assert main(["bench", "--repeat", "1", "--no-sweep", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["duration_s"] == 10.0 and r["steps_per_run"] == 40000
    assert r["method_motion_s"] == 1.4  # METHOD_MOTION's own length at the default duration
    assert r["testbed_steps_per_s"] > 0 and r["kernel_python_callback_steps_per_s"] > 0


def test_every_ratio_is_paired_within_its_repeat(monkeypatch):
    """The VM's speed moves between the phases of a bench (docs/performance.md: bare 48,238
    and rollout 34,051 steps/s in one bench). A fake machine whose speed changes at every
    bare measurement (x1, x3, x0.5, ...) and holds until the next: each ratio must come out
    as the fake's true ratio, as the paired quotients of one repeat give it. Quotients of
    the medians of different phases do not (the 1 kHz runs over the main loop's bare, the
    grasp's testbed runs after all its bare ones: both off by the drift)."""
    import itertools
    from types import SimpleNamespace

    from experiments.commands import bench

    speeds = itertools.cycle([1.0, 3.0, 0.5, 2.0, 0.25, 1.5, 4.0])
    vm = SimpleNamespace(s=1.0)
    BARE, ROLL = 40000.0, 50000.0  # steps/s of the fake machine at speed 1

    def bare(scn, law):
        vm.s = next(speeds)  # the machine's speed moves here, and holds until the next
        return BARE * vm.s

    def testbed(scn, law, fast=True, native=True):
        khz = scn.control.rate_hz == 1000.0
        ratio = 0.95 if khz else 0.8 if native and fast else 0.6 if fast else 0.1
        return BARE * vm.s * ratio

    def logging(scn, law, folder):
        ratio = 0.9 if scn.control.rate_hz == 1000.0 else 0.7
        return {"steps": 1000.0, "run_wall_s": 1000.0 / (BARE * vm.s * ratio),
                "fraction": 0.1, "output_fraction": 0.1, "sample_s": 0.0, "result_s": 0.0,
                "write_run_s": 0.0, "write_recording_s": 0.0, "write_outputs_s": 0.0}

    monkeypatch.setattr(bench, "bare_steps_per_s", bare)
    monkeypatch.setattr(bench, "rollout_steps_per_s", lambda scn, law: ROLL * vm.s)
    monkeypatch.setattr(bench, "testbed_steps_per_s", testbed)
    monkeypatch.setattr(bench, "logging_overhead", logging)
    monkeypatch.setattr(bench, "law_us_per_call", lambda scn, law: 1.0)
    monkeypatch.setattr(bench, "monitor_cost", lambda scn, law: 1.0)
    monkeypatch.setattr(bench, "controller_speeds", lambda repeat, duration: {})
    monkeypatch.setattr(bench, "mechanism_speeds", lambda repeat: {})
    r = bench.run_bench(repeat=3, sweep=False, duration=0.05, python_law=True)
    assert r["ratio"] == pytest.approx(0.8, rel=1e-12)
    assert r["kernel_python_callback_ratio"] == pytest.approx(0.6, rel=1e-12)
    assert r["python_law_ratio"] == pytest.approx(0.1, rel=1e-12)
    assert r["end_to_end_ratio"] == pytest.approx(0.7, rel=1e-12)
    assert r["realtime_1khz_ratio"] == pytest.approx(0.95, rel=1e-12)
    assert r["end_to_end_1khz_ratio"] == pytest.approx(0.9, rel=1e-12)
    assert r["end_to_end_1khz_ratio_rollout"] == pytest.approx(0.9 * BARE / ROLL, rel=1e-12)
    for m, v in r["method_steps_per_s"].items():
        assert v["ratio"] == pytest.approx(0.8, rel=1e-12), m
        assert v["ratio_rollout"] == pytest.approx(0.8 * BARE / ROLL, rel=1e-12), m
        assert v["end_to_end_ratio"] == pytest.approx(0.7, rel=1e-12), m
        assert v["end_to_end_ratio_rollout"] == pytest.approx(0.7 * BARE / ROLL, rel=1e-12), m
        assert v["end_to_end_over_method"] == pytest.approx(0.7 / 0.8, rel=1e-12), m
    g = r["grasp"]
    assert g["weld_ratio"] == pytest.approx(0.8, rel=1e-12)
    assert g["friction_ratio"] == pytest.approx(0.8, rel=1e-12)


def test_paired_refuses_unpaired_lists():
    from experiments.commands.bench import paired

    assert paired([2.0, 9.0, 1.0], [1.0, 3.0, 2.0]) == 2.0  # the median of 2, 3 and 0.5
    with pytest.raises(ValueError, match="2 numerators against 1 denominators"):
        paired([1.0, 2.0], [1.0])
