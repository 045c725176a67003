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
    assert vehicles.INTERFACES == c.INTERFACES  # the launcher's copy (it starts without rclpy)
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


@pytest.mark.graph
@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_check_vehicle_probes_the_attitude_interface(mode):
    """check-vehicle detects the interface from the vehicle's subscriptions and probes it:
    hover, thrust step, an attitude step per axis (turns the right way, settles)."""
    from quad_sitl.testing import check_vehicle

    rep = check_vehicle("attitude", mode=mode)
    print(rep.format())
    if not rep.passed and mode == "realtime":  # realtime on a loaded machine: one retry
        rep = check_vehicle("attitude", mode=mode)
        print(rep.format())
    assert rep.passed, rep.format()
    assert rep.item("command interface").detail.startswith("attitude")
    assert rep.item("wrench_cmd type").optional
    for name in ("roll", "pitch", "yaw"):
        assert rep.item(f"attitude step {name} settles").ok
    assert rep.item("thrust step (thrust_setpoint +20 %: accelerates up)").ok


def _synthetic(sign):
    """Odometry of a vehicle that follows the attitude programme with a 0.1 s lag, turning
    ``sign`` (-1: the wrong way), and the thrust step's 0.2 g."""
    import math

    from quad_common.frames import quaternion_from_euler
    from quad_sitl import attitude_check as ac
    from quad_sitl.vehicle_check import Sample

    out, eta, h = [], [0.0, 0.0, 0.0], 0.002
    for k in range(int(4.6 / h)):
        t = k * h
        tgt = next((p[4] for p in ac.PROGRAMME if p[1] <= t < p[2]), (0.0, 0.0, 0.0))
        eta = [e + h / 0.1 * (sign * math.radians(d) - e) for e, d in zip(eta, tgt)]
        vz = 0.2 * 9.81 * (min(max(t, 0.3), 0.5) - 0.3)
        out.append(Sample(int(round(t * 1e9)), 0, "world", "base_link", (0.0, 0.0, 0.0),
                          quaternion_from_euler(*eta), (0.0, 0.0, vz), (0.0, 0.0, 0.0)))
    return out


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_attitude_items_judge_the_direction(sign):
    from quad_sitl import vehicle_check as vc

    rep = vc.Report("synthetic")
    vc.analyse(rep, _synthetic(sign), rate_hz=500.0, mass_kg=1.0, inertia=(1, 1, 1), g=9.81,
               realtime=False, mass_source="test", accepts="attitude")
    print(rep.format())
    assert rep.item("thrust step (thrust_setpoint +20 %: accelerates up)").ok
    for name, step in (("roll", 10), ("pitch", 10), ("yaw", 20)):
        assert rep.item(f"attitude step {name} (+{step} deg: turns the right way)").ok \
            == (sign > 0)
        assert rep.item(f"attitude step {name} settles").ok == (sign > 0)


@pytest.mark.graph
def test_a_wrench_vehicle_declared_attitude_level_is_refused_in_one_line():
    """The foreign vehicle takes wrench_cmd: declared attitude-level, it lacks the contract's
    attitude rows; the launcher names them in one line, exit 1, no traceback."""
    p = subprocess.run([sys.executable, "-m", "quad_sitl.cli", "run", "paper", "--vehicle",
                        str(ROOT / "test" / "foreign_vehicle.py"), "--vehicle-accepts",
                        "attitude", "--duration", "2", "--start-timeout", "4", "--quiet"],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert p.returncode == 1, (p.stdout, p.stderr)
    assert "Traceback" not in p.stderr
    (line,) = p.stderr.strip().splitlines()
    assert "attitude_setpoint (accept, required in lockstep): not subscribed" in line
    assert "attitude-level vehicle" in line


@pytest.mark.wallclock
@pytest.mark.graph
def test_it_flies_briefly_in_realtime(tmp_path):
    """6 s on the wall clock, no ADRC: it flies and stays near the reference (the bar is loose:
    a loaded shared machine, as for the foreign vehicle)."""
    out = tmp_path / "rt.json"
    p = subprocess.run([sys.executable, "-m", "quad_sitl.cli", "run", "paper", "--vehicle",
                        "attitude", "--mode", "realtime", "--duration", "6", "--quiet",
                        "--json", str(out)], cwd=ROOT, capture_output=True, text=True,
                       timeout=120)
    print(p.stdout[-2000:], p.stderr[-2000:])
    assert p.returncode == 0, p.stderr
    assert "adrc_attitude_node" not in p.stdout
    rt = json.loads(out.read_text())
    assert q.WRENCH_CMD not in rt["streams"]
    line = next(ln for ln in p.stdout.splitlines() if "tracking over" in ln)
    assert float(line.split("max |e|")[1].split("m,")[0]) < 0.1


@pytest.mark.graph
def test_the_graph_flies_the_in_process_flight_and_pauses(launch_graph):
    """The node graph with the attitude vehicle (lockstep, paused at 1.5 s and resumed) flies
    what ``sim.run(attitude_loop="vehicle")`` flies, to 1e-9 of each column's scale: the
    vehicle's protocol (wait at outer ticks only) is the in-process order."""
    import numpy as np

    from quad_sitl import sim

    g = launch_graph("paper", vehicle="attitude", duration_s=3.0,
                     node_params={"quad_sim_node": {"pause_at_s": 1.5}})
    assert "adrc_attitude_node" not in g.processes
    assert g.pause_at(1.5) == 1.5
    g.resume()
    res = g.run_to_end()
    g.assert_exit_codes()
    tr = sim.run(scenario.load("paper"), duration_s=3.0, attitude_loop="vehicle").data
    assert len(res.data["t_s"]) == len(tr["t_s"])
    for col in ("x_m", "z_m", "roll_rad", "pitch_rad", "thrust_n", "tau_x_nm", "tau_z_nm"):
        scale = max(float(np.max(np.abs(tr[col]))), 1e-3)
        err = float(np.max(np.abs(np.asarray(res.data[col]) - tr[col]))) / scale
        print(col, err)
        assert err < 1e-9, col
