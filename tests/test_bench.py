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
    for k in ("verdict", "monitor"):  # one repeat: its cost over its own bare step
        assert r[f"{k}_us_per_step"] > 0.0
        assert r[f"{k}_fraction_of_step"] == pytest.approx(
            r[f"{k}_us_per_step"] * 1e-6 * r["bare_1khz_steps_per_s"], rel=1e-12)
    from experiments.commands import bench

    seen = []
    monkeypatch.setattr(bench, "run_bench", lambda *a: seen.append(a) or r)
    assert main(["bench", "--repeat", "1", "--duration", "0.05", "--method-duration", "0.03",
                 "--no-sweep"]) == 0  # fmt: skip
    assert seen == [(1, False, 0.05, False, False, 0.03)]  # the options reach run_bench
    out = capsys.readouterr().out
    assert "ratio (b)/(a)" in out and "bare mj_step" in out
    assert "0.05 s motion short of its ASC at 0.538 s" in out  # the report's method_motion_s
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
    and rollout 34,051 steps/s in one bench), and a ratio itself moves between repeats (the
    main (b)/(a) 0.72-1.02 over three repeats at 09:43 on 2026-12-25). A fake machine whose
    speed changes at every bare measurement and holds until the next, with each repeat's
    true ratios moved by a factor of its own: each ratio must come out as the median over
    the repeats of that repeat's true ratio (recorded by the fakes), as paired quotients
    give it. Quotients of medians do not (they take numerator and denominator from
    different repeats), nor quotients across phases (the 1 kHz runs over the main loop's
    bare step, the grasp's closed loops after all its bare runs)."""
    import itertools
    import statistics
    from types import SimpleNamespace

    from experiments.commands import bench

    speeds = itertools.cycle([1.0, 3.0, 0.5, 2.0, 0.25, 1.5, 4.0])
    factors = itertools.cycle([1.2, 0.8, 0.9, 1.1, 0.7])  # of the closed loops, per repeat
    out_f = itertools.cycle([0.95, 1.0, 0.85, 0.9])  # of the whole runs, per repeat
    vm = SimpleNamespace(s=1.0, f=1.0, g=1.0, key=None, n=-1, speed={})
    true: dict = {}  # (kind, scenario key) -> [(repeat, true ratio over bare)]
    BARE, ROLL = 40000.0, 50000.0  # steps/s of the fake machine at speed 1

    def key(scn):
        tr = scn.trajectory
        return (scn.control.method, scn.grasp.model, tr.duration, tuple(tr.start))

    def bare(scn, law):  # a repeat starts: the machine's speed and the repeat's factors move
        vm.s, vm.f, vm.g, vm.key, vm.n = (next(speeds), next(factors), next(out_f), key(scn),
                                          vm.n + 1)  # fmt: skip
        vm.speed[vm.n] = vm.s
        return BARE * vm.s

    def record(kind, scn, ratio):
        if key(scn) == vm.key:  # a warm-up of another scenario is in no repeat of its own
            true.setdefault((kind, key(scn)), []).append((vm.n, ratio))
        return ratio

    def testbed(scn, law, fast=True, native=True):
        khz = scn.control.rate_hz == 1000.0
        base = 0.95 if khz else 0.8 if native and fast else 0.6 if fast else 0.1
        kind = "1khz" if khz else "native" if native and fast else "pycb" if fast else "slow"
        return BARE * vm.s * record(kind, scn, base * vm.f)

    def logging(scn, law, folder):
        kind = "whole_1khz" if scn.control.rate_hz == 1000.0 else "whole"
        ratio = record(kind, scn, 0.7 * vm.f * vm.g)
        return {"steps": 1000.0, "run_wall_s": 1000.0 / (BARE * vm.s * ratio),
                "fraction": 0.1, "output_fraction": 0.1, "sample_s": 0.0, "result_s": 0.0,
                "write_run_s": 0.0, "write_recording_s": 0.0, "write_outputs_s": 0.0}

    monkeypatch.setattr(bench, "bare_steps_per_s", bare)
    monkeypatch.setattr(bench, "rollout_steps_per_s", lambda scn, law: ROLL * vm.s)
    monkeypatch.setattr(bench, "testbed_steps_per_s", testbed)
    monkeypatch.setattr(bench, "logging_overhead", logging)
    monkeypatch.setattr(bench, "law_us_per_call", lambda scn, law: 1.0)
    monkeypatch.setattr(bench, "monitor_cost", lambda scn, law: 1.0)
    monkeypatch.setattr(bench, "verdict_cost", lambda scn, law: 0.5)
    monkeypatch.setattr(bench, "controller_speeds", lambda repeat, duration: {})
    monkeypatch.setattr(bench, "mechanism_speeds", lambda repeat: {})
    # 4 s: the main runs, the grasp's 3 s and the 0.3 s method motion are scenarios of their own
    r = bench.run_bench(repeat=3, sweep=False, duration=4.0, python_law=True,
                        method_duration=0.3)  # fmt: skip

    def med(kind, k, over=None):
        """The median over the repeats of kind's true ratio (over kind `over`'s, same repeat)."""
        xs = dict(true[(kind, k)])
        ys = dict(true[(over, k)]) if over else dict.fromkeys(xs, 1.0)
        assert len(xs) == len(true[(kind, k)]), "one measurement of a kind per repeat"
        return statistics.median(xs[n] / ys[n] for n in xs)

    main = key(bench._paper_scenario(4.0))
    assert len(true[("native", main)]) == 3 and len(true[("1khz", main)]) == 3
    assert r["ratio"] == pytest.approx(med("native", main), rel=1e-12)
    assert r["kernel_python_callback_ratio"] == pytest.approx(med("pycb", main), rel=1e-12)
    assert r["python_law_ratio"] == pytest.approx(med("slow", main), rel=1e-12)
    assert r["end_to_end_ratio"] == pytest.approx(med("whole", main), rel=1e-12)
    assert r["realtime_1khz_ratio"] == pytest.approx(med("1khz", main), rel=1e-12)
    assert r["end_to_end_1khz_ratio"] == pytest.approx(med("whole_1khz", main), rel=1e-12)
    assert r["end_to_end_1khz_ratio_rollout"] == pytest.approx(
        med("whole_1khz", main) * BARE / ROLL, rel=1e-12)
    # the monitor's 1 µs over the bare step of each 1 kHz repeat
    assert r["monitor_fraction_of_step"] == pytest.approx(statistics.median(
        1e-6 * BARE * vm.speed[n] for n, _ in true[("1khz", main)]), rel=1e-12)
    assert r["verdict_fraction_of_step"] == pytest.approx(statistics.median(  # 0.5 µs
        0.5e-6 * BARE * vm.speed[n] for n, _ in true[("1khz", main)]), rel=1e-12)
    # the quotient of the medians is another number here: the test can tell them apart
    assert r["testbed_steps_per_s"] / r["bare_steps_per_s"] != pytest.approx(r["ratio"], rel=1e-3)
    for m, v in r["method_steps_per_s"].items():
        k = next(k for kind, k in true if kind == "native" and k[0] == m and k[2] == 0.3)
        assert len(true[("native", k)]) == 3, m  # --repeat's 3, no warm-up
        assert v["ratio"] == pytest.approx(med("native", k), rel=1e-12), m
        assert v["ratio_rollout"] == pytest.approx(med("native", k) * BARE / ROLL, rel=1e-12)
        assert v["end_to_end_ratio"] == pytest.approx(med("whole", k), rel=1e-12), m
        assert v["end_to_end_ratio_rollout"] == pytest.approx(med("whole", k) * BARE / ROLL,
                                                              rel=1e-12), m  # fmt: skip
        assert v["end_to_end_over_method"] == pytest.approx(med("whole", k, "native"),
                                                            rel=1e-12), m  # fmt: skip
    g = r["grasp"]
    for model in ("weld", "friction"):
        k = next(k for kind, k in true if k[1] == model and k[2] == 3.0)
        assert g[f"{model}_ratio"] == pytest.approx(med("native", k), rel=1e-12), model


def test_paired_refuses_unpaired_lists():
    from experiments.commands.bench import paired

    assert paired([2.0, 9.0, 1.0], [1.0, 3.0, 2.0]) == 2.0  # the median of 2, 3 and 0.5
    with pytest.raises(ValueError, match="2 numerators against 1 denominators"):
        paired([1.0, 2.0], [1.0])


def test_bench_sets_ratios_are_paired_within_their_round(monkeypatch, capsys):
    """`bench --sets`: each set's steps/s over L1-L2-R1's is the median over the rounds of
    the quotient within the round (the sets interleaved), on a fake machine whose speed
    moves at each round's first run and whose sets' true ratios move from round to round."""
    import itertools
    import statistics

    from controller.actuation import NONREDUNDANT_SETS
    from controller.compiled import fast
    from experiments.sim import simulate

    first = NONREDUNDANT_SETS[0].name
    speeds = itertools.cycle([1.0, 3.0, 0.5])
    factors = itertools.cycle([0.7, 1.0, 1.3, 0.9])
    state = {"s": 1.0, "f": 1.0}
    true: dict[str, list[float]] = {}

    def run(scn, law, record_dt=None, timing=None, **kw):
        name = law.S.name
        if name == first:
            state["s"], state["f"] = next(speeds), next(factors)
        rel = 1.0 if name == "L1-L2-R1" else state["f"] * (1 + NONREDUNDANT_SETS.index(law.S))
        true.setdefault(name, []).append(rel)
        timing.update(steps=1000.0, wall_s=1000.0 / (1e4 * state["s"] * rel))
        return type("R", (), {"completed": True})()

    monkeypatch.setattr(simulate, "run_mujoco", run)
    monkeypatch.setattr(fast, "control_calls", lambda *a: None)
    assert main(["bench", "--sets", "--repeat", "3", "--duration", "0.05", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    for name, rels in true.items():
        assert len(rels) == 3, name
        assert r["ratio_to_L1-L2-R1"][name] == pytest.approx(statistics.median(rels), rel=1e-12)
    # a quotient of the medians would differ: the test tells the two apart
    name = NONREDUNDANT_SETS[-1].name
    assert r["steps_per_s"][name] / r["steps_per_s"]["L1-L2-R1"] != pytest.approx(
        r["ratio_to_L1-L2-R1"][name], rel=1e-3)
