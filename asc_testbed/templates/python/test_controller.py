"""The controller passes its scenario's [checks] in asc-testbed (locally: pytest -q; in CI)."""

from pathlib import Path

import asc_testbed

HERE = Path(__file__).resolve().parent


def test_the_checks_of_scenario_toml_pass():
    scenario = asc_testbed.load_scenario(HERE / "scenario.toml")
    result = asc_testbed.run(scenario)
    summary = result.summary()
    assert result.completed, result.error
    failed = [c for c in summary["checks"] if c["passed"] is False]
    assert summary["checks_passed"], failed
