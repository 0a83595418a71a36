"""No import circle inside ``src/robcal`` (docs/DESIGN.md: data flows one way).

Static analysis of the package's source: every ``import`` and ``from ... import`` statement of
every module counts, wherever it stands -- at module level, inside a function, or under ``if
TYPE_CHECKING:``. A function-level import does not fail at import time, but it is still a
dependency of the module that holds it: a module that needs another one only inside a function
is as tied to it as one that imports it on top, and a circle through a deferred import is a
layering fault the next refactoring turns into an ImportError. So a deferred import is allowed
(to keep ``import robcal`` and the CLI's start light), a circular one is not.

An edge goes to the module a statement names: ``from robcal.io import yaml_text`` is an edge to
``robcal.io.yaml_text`` (a submodule), ``from robcal.io import load_robot`` one to ``robcal.io``.
Importing a submodule is not counted as importing its parent packages (Python initialises them
first, but a package's ``__init__`` re-exporting its own submodules is not a circle).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import robcal

SRC = Path(robcal.__file__).parent


def _modules(root: Path) -> dict[str, Path]:
    """Every module of the package under ``root``: dotted name -> file."""
    out = {}
    for f in sorted(root.rglob("*.py")):
        parts = list(f.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


def import_graph(root: Path) -> dict[str, set[str]]:
    """Module -> the package's modules it imports (every import statement, any depth)."""
    mods = _modules(root)
    edges: dict[str, set[str]] = {m: set() for m in mods}
    for m, f in mods.items():
        package = m if f.name == "__init__.py" else m.rpartition(".")[0]
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"), str(f))):
            if isinstance(node, ast.Import):
                edges[m] |= {a.name for a in node.names if a.name in mods}
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join([*up, base] if base else up)
                for a in node.names:
                    target = f"{base}.{a.name}"
                    if target in mods:
                        edges[m].add(target)
                    elif base in mods:
                        edges[m].add(base)
    for m in edges:
        edges[m].discard(m)
    return edges


def circles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for start in sorted(edges):
        if start in index:
            continue
        work = [(start, iter(sorted(edges[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            v, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(edges[child]))))
                elif child in on_stack:
                    low[v] = min(low[v], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                component = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    component.append(w)
                    if w == v:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return found


@pytest.mark.slow
def test_no_import_circle_in_robcal() -> None:
    edges = import_graph(SRC)
    assert len(edges) > 80  # the whole package was read
    assert "robcal.robot" in edges["robcal.gravity"]  # function-level and typed imports count
    assert circles(edges) == []


def test_the_analysis_finds_the_circles_it_is_meant_to(tmp_path: Path) -> None:
    """A module-level, a function-level and a TYPE_CHECKING circle, and a relative import."""
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    files = {
        "__init__.py": "",
        "a.py": "from pkg import b\n",
        "b.py": "def f():\n    from pkg.a import x\n",
        "c.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg.sub import d\n",
        "sub/__init__.py": "",
        "sub/d.py": "from .. import c\n",
        "e.py": "import pkg.a\n",
    }
    for name, text in files.items():
        (pkg / name).write_text(text, encoding="utf-8")
    edges = import_graph(pkg)
    assert edges["pkg.sub.d"] == {"pkg.c"} and edges["pkg.e"] == {"pkg.a"}
    assert circles(edges) == [["pkg.a", "pkg.b"], ["pkg.c", "pkg.sub.d"]]


def private_imports(root: Path) -> list[str]:
    """Every ``from robcal.X import _name`` of a module other than X itself: a private name
    (one leading underscore, not a dunder) used across modules. Importing a private *module*
    (``from robcal import _kernels``) is allowed: the module is private to the package."""
    modules = _modules(root)
    found = []
    for name, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if not isinstance(node, ast.ImportFrom) or not (node.module or "").startswith("robcal"):
                continue
            for alias in node.names:
                private = alias.name.startswith("_") and not alias.name.startswith("__")
                submodule = f"{node.module}.{alias.name}" in modules
                if private and not submodule and node.module != name:
                    found.append(f"{name}: from {node.module} import {alias.name}")
    return found


def test_no_private_name_is_imported_across_modules() -> None:
    """A helper two modules share is public in the module that owns it (docs/DESIGN.md)."""
    assert private_imports(SRC) == []


def test_the_private_import_finder_finds_one(tmp_path: Path) -> None:
    pkg = tmp_path / "robcal"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "_kernels.py").write_text("")
    (pkg / "a.py").write_text("def _helper():\n    pass\n")
    (pkg / "b.py").write_text("from robcal.a import _helper\nfrom robcal import _kernels\n")
    assert private_imports(pkg) == ["robcal.b: from robcal.a import _helper"]
