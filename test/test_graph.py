"""The node graph as real processes (launch_testing style): contract, rates, frames, results."""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from quad_common.ros import interface
from quad_sitl import metrics, scenario, sim

pytestmark = pytest.mark.graph

NODES = ("quad_sim_node", "trajectory_node", "asmc_position_node", "adrc_attitude_node")


@pytest.fixture(scope="module")
def paper_graph(launch_graph_module):
    """The tuned paper scenario, 120 s, through the four processes (module scope: run once);
    the listener takes every topic, the 500 Hz ones too (the plugin's default). ``wire_types``:
    the type of each topic as the graph advertises it, taken once every publisher matched."""
    g = launch_graph_module("paper")
    wire_types = {name: tuple(types) for name, types in g.monitor.get_topic_names_and_types()}
    res = g.run_to_end()
    assert res.exit_code == 0, res.reason
    g.assert_exit_codes()
    res.wire_types = wire_types
    return res


@pytest.fixture(scope="module")
def paper_inprocess():
    sc = scenario.load("paper")
    tr = sim.run(sc)
    return metrics.compute(tr.data, [e.t_s for e in sc.events]), tr


def test_every_node_exits_cleanly(paper_graph):
    """Exit 0 and a quiet stop: the launcher's SIGINT ends each node between two callbacks
    (quad_common.ros.runtime.stop_on_signals), not with a KeyboardInterrupt raised inside one,
    which logged a FATAL "Exception in 'timers' callback" on every normal stop."""
    assert paper_graph.exit_codes == dict.fromkeys(NODES, 0)
    for node in NODES:
        log = (Path(paper_graph.workdir) / f"{node}.log").read_text()
        for bad in ("FATAL", "Traceback", "Error occurred"):
            assert bad not in log, f"{node}.log: {log[-1500:]}"


def test_every_contract_topic_appears_with_its_type(paper_graph):
    mon = paper_graph.monitor
    for name, type_str, _ in interface.TOPICS:
        if name in interface.INPUT_ONLY:  # published on demand by an operator (test_faults)
            continue
        full = interface.resolve("/quad", name)
        assert paper_graph.counts.get(full, 0) > 0, f"{full} carried nothing"
        assert paper_graph.wire_types.get(full) == (type_str,), full  # the type on the wire
        msgs = mon.decoded(full)
        pkg, _, cls = type_str.split("/")
        assert (type(msgs[0][1]).__module__.split(".")[0], type(msgs[0][1]).__name__) == \
            (pkg, cls), full


def _stamps(mon, name):
    return np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                     for _, m in mon.decoded(interface.resolve("/quad", name))])


@pytest.mark.parametrize("name,rate_hz", [
    ("odom", 500), ("wrench_cmd", 500), ("odom_outer", 100), ("reference", 100),
    ("attitude_setpoint", 100),
    ("thrust_setpoint", 100), ("inertia_estimate", 100), ("payload/inertia", 100),
    ("adrc/disturbance_estimate", 100), ("asmc/sliding_surface", 100),
])
def test_rates_are_as_configured_in_sim_time(paper_graph, name, rate_hz):
    st = np.unique(_stamps(paper_graph.monitor, name))
    steps = np.diff(st)
    assert np.all(steps == 10**9 // rate_hz), (name, np.unique(steps)[:5])
    assert st[0] == 0 and st[-1] >= 119 * 10**9


def test_odom_outer_is_odom_at_the_outer_ticks(paper_graph):
    from quad_common.ros.convert import peek_stamp_ns

    msgs = paper_graph.monitor.msgs
    odom = {peek_stamp_ns(b): bytes(b) for _, b in msgs["/quad/odom"]}
    outer = msgs["/quad/odom_outer"]
    assert len(outer) >= 12000
    for _, b in outer:
        t = peek_stamp_ns(b)
        assert t % 10**7 == 0 and odom[t] == bytes(b), t


def _allowed_cpus(pid):
    with open(f"/proc/{pid}/status") as f:
        line = next(x for x in f if x.startswith("Cpus_allowed_list:"))
    out = set()
    for part in line.split(":", 1)[1].strip().split(","):
        a, _, b = part.partition("-")
        out.update(range(int(a), int(b or a) + 1))
    return out


def _policies(pid) -> set:
    """The scheduling policies of every thread of process ``pid``."""
    out = set()
    for t in os.listdir(f"/proc/{pid}/task"):
        try:
            out.add(os.sched_getscheduler(int(t)))
        except OSError:  # the thread has ended
            pass
    return out


def test_lockstep_pins_the_critical_path_and_the_asmc_reads_odom_outer(launch_graph):
    """docs/interfaces.md "CPUs (lockstep)" and ``odom_outer``: the sim, ADRC and ASMC share one
    CPU, the trajectory node and the launcher's threads have the others (restored after); the
    ASMC subscribes to odom_outer, not odom."""
    before = os.sched_getaffinity(0)
    g = launch_graph("paper", duration_s=30.0)
    g.run_until(1.0, timeout=60)
    cpus = {name: _allowed_cpus(pid) for name, pid in g.processes.items()}
    policies = {name: _policies(pid) for name, pid in g.processes.items()}
    mine = _policies(os.getpid())
    during = os.sched_getaffinity(0)
    readers = {t: {i.node_name for i in g.monitor.get_subscriptions_info_by_topic(t)}
               for t in ("/quad/odom", "/quad/odom_outer")}
    plan = g.graph.cpus
    g.stop()
    assert "asmc_position_node" in readers["/quad/odom_outer"]
    assert "asmc_position_node" not in readers["/quad/odom"]
    assert "adrc_attitude_node" in readers["/quad/odom"]
    assert os.sched_getaffinity(0) == before
    if len(before) < 2:
        assert plan is None
        return
    crit = cpus["quad_sim_node"]
    assert len(crit) == 1 and crit == {plan.critical}
    assert cpus["adrc_attitude_node"] == cpus["asmc_position_node"] == crit
    assert cpus["trajectory_node"] == before - crit
    assert during == before - crit
    # pinned, nothing runs real-time (a busy loop at SCHED_FIFO on one CPU starves the rest):
    # every thread of the nodes and the launcher is SCHED_BATCH (graph.pin_policy), and the
    # launcher's are as they were once the graph has stopped
    assert all(pol == {os.SCHED_BATCH} for pol in policies.values()), policies
    assert mine == {os.SCHED_BATCH}, mine
    assert _policies(os.getpid()) == {os.SCHED_OTHER}


def test_messages_are_finite_and_in_the_documented_frames(paper_graph):
    mon = paper_graph.monitor
    odom = mon.decoded(interface.resolve("/quad", "odom"))
    for _, m in odom[::50]:
        assert m.header.frame_id == "world" and m.child_frame_id == "base_link"
        p, q = m.pose.pose.position, m.pose.pose.orientation
        vals = (p.x, p.y, p.z, q.w, q.x, q.y, q.z, m.twist.twist.linear.x,
                m.twist.twist.angular.z)
        assert all(math.isfinite(v) for v in vals)
        assert abs(q.w**2 + q.x**2 + q.y**2 + q.z**2 - 1.0) < 1e-9
    for _, m in mon.decoded(interface.resolve("/quad", "wrench_cmd"))[::50]:
        assert m.header.frame_id == "base_link"
        w = m.wrench
        assert all(math.isfinite(v) for v in (w.force.z, w.torque.x, w.torque.y, w.torque.z))
        assert w.force.z > 0
    for _, m in mon.decoded(interface.resolve("/quad", "reference"))[::20]:
        assert m.header.frame_id == "world" and len(m.points) == 1
    evs = [m.data for _, m in mon.decoded(interface.resolve("/quad", "payload/event"))]
    assert [e.split()[0] for e in evs] == ["t=30.000", "t=55.000", "t=80.000"]


def test_graph_meets_the_acceptance_figures(paper_graph):
    ss = paper_graph.results["steady_state"]
    for a in "xyz":
        assert ss["max_abs_error_m"][a] <= 0.01
    assert ss["max_attitude_error_deg"] <= 0.25
    assert len(paper_graph.data["t_s"]) == 12000  # every outer tick was carried


#: the graph's trace against the in-process run's, relative to each column's largest value:
#: the same core takes the same steps; what differs is the nodes' decoding of the body-frame
#: velocity in odom (a rotation there and back: at most 9e-15 relative over the 120 s paper
#: flight, measured on tau_x; 2e-16 on x, y, z). 1e-9 leaves room
#: for that rounding to grow through 120 s of closed loop, and none for a plumbing bug (a
#: dropped, late or re-ordered message is 1e-4 and more).
AGREEMENT_RTOL = 1e-9
AGREED_COLUMNS = ("x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad", "mass_est_kg",
                  "thrust_n", "tau_x_nm", "tau_y_nm", "tau_z_nm")


def _gaps(d, tr) -> dict:
    """Per column, the largest |d - tr| relative to the column's largest |tr|."""
    return {col: float(np.max(np.abs(np.asarray(d[col]) - tr[col])))
            / max(float(np.max(np.abs(tr[col]))), 1e-3) for col in AGREED_COLUMNS}


def test_the_agreement_check_fails_on_a_trace_one_tick_late(paper_inprocess):
    """What AGREEMENT_RTOL catches: the in-process trace against itself one outer tick late
    (a message used a tick late) is 1e-5 relative and more on every column that moves."""
    _, tr = paper_inprocess
    late = {col: np.concatenate([tr[col][:1], tr[col][:-1]]) for col in AGREED_COLUMNS}
    gaps = _gaps(late, tr)
    assert min(gaps.values()) > 1e3 * AGREEMENT_RTOL, gaps


def test_graph_agrees_with_the_in_process_run(paper_graph, paper_inprocess):
    """Same core, same steps: the trace agrees to AGREEMENT_RTOL of each column's scale."""
    r_in, tr = paper_inprocess
    d = paper_graph.data
    assert len(d["t_s"]) == len(tr["t_s"])
    gaps = _gaps(d, tr)
    print("graph vs in-process, max relative gap:", {k: f"{v:.1e}" for k, v in gaps.items()})
    assert all(v <= AGREEMENT_RTOL for v in gaps.values()), gaps
    g, i = paper_graph.results["steady_state"], r_in["steady_state"]
    for a in "xyz":
        assert g["max_abs_error_m"][a] == pytest.approx(i["max_abs_error_m"][a], rel=1e-6)


def test_two_lockstep_runs_give_identical_metrics(launch_graph, capfd):
    """...and the listener's fast path (results from ground_truth/odom and wrench_applied, no
    500 Hz subscription: the default of ``quad-sitl run``) gives the same as the full one."""
    a = launch_graph("paper", duration_s=35.0).run_to_end()
    b = launch_graph("paper", duration_s=35.0, listen_all=None).run_to_end()
    assert "did not receive every topic's last tick" not in capfd.readouterr().err
    assert "/quad/odom" in a.counts and "/quad/odom" not in b.counts
    assert "/quad/asmc/sliding_surface" not in b.counts and np.all(np.isnan(b.data["s_x"]))
    assert np.all(np.isfinite(a.data["s_x"]))
    assert a.exit_code == b.exit_code == 0
    # a lockstep listener receives every tick (CI once: 256 of 1500 rows of b left out)
    assert (a.missing_ticks, a.lacking, b.missing_ticks, b.lacking) == (0, {}, 0, {})
    same = {**b.results, "real_time_factor": a.results["real_time_factor"]}
    assert json.dumps(a.results, sort_keys=True) == json.dumps(same, sort_keys=True)  # NaN-safe
    for col in ("x_m", "y_m", "z_m", "roll_rad", "thrust_n", "mass_est_kg", "tau_x_nm"):
        np.testing.assert_array_equal(a.data[col], b.data[col])


def test_killing_a_node_stops_the_rest_and_the_launcher_exits_non_zero(launch_graph):
    """... and what the killed node left in /dev/shm (its participant's segment, the ports it
    listened on) is gone once the graph has stopped, though the launcher's listener mapped it
    (quad_sitl.launch.shm; before, the segment and its ports stayed after every such run)."""
    from quad_sitl.launch import shm

    g = launch_graph("paper", duration_s=60.0)
    g.run_until(2.0, timeout=60)
    pid = g.processes["asmc_position_node"]
    mine = {f for f in shm.mapped([pid]) if f.startswith("fastrtps_")}
    os.kill(pid, signal.SIGKILL)
    res = g.run_to_end()
    # its segment and its locked ports are gone; a port file without a lock may be made again
    # after the cleanup by a live writer, of this graph or of another (port numbers from 7000
    # up are taken in turn by every domain's participants): not the killed node's leftover
    _, left = shm.split_orphan_ports(sorted(mine & set(shm.unused())))
    assert mine and not left, left
    assert res.exit_code == 1
    assert "asmc_position_node" in res.reason and "code -9" in res.reason
    assert g.exit_codes["asmc_position_node"] == -9
    g.assert_exit_codes(allowed=(0,), processes=[n for n in NODES if n != "asmc_position_node"])


def test_bad_parameter_file_gives_the_documented_error(tmp_path, ros_domain):
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    gamma2: -1.0\n")
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    r = subprocess.run([sys.executable, "-m", "quad_control.nodes.asmc_position_node",
                        "--ros-args", "--params-file", str(bad)], capture_output=True,
                       text=True, timeout=60, env=env)
    assert r.returncode == 2
    assert ("asmc_position_node: error: parameter gamma2: -1.0 is out of range "
            "[0.0, 1000.0] kg s/m^2") in r.stderr
    bad.write_text("/**:\n  ros__parameters:\n    omega_o_rad_s: [60.0, 60.0]\n")
    r = subprocess.run([sys.executable, "-m", "quad_control.nodes.adrc_attitude_node",
                        "--ros-args", "--params-file", str(bad)], capture_output=True,
                       text=True, timeout=60, env=env)
    assert r.returncode == 2 and "omega_o_rad_s" in r.stderr and "list of 3" in r.stderr


def test_the_sim_waits_for_its_writers_to_match_and_not_for_ever(launch_graph, ros_domain):
    """The lockstep sim starts once each of its writers has matched every reader discovered on
    its topic (a recorder lost the first ticks of /tf when the /tf writer matched it late), and
    a reader that can never match (here /tf asked transient local of a volatile writer) holds
    the start back by 5 s at most: the flight still runs, every tick of it."""
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from tf2_msgs.msg import TFMessage

    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    try:
        node = rclpy.create_node("incompatible_tf_reader", context=ctx)
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(TFMessage, "/tf", lambda _m: None, qos)
        t0 = time.monotonic()
        g = launch_graph("paper", duration_s=1.0, domain_id=ros_domain,
                         topics={"/tf": "tf2_msgs/msg/TFMessage"})
        res = g.run_to_end()
        took = time.monotonic() - t0
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    assert res.exit_code == 0 and res.sim_s == pytest.approx(1.0)
    assert res.counts["/tf"] == 101  # every outer tick 0 .. 1 s, to the listener that matched
    log = (Path(g.workdir) / "quad_sim_node.log").read_text()
    assert "not every reader is matched (/tf 1 of 2; a reader of incompatible QoS never is): " \
        "starting anyway" in log, log[-2000:]
    assert "graph is up: lockstep starts" in log
    assert 5.5 <= took < 60.0, took  # start_delay_s 0.5 + the 5 s bound, then a 1 s flight
