"""Layers import downwards only (docs/design.md): read every module's imports with ast."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

LAYERS = ["controller", "experiments.sim", "experiments.output", "experiments.commands",
          "experiments.cli", "experiments.studies", "experiments.tools"]  # fmt: skip
"""Bottom to top; a module may import its own layer and the ones below it."""

FORBIDDEN_IN_CONTROLLER = ("mujoco", "rerun", "matplotlib", "experiments", "imageio", "av")


def _layer(module: str) -> int | None:
    best = None
    for i, name in enumerate(LAYERS):
        if module == name or module.startswith(name + "."):
            best = i
    return best


def _imports(path: Path) -> list[str]:
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append(node.module)
    return out


def _modules():
    for pkg in ("controller", "experiments"):
        for p in sorted((ROOT / pkg).rglob("*.py")):
            rel = p.relative_to(ROOT).with_suffix("")
            yield ".".join(rel.parts).removesuffix(".__init__"), p


def test_layers_import_downwards_only():
    bad = []
    for mod, path in _modules():
        own = _layer(mod)
        if own is None:  # experiments/__init__.py
            continue
        for imp in _imports(path):
            other = _layer(imp)
            if other is not None and other > own:
                bad.append(f"{mod} imports {imp}")
    assert not bad, bad


def test_controller_imports_no_simulator_viewer_or_plotting():
    bad = [f"{mod} imports {imp}" for mod, path in _modules() if mod.startswith("controller")
           for imp in _imports(path) if imp.split(".")[0] in FORBIDDEN_IN_CONTROLLER]  # fmt: skip
    assert not bad, bad


def test_solvers_are_imported_only_by_the_laws_that_need_them():
    """CasADi and scipy (methods "optimal", "lqr") are imported inside functions, so the
    other laws and a plain ``import controller`` stay numpy only (docs/design.md)."""
    import subprocess
    import sys

    code = ("import sys; from controller.methods import make_law; "
            "from controller.scenario import load_scenario; "
            "[make_law(load_scenario('', 't', [f'control.method=\"{m}\"'])) "
            " for m in ('paper', 'none', 'consistent', 'switch')]; "
            "print(sorted(m for m in ('casadi', 'scipy') if m in sys.modules))")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, check=True).stdout  # fmt: skip
    assert out.strip() == "[]"
    top = [f"{mod} imports {imp}" for mod, path in _modules() if mod.startswith("controller")
           for node in ast.parse(path.read_text()).body
           if isinstance(node, (ast.Import, ast.ImportFrom))
           for imp in ([a.name for a in node.names] if isinstance(node, ast.Import)
                       else [node.module or ""])
           if imp.split(".")[0] in ("casadi", "scipy")]  # fmt: skip
    assert not top, top
