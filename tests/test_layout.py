"""The size limits of docs/DESIGN.md: no module of ``src/robcal`` over 900 lines, no function
over 80, so that each stays one idea a reader can hold."""

from __future__ import annotations

import ast
from pathlib import Path

import robcal

SRC = Path(robcal.__file__).parent
MAX_FILE_LINES = 900
MAX_FUNCTION_LINES = 80


def oversized(root: Path) -> list[str]:
    """Every module over :data:`MAX_FILE_LINES` lines and every function (or method) over
    :data:`MAX_FUNCTION_LINES`, decorators and docstring included."""
    found = []
    for path in sorted(root.rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        name = path.relative_to(root.parent)
        if text.count("\n") > MAX_FILE_LINES:
            found.append(f"{name}: {text.count(chr(10))} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                first = min([node.lineno, *(d.lineno for d in node.decorator_list)])
                length = (node.end_lineno or node.lineno) - first + 1
                if length > MAX_FUNCTION_LINES:
                    found.append(f"{name}:{node.lineno} {node.name}: {length} lines")
    return found


def test_no_module_or_function_is_over_its_limit() -> None:
    assert oversized(SRC) == []


def test_the_size_check_finds_a_long_function_and_a_long_module(tmp_path: Path) -> None:
    pkg = tmp_path / "robcal"
    pkg.mkdir()
    body = "".join(f"    x{i} = {i}\n" for i in range(MAX_FUNCTION_LINES))
    (pkg / "long.py").write_text(f"def f():\n{body}")
    (pkg / "big.py").write_text("x = 1\n" * (MAX_FILE_LINES + 1))
    assert oversized(pkg) == ["robcal/big.py: 901 lines", "robcal/long.py:1 f: 81 lines"]
