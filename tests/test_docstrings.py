"""Every public name has a docstring (house rule; numpy style with array shapes where it takes or
returns arrays). Read from the source with :mod:`ast`: public modules (no leading underscore), their
public functions, classes, methods and properties (a property's setter shares its docstring)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _missing(path: Path) -> list[str]:
    out: list[str] = []

    def walk(body: list[ast.stmt], prefix: str) -> None:
        for node in body:
            if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                continue
            if node.name.startswith("_"):
                continue
            decorators = getattr(node, "decorator_list", [])
            setter = any(isinstance(d, ast.Attribute) and d.attr in ("setter", "deleter") for d in decorators)
            if not setter and ast.get_docstring(node) is None:
                out.append(f"{path.name}:{node.lineno} {prefix}{node.name}")
            if isinstance(node, ast.ClassDef):
                walk(node.body, f"{prefix}{node.name}.")

    walk(ast.parse(path.read_text(encoding="utf-8")).body, "")
    return out


def test_the_scan_finds_a_missing_docstring(tmp_path):
    f = tmp_path / "probe.py"
    f.write_text('class A:\n    """A."""\n\n    def b(self):\n        return 1\n\n    def _c(self):\n        pass\n')
    assert [m.split(" ")[1] for m in _missing(f)] == ["A.b"]


def test_every_public_name_has_a_docstring():
    missing = []
    for folder in ("engine", "widget"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            if path.name.startswith("_") and path.name != "__init__.py":
                continue
            missing += _missing(path)
    assert missing == []
