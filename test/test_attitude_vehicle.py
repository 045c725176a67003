"""An attitude-level vehicle (quad_sim_node.attitude_node, ``--vehicle attitude``): our plant with
its own PX4-style attitude loop, commanded by the ASMC's attitude and thrust setpoints. The
capability handshake (the contract's rows per interface, the launcher's choice of nodes) without
a graph; then one short flight through the graph with no ADRC process."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from quad_common.params import ParamError
from quad_common.ros import contract as c
from quad_common.ros import interface as q
from quad_sitl import scenario
from quad_sitl.launch import specs, vehicles

ROOT = Path(__file__).resolve().parents[1]


def test_the_vehicle_declares_what_it_accepts():
    assert vehicles.resolve("attitude").accepts == "attitude"
    assert vehicles.resolve("sim").accepts == "wrench"
    assert vehicles.resolve(str(ROOT / "test" / "foreign_vehicle.py"), "attitude").accepts \
        == "attitude"
    with pytest.raises(ParamError, match="accepts attitude"):
        vehicles.resolve("attitude", "wrench")
    with pytest.raises(ParamError, match="--vehicle-accepts"):
        vehicles.resolve("sim", "torque")


def test_the_required_part_follows_the_interface():
    att = c.scenario_flags(accepts="attitude")
    for mode in c.MODES:
        names = {i.name for i in c.required(mode, c.ACCEPTS, att)}
        assert names == {q.ATTITUDE_SETPOINT, q.THRUST_SETPOINT}
        assert {i.name for i in c.required(mode, c.ACCEPTS)} == {q.WRENCH_CMD}
    # no attitude controller: nothing waits for the applied torque
    assert "use_applied_torque" not in c.scenario_flags(use_applied_torque=True,
                                                          accepts="attitude")
    with pytest.raises(ValueError, match="interface"):
        c.scenario_flags(accepts="rates")


def test_the_launcher_leaves_the_adrc_out():
    sc = scenario.load("paper")
    names = [s.name for s in specs.node_specs(sc, "paper", "lockstep",
                                              vehicle=vehicles.resolve("attitude"))]
    assert names == ["quad_sim_node", "trajectory_node", "asmc_position_node"]
    names = [s.name for s in specs.node_specs(sc, "paper", "lockstep",
                                              vehicle=vehicles.resolve("sim"))]
    assert "adrc_attitude_node" in names


def test_a_bad_vehicle_accepts_is_one_line_and_exit_2():
    p = subprocess.run([sys.executable, "-m", "quad_sitl.cli", "run", "paper", "--vehicle",
                        "attitude", "--vehicle-accepts", "wrench"], cwd=ROOT,
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr
    assert "accepts attitude" in p.stderr and len(p.stderr.strip().splitlines()) == 1


@pytest.mark.graph
def test_it_flies_through_the_graph_without_the_adrc(tmp_path):
    """8 s of the paper scenario, the steady-state window from 4 s (the take-off is over);
    lockstep. Measured: see the printed figures."""
    sc = tmp_path / "short.yaml"
    sc.write_text("base: paper\nname: paper_short\nmetrics: {steady_start_s: 4.0}\n")
    out = tmp_path / "out.json"
    wd = tmp_path / "wd"
    p = subprocess.run([sys.executable, "-m", "quad_sitl.cli", "run", str(sc), "--vehicle",
                        "attitude", "--duration", "8", "--quiet", "--json", str(out),
                        "--workdir", str(wd)], cwd=ROOT, capture_output=True, text=True,
                       timeout=120)
    print(p.stdout[-2000:], p.stderr[-2000:])
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr
    ss = json.loads(out.read_text())["steady_state"]["max_abs_error_m"]
    print("graph, attitude vehicle: max error after 4 s (mm)",
          {a: round(v * 1e3, 2) for a, v in ss.items()})
    for a in "xyz":
        assert ss[a] <= 0.02, ss
    # the ADRC was not started: no log, no exit code
    line = next(ln for ln in p.stdout.splitlines() if "node exit codes" in ln)
    assert "adrc_attitude_node" not in line and "asmc_position_node" in line
    assert not list(wd.glob("adrc_attitude_node*"))
    assert list(wd.glob("asmc_position_node*"))
