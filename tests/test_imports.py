"""The house rules on imports, read from the source with :mod:`ast` (docs/ARCHITECTURE.md):

- no import circle among the falloff modules (``if TYPE_CHECKING:`` imports are for annotations
  only and do not run, so they do not count);
- no import inside a function, except the optional dependencies that are slow or may be missing
  (open3d, dask.distributed, pxr, rhino3dm) and the ``falloff app`` command's load of the widget
  (the engine never imports Jupyter unless that command is run);
- the engine never imports the widget (but for that one command).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = {"falloff.engine": ROOT / "engine", "falloff.widget": ROOT / "widget"}

# Imports allowed inside a function: (importing module, imported module) -> why.
LAZY_OK = {
    ("falloff.engine.mesh", "open3d"): "optional at import time: open3d takes ~1 s and prints a banner",
    ("falloff.engine.bake.runners", "distributed"): "optional: the [bake] extra",
    ("falloff.engine.rhino", "rhino3dm"): "optional: the [nurbs] extra",
    ("falloff.engine.cli", "falloff.widget.serve"): "the `falloff app` command only: Jupyter is the [lab] extra",
}


def _modules() -> dict[str, Path]:
    mods = {}
    for pkg, folder in PACKAGES.items():
        for path in sorted(folder.rglob("*.py")):
            parts = list(path.relative_to(folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            mods[".".join([pkg, *parts])] = path
    return mods


MODULES = _modules()


def _targets(module: str, path: Path, node: ast.Import | ast.ImportFrom) -> list[str]:
    """The modules an import statement loads (a ``from pkg import sub`` names the submodule)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    if node.level:
        package = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
        base = ".".join(package[: len(package) - node.level + 1] + ([node.module] if node.module else []))
    else:
        base = node.module or ""
    subs = [f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in MODULES]
    return subs if len(subs) == len(node.names) else [base, *subs]


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING"
    )


def _scan() -> tuple[dict[str, set[str]], list[tuple[str, int, str]]]:
    """The module-level import graph among falloff modules, and every import inside a function."""
    graph: dict[str, set[str]] = {}
    inner: list[tuple[str, int, str]] = []
    for module, path in MODULES.items():
        deps: set[str] = set()

        def visit(node: ast.AST, in_function: bool, module: str = module, path: Path = path, deps=deps) -> None:
            if isinstance(node, ast.If) and _is_type_checking(node):
                for child in node.orelse:
                    visit(child, in_function)
                return
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                for target in _targets(module, path, node):
                    if in_function:
                        inner.append((module, node.lineno, target))
                    if target in MODULES:
                        deps.add(target)
                return
            nested = in_function or isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            for child in ast.iter_child_nodes(node):
                visit(child, nested)

        visit(ast.parse(path.read_text(encoding="utf-8")), False)
        graph[module] = deps
    return graph, inner


GRAPH, INNER = _scan()


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module, or a module importing itself."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def connect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in graph[v]:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    return found


def test_the_scan_sees_the_house():
    # The scan must find the modules and their edges, or the checks below would pass on nothing.
    assert "falloff.engine.rig" in GRAPH and "falloff.widget.editor" in GRAPH
    assert "falloff.engine.deformer" in GRAPH["falloff.engine.rig"]
    assert "falloff.engine.mesh" in GRAPH["falloff.engine.distance"] or "falloff.engine.cvnet" in GRAPH[
        "falloff.engine.distance"
    ]


def test_cycle_finder_finds_a_circle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_circles():
    assert _cycles(GRAPH) == []


def test_no_imports_inside_functions():
    bad = [
        f"{module}:{line} imports {target}"
        for module, line, target in INNER
        if not any(module == m and (target == t or target.startswith(t + ".")) for m, t in LAZY_OK)
    ]
    assert bad == []


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m.startswith("falloff.engine")))
def test_engine_never_imports_the_widget(module):
    assert not [t for t in GRAPH[module] if t.startswith("falloff.widget") and (module, t) not in LAZY_OK]


def _reach(module: str) -> set[str]:
    """Every falloff module ``module`` loads, directly or through others."""
    seen: set[str] = set()
    todo = [module]
    while todo:
        for dep in GRAPH[todo.pop()]:
            if dep in GRAPH and dep not in seen:
                seen.add(dep)
                todo.append(dep)
    return seen


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m.startswith("falloff.engine.io")))
def test_files_never_call_back_into_the_rig(module):
    # io/ reads and writes records, arrays and names; the Rig calls it, never the other way round.
    above = {"falloff.engine.rig", "falloff.engine.store", "falloff.engine.history", "falloff.engine.bake"}
    assert not (_reach(module) & above)


def test_reach_follows_imports_through_other_modules():
    assert "falloff.engine.errors" in _reach("falloff.engine.rig")  # rig -> ... -> errors
    assert "falloff.engine.rig" in _reach("falloff.engine.store")


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m.startswith("falloff.engine")))
def test_no_engine_module_is_over_500_lines(module):
    # Small modules with one job (issue 15): a module that grows past this is split by job.
    assert len(MODULES[module].read_text(encoding="utf-8").splitlines()) <= 500
