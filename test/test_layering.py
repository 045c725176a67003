"""Imports go one way (docs/architecture.md): quad_common below; quad_control (controllers) and
quad_sim_node (vehicle) beside each other, never importing each other; quad_sitl (tooling, CLI)
on top. Walked from the source text (ast), imports inside functions included, transitively for
the controller processes; ROS-free cores import no ROS; no import cycle."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("quad_common", "quad_control", "quad_sim_node", "quad_sitl")
ROS = ("rclpy", "rosidl_runtime_py", "geometry_msgs", "nav_msgs", "std_msgs", "rosgraph_msgs",
       "trajectory_msgs", "diagnostic_msgs", "builtin_interfaces", "tf2_msgs",
       "visualization_msgs")
#: the ROS-free cores: mathematics, rules and data, no rclpy
CORES = ("quad_common", "quad_control.core", "quad_sim_node.core")
NOT_CORE = ("quad_common.ros",)


def _modules():
    mods = {}
    for pk in PACKAGES:
        for f in (ROOT / pk).rglob("*.py"):
            name = ".".join(f.relative_to(ROOT).with_suffix("").parts)
            mods[name.removesuffix(".__init__")] = f
    return mods


MODS = _modules()


def _targets(cur: str, node) -> set[str]:
    """The project modules (and external top-level names) an import statement names."""
    names = []
    if isinstance(node, ast.Import):
        names = [a.name for a in node.names]
    else:
        base = node.module or ""
        if node.level:
            parts = cur.split(".")
            pkg = MODS[cur].name == "__init__.py"
            parts = parts[:len(parts) - node.level + (1 if pkg else 0)]
            base = ".".join(parts + ([base] if base else []))
        names = [base] + [f"{base}.{a.name}" for a in node.names]
    out = set()
    for n in names:
        if n.split(".")[0] not in PACKAGES:
            out.add(n)  # external: kept as named
            continue
        while n and n not in MODS:
            n = n.rpartition(".")[0]
        if n and n != cur:
            out.add(n)
    return out


def _edges():
    edges = {}
    for m, f in MODS.items():
        e = set()
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                e |= _targets(m, node)
        edges[m] = e
    return edges


EDGES = _edges()


def _layer(m: str) -> str:
    return m.split(".")[0]


ALLOWED = {"quad_common": {"quad_common"},
           "quad_control": {"quad_common", "quad_control"},
           "quad_sim_node": {"quad_common", "quad_sim_node"},
           "quad_sitl": set(PACKAGES)}


@pytest.mark.parametrize("mod", sorted(MODS))
def test_imports_go_one_way(mod):
    bad = sorted(t for t in EDGES[mod] if _layer(t) in PACKAGES
                 and _layer(t) not in ALLOWED[_layer(mod)])
    assert not bad, f"{mod} ({_layer(mod)}) imports {bad}: only {sorted(ALLOWED[_layer(mod)])}"


@pytest.mark.parametrize("mod", sorted(m for m in MODS if m.startswith(CORES)
                                       and not m.startswith(NOT_CORE)))
def test_cores_import_no_ros(mod):
    ros = sorted(t for t in EDGES[mod] if t.split(".")[0] in ROS)
    assert not ros, f"{mod} is a ROS-free core but imports {ros}"


def _reach(start: str) -> set[str]:
    seen, stack = set(), [start]
    while stack:
        x = stack.pop()
        if x in seen or x not in MODS:
            continue
        seen.add(x)
        parts = x.split(".")
        stack += [".".join(parts[:i]) for i in range(1, len(parts))]  # package __init__s
        stack += [t for t in EDGES[x] if t in MODS]
    return seen


def _entry_points():
    text = (ROOT / "setup.py").read_text()
    return dict(re.findall(r'"(\w+) = ([\w.]+):main"', text))


@pytest.mark.parametrize("name", ["trajectory_node", "asmc_position_node", "adrc_attitude_node"])
def test_controller_processes_never_load_the_simulator(name):
    mod = _entry_points()[name]
    reached = _reach(mod)
    sim = sorted(m for m in reached if _layer(m) in ("quad_sim_node", "quad_sitl"))
    assert not sim, f"{name} ({mod}) reaches {sim[:5]}"


@pytest.mark.parametrize("name", ["quad_sim_node", "mujoco_sim_node"])
def test_vehicle_processes_never_load_the_controllers(name):
    reached = _reach(_entry_points()[name])
    bad = sorted(m for m in reached if _layer(m) in ("quad_control", "quad_sitl"))
    assert not bad, f"{name} reaches {bad[:5]}"


def _cycles(edges):
    """Strongly connected components of more than one module (Tarjan), ignoring a package
    and its own submodule re-exporting each other."""
    index, low, on, stack, out, c = {}, {}, set(), [], [], [0]

    def visit(v):
        index[v] = low[v] = c[0]
        c[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
            if w not in edges:
                continue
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
    return [s for s in out if not (len(s) == 2 and s[1].startswith(s[0] + "."))]


def test_no_import_cycle():
    cycles = _cycles({m: {t for t in e if t in MODS} for m, e in EDGES.items()})
    assert not cycles, "import cycles: " + "; ".join(" <-> ".join(c) for c in cycles)


def test_the_cycle_finder_finds_one():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_the_walk_sees_function_level_imports():
    # quad_sitl.cli imports its subcommands' modules inside the functions that run them
    assert "quad_sitl.launch.run" in EDGES["quad_sitl.cli"]
    assert {_layer(m) for m in MODS} == set(PACKAGES)
