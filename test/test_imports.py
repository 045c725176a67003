"""Imports go one way: no cycle between the modules of the four packages (ast, no import).

Every ``import`` counts, at module level and inside functions, so a cycle hidden behind a
function-local import is still one.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("quad_common", "quad_control", "quad_sim_node", "quad_sitl")


def _modules(root: Path = ROOT) -> dict:
    """``{dotted name: path}`` of every module of :data:`PACKAGES` (a package is its
    ``__init__``)."""
    mods = {}
    for pkg in PACKAGES:
        for f in sorted((root / pkg).rglob("*.py")):
            parts = f.relative_to(root).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            mods[".".join(parts)] = f
    return mods


def _targets(mods: dict, name: str, node) -> set:
    """The project modules an import statement in module ``name`` names."""
    if isinstance(node, ast.Import):
        wanted = [a.name for a in node.names]
    else:
        base = node.module or ""
        if node.level:
            pkg = name.split(".")
            if mods[name].name != "__init__.py":
                pkg = pkg[:-1]
            pkg = pkg[:len(pkg) - node.level + 1]
            base = ".".join(pkg + ([base] if base else []))
        wanted = [base] + [f"{base}.{a.name}" for a in node.names]
    out = set()
    for w in wanted:
        while w and w not in mods:
            w = w.rpartition(".")[0]
        if w and w != name:
            out.add(w)
    return out


def import_graph(root: Path = ROOT) -> dict:
    """``{module: set of project modules it imports}``, module-level and function-level."""
    mods = _modules(root)
    edges = {}
    for name, path in mods.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        edges[name] = set()
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                edges[name] |= _targets(mods, name, node)
    return edges


def cycles(edges: dict) -> list:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def test_the_walk_sees_every_package_and_function_level_imports():
    edges = import_graph()
    assert {m.split(".")[0] for m in edges} == set(PACKAGES)
    # quad_sitl.cli imports its subcommands' modules; some of them only when they run
    assert "quad_sitl.launch.run" in edges["quad_sitl.cli"]


def test_cycles_finds_a_cycle_through_a_function_level_import(tmp_path):
    pkg = tmp_path / "quad_sitl"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from quad_sitl import b\n")
    (pkg / "b.py").write_text("def f():\n    from quad_sitl.a import g\n")
    for other in PACKAGES[:-1]:
        (tmp_path / other).mkdir()
        (tmp_path / other / "__init__.py").write_text("")
    assert cycles(import_graph(tmp_path)) == [["quad_sitl.a", "quad_sitl.b"]]


def test_no_import_cycle():
    found = cycles(import_graph())
    assert not found, "import cycles: " + "; ".join(" <-> ".join(c) for c in found)
