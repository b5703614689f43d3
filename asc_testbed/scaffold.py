"""``asc-testbed new-controller DIR [--lang python|c]``: a starter project for your controller.

Writes into a new (or empty) folder:

========================================  ===================================================
file                                      what
========================================  ===================================================
controller_impl.py (python)               a controller of the contract: a PD on the plan
controller.c (c)                          (``spec.plan``) at the actuated joints, gains kp,
                                          kd from [control.params]
scenario.toml                             the paper's chain on a 1 kHz clock, the first 2 s
                                          of its motion (before the ASC at 3.04 s),
                                          control.controller relative to the folder,
                                          [checks] (torque, path deviation, completion)
test_controller.py                        pytest: ``asc_testbed.run`` of scenario.toml, its
                                          checks pass (the C one compiles controller.c first)
.github/workflows/controller.yml          CI: install asc-testbed, run pytest
README.md, .gitignore                     how to run it
========================================  ===================================================

The controller is named controller_impl.py, not controller.py: ``controller`` is a package
of the testbed. The templates live in asc_testbed/templates/ (python/, c/, common/); the
project passes its own test out of the box (tests/test_scaffold.py runs it).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from controller.errors import TestbedError

__all__ = ["ScaffoldError", "LANGUAGES", "new_controller", "project_files"]

LANGUAGES = ("python", "c")


class ScaffoldError(TestbedError):
    """new-controller cannot write the project (a folder that is not empty, a file in the
    way, an unknown language): bad input, one line, exit status 2."""


_COMMON = (
    ("common/github-workflow.yml", ".github/workflows/controller.yml"),
    ("common/gitignore", ".gitignore"),
    ("common/README.md", "README.md"),
)

_FILES = {
    "python": (("python/controller_impl.py", "controller_impl.py"),
               ("python/scenario.toml", "scenario.toml"),
               ("python/test_controller.py", "test_controller.py")),
    "c": (("c/controller.c", "controller.c"),
          ("c/scenario.toml", "scenario.toml"),
          ("c/test_controller.py", "test_controller.py")),
}  # fmt: skip

_BUILD_LINE = {
    "python": "",
    "c": "    asc-testbed build-controller controller.c       # libcontroller.so (pytest builds it"
         " too)\n",
}  # fmt: skip


def project_files(lang: str) -> tuple[tuple[str, str], ...]:
    """(template, path in the project) of every file a project of lang gets."""
    if lang not in _FILES:
        raise ScaffoldError(f"new-controller: --lang {lang!r}: expected one of "
                            f"{', '.join(LANGUAGES)}")  # fmt: skip
    return _FILES[lang] + _COMMON


def _requirement() -> str:
    """What the CI workflow installs: this testbed's version when it has one."""
    import asc_testbed

    v = asc_testbed.__version__
    return "asc-testbed" if v.startswith("0+") else f"asc-testbed=={v}"


def _check_folder(folder: Path) -> None:
    if folder.exists() and not folder.is_dir():
        raise ScaffoldError(f"new-controller: {folder} exists and is not a folder")
    if folder.is_dir():
        entries = sorted(p.name for p in folder.iterdir())
        if entries:
            shown = ", ".join(entries[:3]) + (", ..." if len(entries) > 3 else "")
            raise ScaffoldError(
                f"new-controller: {folder} is not empty ({len(entries)} entries: {shown}); "
                "give a new or empty folder"
            )


def new_controller(folder: str | Path, lang: str = "python") -> list[Path]:
    """Write a starter project of lang ("python" or "c") into folder (created if needed).

    Returns:
        The files written, relative to folder.

    Raises:
        ScaffoldError: folder is a file or a folder that is not empty, or lang is unknown.
        OSError: the folder cannot be written.
    """
    files = project_files(lang)
    folder = Path(folder)
    _check_folder(folder)
    root = resources.files("asc_testbed") / "templates"
    texts = []
    for src, dst in files:
        item = root.joinpath(*src.split("/"))
        if not item.is_file():
            raise ScaffoldError(
                f"new-controller: the template {src} is missing from the installed asc_testbed "
                "(package data asc_testbed/templates)"
            )
        text = item.read_text(encoding="utf-8")
        text = text.replace("{{ASC_TESTBED_REQUIREMENT}}", _requirement())
        text = text.replace("{{BUILD_LINE}}", _BUILD_LINE[lang])
        texts.append((Path(dst), text))
    folder.mkdir(parents=True, exist_ok=True)
    for rel, text in texts:
        out = folder / rel
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text, encoding="utf-8")
    return [rel for rel, _ in texts]
