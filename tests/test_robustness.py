"""asc-testbed robustness (issue 14.4): random plants, the same for every method, and a
deterministic, resumable study whose summary is the aggregate of its runs."""

from __future__ import annotations

import csv
import shutil

import numpy as np
import pytest

from controller.errors import ScenarioError
from controller.params import SystemParams
from experiments.cli import main
from experiments.commands.robustness import draw_plants, load_robustness, run_robustness

STUDY = """[robustness]
set = ["trajectory.duration=1.0"]
methods = ["paper", "redundant"]
levels = [0.0, 0.1]
parameters = ["m1", "m3", "I3"]
samples = 2
seed = 4
[robustness.grid]
"control.rate_hz" = [0, 1000]
"""


def _files(folder):
    out = {}
    for p in sorted(folder.rglob("*")):
        if p.is_file() and p.name in ("summary.json", "timeseries.csv", "scenario.toml",
                                      "runs.csv", "robustness.csv"):  # fmt: skip
            out[str(p.relative_to(folder))] = p.read_bytes()
    return out


def test_plants_are_seeded_scaled_by_level_and_level_0_is_the_model():
    sys_ = SystemParams()
    a = draw_plants(sys_, ["m1", "m3", "I3"], 0.1, 5, seed=3)
    b = draw_plants(sys_, ["m1", "m3", "I3"], 0.2, 5, seed=3)
    assert a == draw_plants(sys_, ["m1", "m3", "I3"], 0.1, 5, seed=3)  # seeded
    assert a != draw_plants(sys_, ["m1", "m3", "I3"], 0.1, 5, seed=4)
    nominal = {"m1": 0.5, "m3": 0.6, "I3": sys_.inertia3}
    for pa, pb in zip(a, b, strict=True):
        for k, v in nominal.items():
            ua, ub = pa[k] / v - 1.0, pb[k] / v - 1.0
            assert abs(ua) <= 0.1 and ub == pytest.approx(2 * ua, rel=1e-12, abs=1e-15)
    assert draw_plants(sys_, ["m1"], 0.0, 5, seed=3) == [{"m1": 0.5}]
    u = np.array([[p[k] / nominal[k] - 1 for k in nominal] for p in
                  draw_plants(sys_, list(nominal), 0.1, 2000, seed=0)])  # fmt: skip
    assert np.all(np.abs(u) <= 0.1) and np.abs(u.mean(axis=0)).max() < 0.006  # uniform in ±10 %


def test_the_same_plants_for_every_method_and_grid_cell(tmp_path):
    f = tmp_path / "r.toml"
    f.write_text(STUDY)
    study = load_robustness(f)
    assert len(study.runs) == 2 * (1 + 2) * 2
    plants = {}
    for r in study.runs:
        plants.setdefault((r.level, r.sample), set()).add(tuple(sorted(r.plant.items())))
        assert r.scenario.control.method == r.method
        assert r.scenario.control.rate_hz == r.cell["control.rate_hz"]
        if r.level == 0.0:
            assert r.scenario.ideal or r.scenario.control.rate_hz > 0  # no [plant] at level 0
        else:
            assert r.scenario.plant_system.m3 == r.plant["m3"] and r.scenario.system.m3 == 0.6
    assert all(len(v) == 1 for v in plants.values())


def test_study_files_aggregate_the_runs_and_resume_byte_identical(tmp_path):
    f = tmp_path / "r.toml"
    f.write_text(STUDY)
    study = load_robustness(f)
    out = tmp_path / "o"
    res = run_robustness(study, out, workers=2, progress=False, figures=False, record=False)
    assert len(res.ran) == 12 and (out / "runs").is_dir()
    rows = list(csv.DictReader((out / "runs.csv").open()))
    assert [r["name"] for r in rows] == [r.name for r in study.runs]
    assert {"plant.m1", "plant.m3", "plant.I3", "control.rate_hz", "saturated_fraction"} <= set(
        rows[0])
    summ = list(csv.DictReader((out / "robustness.csv").open()))
    for s in summ:  # an independent aggregate of runs.csv
        mine = [r for r in rows if r["method"] == s["method"] and r["level"] == s["level"]
                and r["control.rate_hz"] == s["control.rate_hz"]]  # fmt: skip
        ok = [r for r in mine if r["completed"] == "true"]
        assert int(s["n_runs"]) == len(mine)
        assert float(s["success_rate"]) == pytest.approx(len(ok) / len(mine), abs=0)
        if ok:
            tau = [float(r["max_abs_torque_Nm"]) for r in ok]
            assert float(s["max_abs_torque_Nm_p95"]) == pytest.approx(np.percentile(tau, 95),
                                                                      rel=1e-15)  # fmt: skip
    before = _files(out)
    # serial in another folder: the same files
    serial = tmp_path / "serial"
    run_robustness(study, serial, workers=1, progress=False, figures=False, record=False)
    assert _files(serial) == before
    # an interrupted study: one run folder lost; the same command redoes only it
    lost = study.runs[3].name
    shutil.rmtree(out / "runs" / lost)
    res2 = run_robustness(study, out, workers=2, progress=False, figures=False, record=False)
    assert res2.ran == [lost] and _files(out) == before


def test_no_timeseries_leaves_out_only_the_samples_and_resumes(tmp_path, capsys):
    """--no-timeseries (a large study: 7.8 MB a 10 s run): the run folders have no
    timeseries.csv, every other file (summaries, tables) is byte for byte the study's with
    them; such a folder is complete for a study without samples and redone for one with."""
    body = STUDY.replace("samples = 2", "samples = 1").replace('[0, 1000]', '[1000]')
    f = tmp_path / "r.toml"
    f.write_text(body)
    study = load_robustness(f)
    full, bare = tmp_path / "full", tmp_path / "bare"
    run_robustness(study, full, workers=1, progress=False, figures=False, record=False)
    assert main(["robustness", str(f), "--out", str(bare), "--no-record", "--no-figures",
                 "--no-timeseries", "--workers", "1", "-q"]) == 0  # fmt: skip
    capsys.readouterr()
    assert not list(bare.rglob("timeseries.csv")) and len(list(full.rglob("timeseries.csv"))) == 4
    with_ts = {k: v for k, v in _files(full).items() if not k.endswith("timeseries.csv")}
    assert _files(bare) == with_ts
    res = run_robustness(study, bare, workers=1, progress=False, figures=False, record=False,
                         timeseries=False)  # fmt: skip
    assert res.ran == []  # complete without samples
    res = run_robustness(study, bare, workers=1, progress=False, figures=False, record=False)
    assert len(res.ran) == 4 and _files(bare) == _files(full)  # asked with samples: redone


def test_sweep_without_timeseries_needs_no_figures_and_no_record(tmp_path, capsys):
    assert main(["sweep", "--out", str(tmp_path / "s"), "--no-timeseries"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--no-figures and --no-record" in err[0], err
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("levels = [0.1, 1.0]", "levels[1] must be in [0, 1)"),
        ('methods = ["paper", "magic"]', "unknown method(s) magic"),
        ("samples = 0", "samples must be an integer >= 1"),
        ('parameters = ["m7"]', "parameters must be a non-empty list of [system] keys"),
        ("seeds = 3", "unknown key(s) seeds in [robustness]"),
        ('set = ["control.kq=1"]', "unknown key 'kq' in [control]"),
    ],
)
def test_bad_study_files_are_one_line_and_exit_2(tmp_path, capsys, body, message):
    f = tmp_path / "r.toml"
    f.write_text(f"[robustness]\n{body}\n")
    with pytest.raises(ScenarioError, match=None):
        load_robustness(f)
    assert main(["robustness", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and len(err.strip().splitlines()) == 1 and message in err
    assert not (tmp_path / "o").exists()
