"""A vehicle written elsewhere (test/foreign_vehicle.py, from docs/interfaces.md only): it imports
nothing of this project, its physics is not ours (mass, inertia, drag, a constant wind, its own
integrator), and still passes check-vehicle and flies the paper scenario through
``quad-sitl run --vehicle PATH`` in lockstep (X, Y, Z <= 1 cm after 15 s) and in realtime."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

from quad_sitl.testing import check_vehicle

FOREIGN = Path(__file__).with_name("foreign_vehicle.py")
ROOT = FOREIGN.parents[1]
#: what a vehicle written against the document alone may import
ALLOWED = {"rclpy", "numpy", "builtin_interfaces", "geometry_msgs", "nav_msgs", "rosgraph_msgs",
           "std_msgs", "diagnostic_msgs", "__future__"}
PROJECT = {"quad_common", "quad_control", "quad_sim_node", "quad_sitl"}


def test_it_imports_nothing_of_this_project():
    tree = ast.parse(FOREIGN.read_text())
    tops = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            tops |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, "a relative import"
            tops.add(node.module.split(".")[0])
    stdlib = set(sys.stdlib_module_names)
    assert not tops & PROJECT
    assert tops <= ALLOWED | stdlib, tops - ALLOWED - stdlib
    # nor does it reach the project through sys.path or importlib
    text = FOREIGN.read_text()
    assert "sys.path" not in text and "importlib" not in text and "__import__" not in text


@pytest.mark.graph
@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_it_passes_check_vehicle(mode):
    rep = check_vehicle(str(FOREIGN), mode=mode)
    print(rep.format())
    if not rep.passed and mode == "realtime":  # realtime on a loaded machine: one retry
        rep = check_vehicle(str(FOREIGN), mode=mode)
        print(rep.format())
    assert rep.passed, rep.format()
    assert rep.item("odom_outer type").optional and rep.item("/diagnostics type").optional


def _run(tmp_path, *args):
    out = tmp_path / "out.json"
    p = subprocess.run([sys.executable, "-m", "quad_sitl.cli", "run", "paper", "--vehicle",
                        str(FOREIGN), "--quiet", "--json", str(out), *args], cwd=ROOT,
                       capture_output=True, text=True, timeout=900)
    print(p.stdout[-3000:], p.stderr[-3000:])
    return p, out


@pytest.mark.graph
def test_it_flies_the_paper_scenario_in_lockstep(tmp_path):
    """20 s of the paper scenario (the steady-state window starts at 15 s). Measured: X 0.9 mm,
    Y 0.6 mm, Z 0.02 mm. No /diagnostics from the vehicle, no odom_outer: the launcher waits
    for the contract's required part only and does not take the vehicle for hung."""
    p, out = _run(tmp_path, "--duration", "20")
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr
    res = json.loads(out.read_text())
    ss = res["steady_state"]
    for a in "xyz":
        assert ss["max_abs_error_m"][a] <= 0.01, ss
    # the results took the vehicle's reported payload events (none), and said so
    assert "payload events: none reported by the vehicle" in p.stdout


@pytest.mark.wallclock
@pytest.mark.graph
def test_it_flies_briefly_in_realtime(tmp_path):
    """6 s on the wall clock; the tracking is loose on a loaded shared machine (measured at
    load average 12: max |e| 8 mm over 6.5 s), so the bar here is that it flies and stays near
    the reference."""
    p, out = _run(tmp_path, "--mode", "realtime", "--duration", "6")
    assert p.returncode == 0, p.stderr
    rt = json.loads(out.read_text())
    print({k: rt[k] for k in rt if "track" in k})
    assert "tracking over" in p.stdout
    line = next(ln for ln in p.stdout.splitlines() if "tracking over" in ln)
    max_e = float(line.split("max |e|")[1].split("m,")[0])
    assert max_e < 0.1
