"""No function of the project is longer than 80 lines (docstring included),
so each one can be read on one screen; numba kernels (``@njit``/``@jit``)
are excepted: one compiled pass per stage is kept whole on purpose (a call
between passes costs what the split would save)."""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("models", "planners", "mission", "comparisons", "synchron")
MAX_LINES = 80


def _compiled(node) -> bool:
    return any("jit" in ast.unparse(d) for d in node.decorator_list)


def long_functions(max_lines: int = MAX_LINES) -> list[str]:
    """'file:line name (N lines)' of every function over ``max_lines`` lines."""
    found = []
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and not _compiled(node):
                    n = node.end_lineno - node.lineno + 1
                    if n > max_lines:
                        found.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name} ({n} lines)")
    return found


def test_no_function_is_longer_than_80_lines():
    assert long_functions() == []


def test_the_check_finds_a_long_function(tmp_path):
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_LINES))
    tree = ast.parse(f"def f():\n{body}\n")
    node = tree.body[0]
    assert node.end_lineno - node.lineno + 1 > MAX_LINES and not _compiled(node)
