"""`asc-testbed reproduce`: the paper's numbers beside the testbed's, judged at 10 %."""

from __future__ import annotations

import csv
import json

import pytest

from experiments.cli import main
from experiments.commands.reproduce import PAPER, _spec, paper_table


def _rows(e_narrow: float, e_wide: float, key: str = "energy_J") -> list[dict]:
    base = {"completed": True, "max_path_deviation_m": 0.25, "energy_J": 1.0,
            "energy_abs_net_power_J": 1.0}
    return [
        {**base, "neighbourhood": "threshold", key: e_narrow},
        {**base, "neighbourhood": "explicit", key: e_wide},
    ]


def _by_quantity(table: list[dict], fragment: str) -> list[dict]:
    return [r for r in table if fragment in r["quantity"]]


def test_agreement_is_judged_at_ten_percent_and_the_trend_by_its_sign():
    spec = _spec([], "test")
    # 9 % above and 9 % below the paper: both agree; the wide one is lower: trend agrees
    t = paper_table(spec, _rows(PAPER.energy_J * 1.09, PAPER.energy_wide_J * 0.91), "x")
    e = _by_quantity(t, "energy ∫Σ|τω|dt")
    assert [r["agreement"].split()[0] for r in e] == ["yes", "yes"]
    assert _by_quantity(t, "trend of ∫Σ|τω|dt")[0]["agreement"] == "yes"
    # 11 % off fails; a wider neighbourhood that costs more contradicts the paper's trend
    t = paper_table(spec, _rows(PAPER.energy_J * 1.11, PAPER.energy_J * 1.2), "x")
    e = _by_quantity(t, "energy ∫Σ|τω|dt")
    assert [r["agreement"].split()[0] for r in e] == ["no", "no"]
    assert _by_quantity(t, "trend of ∫Σ|τω|dt")[0]["agreement"] == "no"
    assert t[0]["paper"] == "3.04" and t[1]["paper"] == "2.84-3.24"


def test_calibrated_definition_is_listed_first_and_marked():
    spec = _spec([], "calibrated")
    t = paper_table(spec, _rows(15.6, 13.3, "energy_abs_net_power_J"), "calibrated",
                    "energy_abs_net_power_J")
    energies = [r for r in t if r["quantity"].startswith("energy")]
    assert "∫|Στω|dt" in energies[0]["quantity"] and "calibrated definition" in energies[0][
        "quantity"]
    assert energies[0]["testbed"] == "15.600" and energies[0]["agreement"].startswith("yes")


def test_reproduce_writes_the_table_from_the_runs_it_made(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["reproduce", "--out", str(out), "--quiet"]) == 0
    printed = capsys.readouterr().out
    rows = list(csv.DictReader((out / "reproduce.csv").open()))
    assert (out / "reproduce.md").read_text() in printed
    for label, folder in (("paper defaults", "paper_defaults"), ("calibrated", "calibrated")):
        mine = [r for r in rows if r["scenario"] == label]
        assert mine, label
        narrow = json.loads((out / folder / "F0star_50" / "summary.json").read_text())
        wide = json.loads((out / folder / "window_2.64-3.44" / "summary.json").read_text())
        assert (out / folder / "F0star_50" / "recording.rrd").is_file()
        assert (out / folder / "figures" / "fig7_path_a.png").is_file()
        for key, what in (("energy_J", "∫Σ|τω|dt"), ("energy_abs_net_power_J", "∫|Στω|dt")):
            e = [r for r in mine if r["quantity"].startswith(f"energy {what}")]
            assert float(e[0]["testbed"]) == pytest.approx(narrow[key], abs=5e-4)
            assert float(e[1]["testbed"]) == pytest.approx(wide[key], abs=5e-4)
        asc = [r for r in mine if r["quantity"] == "ASC time, s"][0]
        assert float(asc["testbed"]) == pytest.approx(narrow["t_asc_s"][0], abs=5e-5)
