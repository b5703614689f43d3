"""Layers import downwards only, and no modules import each other in a circle (docs/design.md):
read every module's imports with ast."""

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


# --- import cycles -----------------------------------------------------------------------

PROJECT = ("controller", "experiments", "asc_testbed")
"""The project's packages whose modules may not import each other in a circle."""

def project_modules(root: Path, packages=PROJECT) -> dict[str, Path]:
    """Dotted module name → file, for every .py under the packages (a package is its
    __init__.py)."""
    out = {}
    for pkg in packages:
        for p in sorted((root / pkg).rglob("*.py")):
            rel = p.relative_to(root).with_suffix("")
            out[".".join(rel.parts).removesuffix(".__init__")] = p
    return out


def _known(name: str, modules) -> str | None:
    """The longest prefix of a dotted name that is a project module, or None."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def _targets(mod: str, path: Path, node: ast.AST, modules) -> list[str]:
    """The project modules an import statement of mod loads: the named module (for
    ``from pkg import name`` the submodule pkg.name if it is one, else pkg), and the packages
    above it that are not packages above mod (Python runs their __init__ first)."""
    named = []
    if isinstance(node, ast.Import):
        named = [_known(a.name, modules) for a in node.names]
    else:
        if node.level:  # relative: from the package of mod, level - 1 packages up
            base = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
            for _ in range(node.level - 1):
                base = base.rpartition(".")[0]
            target = f"{base}.{node.module}" if node.module else base
        else:
            target = node.module or ""
        for a in node.names:
            sub = f"{target}.{a.name}"
            named.append(sub if sub in modules else _known(target, modules))
    own = {mod.rsplit(".", k)[0] for k in range(mod.count(".") + 1)}
    out = []
    for t in named:
        if t is None:
            continue
        parts = t.split(".")
        for k in range(1, len(parts) + 1):
            up = ".".join(parts[:k])
            if up in modules and up not in own and up not in out:
                out.append(up)
    return out


def import_graph(root: Path, packages=PROJECT) -> dict[str, dict[str, int]]:
    """mod → {imported project module: line of the first import of it}, with every import
    statement of the file (module level, in functions, under ``if TYPE_CHECKING``)."""
    modules = project_modules(root, packages)
    graph: dict[str, dict[str, int]] = {}
    for mod, path in modules.items():
        edges: dict[str, int] = {}
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                for t in _targets(mod, path, node, modules):
                    if t != mod:
                        edges.setdefault(t, node.lineno)
        graph[mod] = edges
    return graph


def cycles(graph: dict[str, dict[str, int]]) -> list[frozenset[str]]:
    """The strongly connected sets of two or more modules (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[frozenset[str]] = []
    for start in graph:
        if start in index:
            continue
        work = [(start, iter(graph[start]))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on.add(start)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(graph.get(w, {}))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = set()
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.add(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(frozenset(comp))
    return out


def describe(comp: frozenset[str], graph, modules) -> str:
    """One cycle through the set (the shortest from its first module back to it), then every
    import inside the set, with file and line."""
    first = min(comp)
    prev: dict[str, str] = {}
    todo, seen, end = [first], {first}, None
    while todo and end is None:  # breadth first, inside the set, back to first
        nxt = []
        for v in todo:
            for w in graph[v]:
                if w == first:
                    end = v
                    break
                if w in comp and w not in seen:
                    seen.add(w)
                    prev[w] = v
                    nxt.append(w)
            if end is not None:
                break
        todo = nxt
    path = [end]
    while path[-1] != first:
        path.append(prev[path[-1]])
    path.reverse()
    lines = [" -> ".join([*path, first])]
    for v in sorted(comp):
        path = modules[v]
        rel = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
        for w, line in graph[v].items():
            if w in comp:
                lines.append(f"    {rel}:{line} imports {w}")
    return "\n".join(lines)


def test_no_import_cycles():
    """No two modules of controller/, experiments/, asc_testbed/ import each other in a
    circle, counting imports inside functions (a cycle only imports in the right order)."""
    graph = import_graph(ROOT)
    modules = project_modules(ROOT)
    found = cycles(graph)
    assert not found, "import cycles:\n" + "\n".join(describe(c, graph, modules) for c in found)


def test_the_kernels_know_no_method():
    """controller/compiled imports no module of controller/methods: each law writes its own
    kernel tables (kernel_pack), so a new method needs no change of the kernel's modules."""
    graph = import_graph(ROOT)
    bad = [f"{m} imports {t} (line {line})" for m, edges in graph.items()
           if m.startswith("controller.compiled") for t, line in edges.items()
           if t == "controller.methods" or t.startswith("controller.methods.")]  # fmt: skip
    assert not bad, bad


def test_cycle_finder_on_a_made_up_package(tmp_path):
    """The finder against a package whose cycles are known by construction: a relative
    module-level import and a function-level one close a cycle; an import of a package runs
    its __init__, which closes another; a chain without a way back is none."""
    def write(rel: str, text: str) -> None:
        p = tmp_path / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)

    write("pk/__init__.py", "")
    write("pk/a.py", "from . import b\n")
    write("pk/b.py", "def f():\n    from pk.a import x\n")  # a <-> b, in a function
    write("pk/c.py", "import pk.d\n")  # c -> d -> e: no cycle
    write("pk/d.py", "from .e import y\n")
    write("pk/e.py", "import os\n")
    write("pk/sub/__init__.py", "from pk import g\n")  # importing pk.sub.h runs pk.sub first
    write("pk/sub/h.py", "")
    write("pk/g.py", "from pk.sub.h import z\n")  # g -> pk.sub (its __init__) -> g
    graph = import_graph(tmp_path, ("pk",))
    assert graph["pk.b"] == {"pk.a": 2}
    assert graph["pk.g"] == {"pk.sub": 1, "pk.sub.h": 1}
    found = sorted(sorted(c) for c in cycles(graph))
    assert found == [["pk.a", "pk.b"], ["pk.g", "pk.sub"]]
    text = describe(frozenset({"pk.a", "pk.b"}), graph, project_modules(tmp_path, ("pk",)))
    assert text.splitlines()[0] == "pk.a -> pk.b -> pk.a"
