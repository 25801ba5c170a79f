"""The floors hold: models -> planners -> mission -> comparisons -> synchron.

No module imports one on a higher floor (imports inside functions count), and
no modules import one another in a circle. Read from the source with ``ast``,
so a lazy import that a test never runs is judged too.
"""
from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx

ROOT = Path(__file__).resolve().parents[1]
#: the packages from the bottom floor up
FLOORS = ("models", "planners", "mission", "comparisons", "synchron")


def _modules() -> dict[str, Path]:
    """Dotted module name -> file, for every module of the floors."""
    mods = {}
    for pkg in FLOORS:
        for p in sorted((ROOT / pkg).rglob("*.py")):
            parts = p.relative_to(ROOT).with_suffix("").parts
            mods[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = p
    return mods


def _imports(name: str, path: Path, mods: dict):
    """(line, module) of every project module the file imports, anywhere in it
    (relative imports resolved; ``from a import b`` names ``a.b`` when it is a module)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[:len(parts) - (node.level - 1)] + ([node.module] if node.module else []))
            targets = [base] + [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        found = set()
        for t in targets:
            while t and t not in mods:  # the project module a dotted name lies in
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
        yield from ((node.lineno, t) for t in sorted(found))


def _floor(module: str) -> int:
    return FLOORS.index(module.split(".")[0])


def _graph():
    mods = _modules()
    G = nx.DiGraph()
    G.add_nodes_from(mods)
    upward = []
    for name, path in mods.items():
        for line, target in _imports(name, path, mods):
            G.add_edge(name, target)
            if _floor(target) > _floor(name):
                upward.append(f"{path.relative_to(ROOT)}:{line} imports {target}")
    return G, upward


def test_no_module_imports_a_higher_floor():
    G, upward = _graph()
    assert {m.split(".")[0] for m in G} == set(FLOORS) and len(G) > 80  # every package was read
    assert upward == []


def test_no_import_circles():
    G, _ = _graph()
    assert list(nx.simple_cycles(G)) == []


def test_the_command_line_sits_on_top_and_the_errors_at_the_bottom():
    G, _ = _graph()
    assert set(G.predecessors("synchron.cli")) == {"synchron.__main__"}  # nothing else imports the entry point
    assert list(G.successors("models.errors")) == []  # the error types import nothing of the project


def test_the_reader_sees_lazy_and_relative_imports(tmp_path):
    """The checker itself: an import inside a function and a relative one are both found."""
    src = tmp_path / "mod.py"
    src.write_text("from . import errors\n\ndef f():\n    from comparisons.cli import main\n    import planners.base\n")
    mods = {"models.mod": src, "models.errors": src, "comparisons.cli": src, "planners.base": src}
    assert sorted(_imports("models.mod", src, mods)) == [(1, "models.errors"), (4, "comparisons.cli"),
                                                         (5, "planners.base")]
