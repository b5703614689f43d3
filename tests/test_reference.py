"""docs/scenario.md and docs/cli.md are generated from the code and current (issue 13.2)."""

from __future__ import annotations

from dataclasses import fields

from controller.scenario import _SECTIONS
from experiments.tools.reference import DOCS, cli_reference, field_docs, main, scenario_reference


def test_references_are_current(capsys):
    assert main(["--check"]) == 0, capsys.readouterr().err


def test_every_key_and_command_is_documented():
    text = scenario_reference()
    for section, cls in _SECTIONS.items():
        assert f"## [{section}]" in text
        docs = field_docs(cls)
        for f in fields(cls):
            assert f"| `{f.name}` |" in text, (section, f.name)
            assert docs.get(f.name), f"{section}.{f.name} has no docstring"
    cli = cli_reference()
    for cmd in ("plan", "run", "asc", "sweep", "reproduce", "view", "bench", "compare"):
        assert f"## asc-testbed {cmd}" in cli, cmd
    assert (DOCS / "scenario.md").read_text() == text


def test_check_fails_on_a_stale_file(tmp_path, monkeypatch, capsys):
    from experiments.tools import reference

    monkeypatch.setattr(reference, "DOCS", tmp_path)
    (tmp_path / "scenario.md").write_text("old\n")
    assert reference.main(["--check"]) == 1
    assert "stale: scenario.md, cli.md" in capsys.readouterr().err


def test_every_relative_link_in_the_docs_resolves():
    """README.md and docs/*.md link files that exist (anchors are not checked)."""
    import re

    root = DOCS.parent
    pages = [root / "README.md", root / "mjcf" / "README.md", *sorted(DOCS.glob("*.md"))]
    bad = []
    for page in pages:
        for target in re.findall(r"\]\(([^)\s]+)\)", page.read_text()):
            if "://" in target or target.startswith("#"):
                continue
            path = (page.parent / target.split("#")[0]).resolve()
            if not path.exists():
                bad.append(f"{page.relative_to(root)} -> {target}")
    assert not bad, bad
