"""Fault injection on the running graph: bad messages on every subscribed topic, runtime payload
commands, a silent setpoint stream (failsafe and recovery), a hung node, a SIGKILLed node, and
SIGTERM to the launcher.

One module-scope graph carries the message and payload checks (CI time), each of which passes
alone and in any order; a test that stalls a node (the failsafe tests, the hung node) has a graph
of its own (the plugin's fixtures). Wall-clock latencies are printed and bounded only generously;
the assertions are on what happened.
"""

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
from quad_sitl.launch import shm
from quad_sitl.testing import child_pids as _children
from quad_sitl.testing import private_domain_id

# wallclock, the whole file: the failsafes act on wall time (a setpoint silent for 1 s), and a
# graph beside another (pytest -n 2) once stalled after the broken buffers below (cause not
# found; alone, and beside a CPU hog, the same order passes): these run alone (make test)
pytestmark = [pytest.mark.graph, pytest.mark.wallclock]

REPO = Path(__file__).resolve().parents[1]
NS = "/quad"
#: quicker failsafe for the tests: 1 s (wall) lockstep wait, 0.5 s hold
FAST_FAILSAFE = {"failsafe.lockstep_wait_s": 1.0, "failsafe.hold_s": 0.5}


def diag(g, node):
    """The latest /diagnostics report of ``node``: (level, message, {key: value})."""
    for _, arr in reversed(g.monitor.decoded("/diagnostics")):
        for st in arr.status:
            if st.name == f"{NS}/{node}":
                return st.level, st.message, {kv.key: kv.value for kv in st.values}
    return None


def wait_diag(g, node, pred, timeout_s=60.0):
    """Wait until the latest report of ``node`` satisfies ``pred(values)``; return it."""
    got = []

    def ok():
        d = diag(g, node)
        if d is not None and pred(d[2]):
            got.append(d)
            return True
        return False

    assert g.wait_until(ok, timeout_s), f"{node}: last report {diag(g, node)}"
    return got[-1]


class Injector:
    """A publisher node in the test process, in the graph's domain."""

    def __init__(self, domain_id):
        import rclpy
        from rclpy.node import Node

        self.rclpy = rclpy
        self.ctx = rclpy.context.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.node = Node("fault_injector", namespace=NS, context=self.ctx)
        self.pubs = {}

    #: subscribers of each topic in the graph + listener (a reliable volatile message reaches
    #: only the readers matched when it is sent)
    #: odom: ADRC, listener (the ASMC reads odom_outer); payload/command: sim, listener
    READERS = {"odom": 2, "/clock": 5, "payload/command": 2}

    def pub(self, topic, cls, qos):
        if topic not in self.pubs:
            self.pubs[topic] = self.node.create_publisher(cls, topic, qos)
            n = self.READERS.get(topic, 2)
            deadline = time.monotonic() + 30
            while self.pubs[topic].get_subscription_count() < n:
                assert time.monotonic() < deadline, f"{topic}: fewer than {n} subscribers"
                time.sleep(0.05)
            time.sleep(0.3)  # let the match settle on both sides
        return self.pubs[topic]

    def close(self):
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.ctx)


def recent(g, name, n=3000):
    """The last ``n`` messages of a topic (relative name), decoded: [(recv_ns, msg)]."""
    from rclpy.serialization import deserialize_message

    from quad_sitl.bag.reader import get_message_class

    full = g.topic(name)
    cls = get_message_class(g.monitor.types[full])
    out = []
    for t, b in list(g.monitor.msgs.get(full, []))[-n:]:
        try:
            out.append((t, deserialize_message(b, cls)))
        except Exception:  # noqa: BLE001 - a broken buffer a test published (the listener
            continue       # keeps what it heard)
    return out


PARAMS = {"adrc_attitude_node": FAST_FAILSAFE, "asmc_position_node": FAST_FAILSAFE}
HANG_TIMEOUT_S = 4.0


@pytest.fixture(scope="module")
def no_events(tmp_path_factory):
    """The paper scenario without its payload events (the tests make their own)."""
    from quad_sitl import scenario

    sc = tmp_path_factory.mktemp("faults") / "paper_no_events.yaml"
    sc.write_text(f"base: {scenario.resolve('paper')}\npayload: {{initial_kg: 3.0, events: []}}\n")
    return str(sc)


def _with_injector(g):
    g.injector = Injector(g.domain_id)
    g.injected_stamps = set()  # stamps of the bad messages sent (not the graph's own)
    return g


@pytest.fixture(scope="module")
def graph(launch_graph_module, no_events):
    """``no_events``, long enough never to end on its own, shared by the tests that send the
    graph bad messages and payload commands: each of them passes alone and in any order (none
    ends the graph or stalls a node; each compares with what it saw before it acted)."""
    g = _with_injector(launch_graph_module(no_events, duration_s=1000.0, node_params=PARAMS,
                                           hang_timeout_s=HANG_TIMEOUT_S))
    g.run_until(1.0)
    try:
        yield g
    finally:
        g.injector.close()


@pytest.fixture
def stalled_graph(launch_graph, no_events):
    """A graph of its own for a test that stalls a node (SIGSTOP). After the SIGCONT, DDS
    repairs the stalled reader's streams with the backlog it missed (reliable and deep in
    lockstep), and for seconds the node rejects what is stale by then: in a shared graph that
    showed in the next test's counts, and once a resumed ASMC did not recover within 180 s."""
    g = launch_graph(no_events, duration_s=1000.0, node_params=PARAMS,
                     hang_timeout_s=HANG_TIMEOUT_S)
    g.run_until(1.0)
    g.injected_stamps = set()
    try:
        yield g
    finally:
        for name in ("asmc_position_node", "adrc_attitude_node", "trajectory_node"):
            try:
                os.kill(g.graph.by_name(name).pid, signal.SIGCONT)
            except ProcessLookupError:
                pass


def _stamp(msg, t_ns):
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(t_ns), 10**9)
    return msg


def _bad_messages(t_ns):
    """(topic, message, node that rejects it) for each rule, stamps near sim time ``t_ns``."""
    from geometry_msgs.msg import QuaternionStamped, Transform, Twist, Vector3Stamped, WrenchStamped
    from nav_msgs.msg import Odometry
    from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

    def odom(**kw):
        m = _stamp(Odometry(), kw.get("t", t_ns))
        m.header.frame_id, m.child_frame_id = kw.get("frame", "world"), "base_link"
        m.pose.pose.position.x, m.pose.pose.position.z = kw.get("x", 0.0), 1.0
        m.pose.pose.orientation.w = kw.get("qw", 1.0)
        m.twist.twist.angular.x = kw.get("p", 0.0)
        return m

    def ref(**kw):
        m = _stamp(MultiDOFJointTrajectory(), kw.get("t", t_ns))
        m.header.frame_id = kw.get("frame", "world")
        tr = Transform()
        tr.translation.x, tr.rotation.w = kw.get("x", 0.0), 1.0
        m.points = [MultiDOFJointTrajectoryPoint(transforms=[tr], velocities=[Twist()],
                                                 accelerations=[Twist()])]
        return m

    def att(frame="world", w=1.0, t=t_ns):
        m = _stamp(QuaternionStamped(), t)
        m.header.frame_id, m.quaternion.w = frame, w
        return m

    def thr(z, frame="base_link", t=t_ns):
        m = _stamp(Vector3Stamped(), t)
        m.header.frame_id, m.vector.z = frame, z
        return m

    def wr(fz=10.0, tx=0.0, frame="base_link", t=t_ns):
        m = _stamp(WrenchStamped(), t)
        m.header.frame_id, m.wrench.force.z, m.wrench.torque.x = frame, fz, tx
        return m

    nan, inf = math.nan, math.inf
    return [
        ("odom", odom(x=nan)), ("odom", odom(x=inf)), ("odom", odom(x=1500.0)),
        ("odom", odom(p=60.0)), ("odom", odom(qw=0.5)), ("odom", odom(frame="map")),
        ("odom", odom(t=0)),  # stamp going backwards, content valid
        ("reference", ref(x=nan)), ("reference", ref(x=2000.0)), ("reference", ref(frame="map")),
        ("reference", ref(t=0)),
        ("attitude_setpoint", att(w=nan)), ("attitude_setpoint", att(w=2.0)),
        ("attitude_setpoint", att(frame="map")), ("attitude_setpoint", att(t=0)),
        ("thrust_setpoint", thr(nan)), ("thrust_setpoint", thr(-5.0)),
        ("thrust_setpoint", thr(1e9)), ("thrust_setpoint", thr(10.0, frame="world")),
        ("thrust_setpoint", thr(10.0, t=0)),
        ("wrench_cmd", wr(fz=nan)), ("wrench_cmd", wr(tx=inf)), ("wrench_cmd", wr(tx=1e6)),
        ("wrench_cmd", wr(frame="world")), ("wrench_cmd", wr(t=0)),
    ]


#: topic -> {node: rejections expected from one round of _bad_messages}
EXPECTED = {"odom": {"asmc_position_node": 7, "adrc_attitude_node": 7},
            "reference": {"asmc_position_node": 4},
            "attitude_setpoint": {"adrc_attitude_node": 4},
            "thrust_setpoint": {"adrc_attitude_node": 5},
            "wrench_cmd": {"quad_sim_node": 5}}


def _finite_commands(g, since_ns=0):
    """Every wrench_cmd and setpoint the graph published after ``since_ns`` (receive time) is
    finite (the injector's own messages, known by their stamps, left out)."""
    skip = getattr(g, "injected_stamps", set())
    for name, get in (("wrench_cmd", lambda m: (m.wrench.force.z, m.wrench.torque.x,
                                                 m.wrench.torque.y, m.wrench.torque.z)),
                      ("thrust_setpoint", lambda m: (m.vector.z,)),
                      ("attitude_setpoint", lambda m: (m.quaternion.w, m.quaternion.x))):
        vals = [get(m) for t, m in recent(g, name, 20000) if t >= since_ns
                and m.header.stamp.sec * 10**9 + m.header.stamp.nanosec not in skip]
        assert vals and np.all(np.isfinite(vals)), name


def test_bad_messages_on_every_topic_are_rejected_counted_and_reported(graph):
    g, inj = graph, graph.injector
    from geometry_msgs.msg import QuaternionStamped, Vector3Stamped, WrenchStamped
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    types = {"odom": Odometry, "reference": MultiDOFJointTrajectory,
             "attitude_setpoint": QuaternionStamped, "thrust_setpoint": Vector3Stamped,
             "wrench_cmd": WrenchStamped}
    # stamps: an outer tick 100 s ahead (the ASMC only reads odometry of outer ticks; the
    # flight ends before it), or 0 for "going backwards"
    t0 = time.time_ns()
    # another test of the module may have had rejections of its own (the broken buffers of
    # test_short_and_garbage_cdr_on_every_subscribed_topic): count from here
    nodes = ("quad_sim_node", "trajectory_node", "asmc_position_node", "adrc_attitude_node")
    before = {n: (diag(g, n) or (0, "", {}))[2] for n in nodes}
    t_bad = (g.monitor.clock_ns // 10**7) * 10**7 + 100 * 10**9
    g.injected_stamps |= {0, t_bad}
    for topic, msg in _bad_messages(t_bad):
        inj.pub(topic, types[topic], interface.CONTROL_QOS).publish(msg)
        if topic == "odom":  # the ASMC reads odom_outer in lockstep (the launcher's remap)
            inj.pub("odom_outer", Odometry, interface.CONTROL_QOS).publish(msg)
    nan_mass = inj.pub("mass_estimate", Float64, interface.TELEMETRY_QOS)
    nan_mass.publish(Float64(data=math.nan))
    nan_mass.publish(Float64(data=-1.0))
    clock = inj.pub("/clock", Clock, interface.CLOCK_QOS)
    clock.publish(Clock())  # t = 0: /clock going backwards
    expected = {}
    for topic, by_node in EXPECTED.items():
        for node, n in by_node.items():
            expected.setdefault(node, {})[f"rejected/{topic}"] = n
    expected["adrc_attitude_node"]["rejected/mass_estimate"] = 2
    expected["trajectory_node"] = {"rejected//clock": 1}
    for node, keys in expected.items():
        b = before[node]
        _, _, v = wait_diag(g, node, lambda v, keys=keys, b=b: all(
            int(v.get(k, 0)) - int(b.get(k, 0)) >= n for k, n in keys.items()))
        for k, n in keys.items():
            assert int(v[k]) - int(b.get(k, 0)) == n, (node, k, v, b.get(k))
        assert v["failsafe"] == "nominal" if "failsafe" in v else True
        print(node, {k: v[k] for k in v if k.startswith("rejected") or k == "last_rejection"})
    assert not g.graph.dead()
    t_clock = g.monitor.clock_ns
    assert g.wait_until(lambda: g.monitor.clock_ns >= t_clock + 5 * 10**8, 60)
    _finite_commands(g, t0)
    for node in expected:  # one throttled line per second, naming the topic and the rule
        log = (Path(g.graph.workdir) / f"{node}.log").read_text()
        assert " rejected: " in log, node


def test_runtime_payload_commands_refused_or_applied(graph):
    """Three commands: above the MTOW, more than carried, fine. Counted from before (another
    test of the module may have sent the vehicle broken ones)."""
    from std_msgs.msg import Float64

    g = graph
    b = (diag(g, "quad_sim_node") or (0, "", {}))[2]
    refused0, accepted0 = (int(b.get("payload_commands_refused", 0)),
                           int(b.get("payload_commands_accepted", 0)))
    mass0 = float(b.get("mass_kg", 3.875))
    n_events = len(g.monitor.decoded(g.topic("payload/event")))
    pub = g.injector.pub("payload/command", Float64, interface.CONTROL_QOS)
    for delta in (10.0, -5.0, 0.5):  # above MTOW, more than carried, fine
        pub.publish(Float64(data=delta))
    _, msg, v = wait_diag(g, "quad_sim_node", lambda v: int(v["payload_commands_accepted"])
                          >= accepted0 + 1 and int(v["payload_commands_refused"]) >= refused0 + 2)
    assert (int(v["payload_commands_refused"]) - refused0,
            int(v["payload_commands_accepted"]) - accepted0) == (2, 1)
    assert float(v["mass_kg"]) == pytest.approx(mass0 + 0.5)
    assert "releases 5 kg but only 3 kg is carried" in v["last_payload_refusal"]
    log = (Path(g.graph.workdir) / "quad_sim_node.log").read_text()
    assert "+10 kg refused: total mass would be 13.875 kg, above the maximum take-off mass 5 kg" \
        in log
    evs = [m.data for _, m in g.monitor.decoded(g.topic("payload/event"))][n_events:]
    assert len(evs) == 1 and f"pick-up 0.5 kg: total {mass0 + 0.5:g} kg (payload/command)" \
        in evs[0], evs
    # the commands are part of the contract (interface.TOPICS): the listener (a recorder)
    # has them too, refused ones included
    assert [m.data for _, m in g.monitor.decoded(g.topic("payload/command"))][-3:] \
        == [10.0, -5.0, 0.5]
    assert not g.graph.dead()


def test_silent_setpoints_engage_the_failsafe_and_fresh_ones_recover(stalled_graph):
    """SIGSTOP the ASMC: after the lockstep wait the ADRC flies the failsafe (level, hover
    thrust from m_hat, then descend), reports it, commands stay finite; SIGCONT: it recovers
    once the setpoints are fresh again."""
    g = stalled_graph
    asmc = g.graph.by_name("asmc_position_node")
    _, _, before = wait_diag(g, "adrc_attitude_node", lambda v: float(v["mass_estimate_kg"]) > 0
                             and v["failsafe"] == "nominal")
    n_before = int(before["failsafe_engaged_count"])
    assert n_before == 0, before  # a graph of its own: no failsafe before the stall
    t_stop = time.monotonic()
    os.kill(asmc.pid, signal.SIGSTOP)
    try:
        _check_adrc_failsafe(g, t_stop, n_before)
    finally:
        os.kill(asmc.pid, signal.SIGCONT)
    t_cont = time.monotonic()
    # recovery needs the resumed ASMC's setpoints to be current again, i.e. DDS to deliver the
    # backlog of odometry it missed: seconds here, once about a minute on the loaded machine
    try:
        _, msg, v = wait_diag(g, "adrc_attitude_node", lambda v: v["failsafe"] == "nominal",
                              timeout_s=180.0)
    except AssertionError as exc:  # say what the resumed ASMC was doing (CI saw it once)
        os.kill(asmc.pid, signal.SIGUSR1)  # its Python stacks, into its log (runtime.run)
        time.sleep(1.0)
        log = (Path(g.graph.workdir) / "asmc_position_node.log").read_text()
        raise AssertionError(f"{exc}\nasmc_position_node: alive "
                             f"{asmc.popen.poll() is None}, last report "
                             f"{diag(g, 'asmc_position_node')}, log tail:\n"
                             f"{log[-4000:]}") from None
    print(f"ADRC back to nominal {time.monotonic() - t_cont:.1f} s (wall) after SIGCONT")
    assert msg == "tracking" and int(v["failsafe_engaged_count"]) == n_before + 1
    assert not g.graph.dead()


def _check_adrc_failsafe(g, t_stop, n_before):
    _, msg, v = wait_diag(g, "adrc_attitude_node", lambda v: v["failsafe"] == "descend")
    print(f"failsafe engaged and reported {time.monotonic() - t_stop:.2f} s (wall) after SIGSTOP")
    assert msg.startswith("failsafe descend: setpoints silent")
    assert int(v["failsafe_engaged_count"]) == n_before + 1
    m_hat = float(v["mass_estimate_kg"])
    t_now = g.monitor.clock_ns
    assert g.wait_until(lambda: g.monitor.clock_ns >= t_now + 10**9, 60)
    # what the vehicle got: level attitude setpoint, hover thrust from m_hat, then descending
    skip = g.injected_stamps
    wr = [(t, m.wrench.force.z) for t, m in (
        (m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, m)
        for _, m in recent(g, "wrench_cmd")) if t not in skip]
    fs_engaged = float(v["failsafe_for_s"])
    assert all(math.isfinite(f) for _, f in wr)
    odom = recent(g, "odom")
    vz = [(t, m.pose.pose.position.z, m.pose.pose.orientation) for t, m in (
        (m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, m) for _, m in odom)
        if t not in skip]
    # the listener's subscriptions may lag one another: compare up to what both hold
    last_t = min(vz[-1][0], wr[-1][0])
    _, z_end, q_end = [x for x in vz if x[0] <= last_t][-1]
    z_then = [z for t, z, _ in vz if t <= last_t - 5 * 10**8][-1]
    assert z_end < z_then, "descending"
    tilt = math.degrees(2 * math.asin(min(1.0, math.hypot(q_end.x, q_end.y))))
    assert tilt < 5.0, f"level: tilt {tilt:.2f} deg"
    hover = [f for t, f in wr if t >= last_t - 10**8]
    assert hover, (last_t, wr[-5:], [x[0] for x in vz[-5:]])
    assert min(hover) > 0.4 * m_hat * 9.81 and max(hover) < 1.6 * m_hat * 9.81
    print(f"failsafe for {fs_engaged:.2f} s sim; m_hat {m_hat:.3f} kg; z {z_then:.3f} -> "
          f"{z_end:.3f} m; thrust {min(hover):.2f}..{max(hover):.2f} N; tilt {tilt:.2f} deg")
    _finite_commands(g)


def test_silent_reference_engages_the_asmc_failsafe_and_it_recovers(stalled_graph):
    """SIGSTOP the trajectory node: once the references it sent ahead are used up and the
    lockstep wait is over, the ASMC sends the failsafe setpoints (level, hover thrust from its
    m_hat), reports it; SIGCONT: fresh references bring it back."""
    g = stalled_graph
    _, _, v0 = wait_diag(g, "asmc_position_node", lambda v: v["failsafe"] == "nominal")
    before = int(v0["failsafe_engaged_count"])
    assert before == 0, v0  # a graph of its own: no failsafe before the stall
    traj = g.graph.by_name("trajectory_node")
    os.kill(traj.pid, signal.SIGSTOP)
    try:
        _check_asmc_failsafe(g)
    finally:
        os.kill(traj.pid, signal.SIGCONT)
    _, msg, v = wait_diag(g, "asmc_position_node", lambda v: v["failsafe"] == "nominal",
                          timeout_s=180.0)
    assert msg == "tracking" and int(v["failsafe_engaged_count"]) >= before + 1, v
    _finite_commands(g)
    assert not g.graph.dead()


def _check_asmc_failsafe(g):
    # Judged once the failsafe has been on for 1 s of sim time (the pacer runs sim time at wall
    # speed then). Seen twice in CI: setpoints nominal again for a few ticks right after the
    # first report, then the failsafe again (references stamped after the missing one reached
    # the ASMC after its 3 s wait: fresh inputs recover it, as they should; why they came late
    # with the trajectory node stopped is not known). The window then starts two /clock periods
    # (20 Hz of sim time) after the clock read, later than the engagement in any case.
    _, msg, v = wait_diag(g, "asmc_position_node", lambda v: v["failsafe"] != "nominal"
                          and float(v["failsafe_for_s"]) >= 1.0)
    assert msg.startswith("failsafe ") and "reference silent: none stamped" in msg
    m_hat = float(v["mass_estimate_kg"])
    t_now = g.monitor.clock_ns + 10**8
    skip = g.injected_stamps

    def after(name):  # the messages stamped in [t_now, t_now + 0.2 s]
        return [m for _, m in recent(g, name, 5000) if t_now <= m.header.stamp.sec * 10**9
                + m.header.stamp.nanosec <= t_now + 2 * 10**8
                and m.header.stamp.sec * 10**9 + m.header.stamp.nanosec not in skip]

    assert g.wait_until(lambda: len(after("thrust_setpoint")) >= 20
                        and len(after("attitude_setpoint")) >= 20, 60)
    thr = [(0, m.vector.z) for m in after("thrust_setpoint")]
    msgs = after("attitude_setpoint")
    att = [m.quaternion for m in msgs]
    tilted = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m, q in zip(msgs, att)
              if not (abs(q.x) < 1e-12 and abs(q.y) < 1e-12)]
    assert not tilted, f"not level at t = {tilted[:5]} s (window from {t_now * 1e-9:.3f} s)"
    tol = 1e-5 * m_hat * 9.81  # m_hat comes from /diagnostics with 6 significant digits
    assert all(0.5 * m_hat * 9.81 - tol <= f <= 1.5 * m_hat * 9.81 + tol for _, f in thr), thr
    print(f"ASMC failsafe: m_hat {m_hat:.3f} kg, thrust setpoints "
          f"{min(f for _, f in thr):.2f}..{max(f for _, f in thr):.2f} N")


def test_a_hung_node_is_named_and_the_launcher_exits_non_zero(launch_graph, no_events):
    """SIGSTOP the ADRC (the lockstep stalls, it stops reporting); the launcher's watch names
    it, kills it and stops the rest. (Its own graph: it ends the graph.)"""
    g = launch_graph(no_events, duration_s=1000.0, node_params=PARAMS,
                     hang_timeout_s=HANG_TIMEOUT_S)
    g.run_until(1.0)
    victim = g.graph.by_name("adrc_attitude_node")
    t0 = time.monotonic()
    os.kill(victim.pid, signal.SIGSTOP)
    res = g.run_to_end()
    print(f"hang detected {res.fault_wall - t0:.2f} s after SIGSTOP "
          f"(hang_timeout_s {HANG_TIMEOUT_S:g})")
    assert res.exit_code == 1
    assert f"node adrc_attitude_node (pid {victim.pid}) is not responding (hung)" in res.reason
    assert "process stopped" in res.reason
    assert res.exit_codes["adrc_attitude_node"] == -9
    assert all(c is not None for c in res.exit_codes.values())
    assert res.fault_wall - t0 < 30.0


# -- the launcher --------------------------------------------------------------------------------
def test_sigkilled_node_stops_the_graph_and_the_bag_keeps_everything_before(tmp_path):
    from quad_sitl.bagtools import BagSource
    from quad_sitl.launch import run as run_mod

    bag = tmp_path / "killed-node"
    runner = run_mod.Runner("paper", run_mod.RunOptions(duration_s=60.0,
                                                        domain_id=private_domain_id()))
    rec = run_mod._make_recorder(runner, record=str(bag))
    res = None
    try:
        with runner:
            assert runner.wait_until(lambda: runner.monitor.clock_ns >= 2 * 10**9, 120)
            victim = runner.graph.by_name("trajectory_node")
            segments = {s for s in shm.mapped([victim.pid])  # its Fast DDS participant's
                        if s.startswith("fastrtps_") and not s.startswith("fastrtps_port")}
            t_kill = time.monotonic()
            os.kill(victim.pid, signal.SIGKILL)
            res = runner._watch()
    finally:
        stats = run_mod._close_recorder(rec, runner, res)
    # the killed node could not remove its own shared memory: another participant (Fast DDS)
    # or the launcher (quad_sitl/launch/shm.py) did; the others it mapped are live processes'
    assert segments and not set(segments) & set(shm.unused()), segments
    latency = res.fault_wall - t_kill
    print(f"SIGKILL noticed after {latency * 1e3:.0f} ms (wall)")
    assert latency < 1.0  # docs/interfaces.md: the launcher watches every node every 20 ms
    assert res.exit_code == 1 and f"node trajectory_node (pid {victim.pid}) exited with code -9" \
        in res.reason
    assert res.exit_codes["trajectory_node"] == -9
    assert all(c is not None for c in res.exit_codes.values())
    from quad_sitl.bag.reader import BagReader

    assert not BagReader(bag).truncated
    src = BagSource(bag)
    for topic in ("/quad/odom", "/quad/wrench_cmd"):
        st = src.stamps(topic)
        uniq = np.unique(st)
        assert uniq[0] == 0 and np.all(np.diff(uniq) == 2_000_000), topic  # no tick lost
        # the kill follows /clock 2 s; the odometry of that tick may still be in flight when
        # the graph is stopped (seen once in a random-order run: 1.998 s): one tick short
        assert uniq[-1] >= 2 * 10**9 - 2_000_000, (topic, uniq[-1])
    # every message the listener received up to the end is in the bag
    for topic, n in stats.counts.items():
        assert n + stats.dropped.get(topic, 0) == res.counts.get(topic, 0), topic
    assert not stats.dropped


def test_sigterm_to_the_launcher_stops_everything_with_exit_0(tmp_path):
    bag = tmp_path / "terminated"
    env = dict(os.environ, ROS_DOMAIN_ID=str(private_domain_id()),
               PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    p = subprocess.Popen([sys.executable, "-m", "quad_sitl", "run", "paper", "--duration",
                          "60", "--record", str(bag), "--no-report", "--quiet",
                          "--domain-id", env["ROS_DOMAIN_ID"]], cwd=REPO, env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        # flying: the recorder has written messages (its metadata.yaml comes at the start,
        # before the graph is up; a stop then: test_launcher_stops_at_start_up)
        while sum(f.stat().st_size for f in bag.glob("*.mcap")) < 200_000:
            assert p.poll() is None and time.monotonic() < deadline, p.communicate()
            time.sleep(0.05)
        kids = []
        while len(kids) < 4 and time.monotonic() < deadline:
            time.sleep(0.5)
            kids = _children(p.pid)
        t0 = time.monotonic()
        p.send_signal(signal.SIGTERM)
        ended = {}  # node pid -> seconds after the SIGTERM at which it had ended
        while p.poll() is None and time.monotonic() - t0 < 60:
            for k in kids:
                if k not in ended and (not Path(f"/proc/{k}").exists() or _state(k) == "Z"):
                    ended[k] = time.monotonic() - t0
            time.sleep(0.01)
        out, err = p.communicate(timeout=60)
        took = time.monotonic() - t0
        gone = max(ended.get(k, took) for k in kids)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(30)
    each = ", ".join(f"{k}: {t:.2f} s" for k, t in ended.items())
    print(f"SIGTERM: nodes gone {gone:.2f} s later ({each}), the launcher exited {took:.2f} s "
          "later")
    assert p.returncode == 0, out + err
    assert "bag finalised" in out
    # docs/interfaces.md ("SIGINT or SIGTERM to the launcher"): every node is gone within 2 s
    # (each leaves its spin loop between two callbacks, quad_common.ros.runtime). The launcher
    # then finalises the bag (the writer's backlog: seconds on a loaded machine) and exits.
    assert gone < 2.0, f"the nodes took {gone:.2f} s to end after the launcher's SIGTERM"
    assert took < 10.0
    assert len(kids) == 4 and not [k for k in kids if Path(f"/proc/{k}").exists()
                                   and _state(k) != "Z"]
    from quad_sitl.bag.reader import BagReader

    reader = BagReader(bag)
    assert not reader.truncated
    assert reader.metadata["custom_data"]["quad_sitl.end"] == "stopped by SIGTERM"


def _state(pid):
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return ""


def _garbage(cls) -> list:
    """Buffers no reader may crash on: the CDR header alone, the header and three bytes, the
    first half of a valid message, and the header then 0xff up to a valid message's length
    (every length field huge; Fast DDS refuses to send a buffer longer than a bounded type's
    maximum, or one without a valid encapsulation header, so no reader can get those)."""
    from rclpy.serialization import serialize_message

    valid = serialize_message(cls())
    return [b"\x00\x01\x00\x00", b"\x00\x01\x00\x00\x01\x02\x03", valid[:len(valid) // 2],
            b"\x00\x01\x00\x00" + b"\xff" * max(4, len(valid) - 4)]


def test_short_and_garbage_cdr_on_every_subscribed_topic(graph):
    """Every topic a node of the graph reads, ours or rclpy's own (/clock of the time source,
    parameter_events), gets four broken buffers: no process dies, time goes on, and each node
    counts a rejection for every broken buffer on a topic it reads itself."""
    from quad_sitl.bag.reader import get_message_class

    g, inj = graph, graph.injector
    nodes = {p.spec.name for p in g.graph.procs}
    topics = {}
    for name, types in g.monitor.get_topic_names_and_types():
        readers = [i.node_name for i in g.monitor.get_subscriptions_info_by_topic(name)]
        if set(readers) & nodes:
            topics[name] = (get_message_class(types[0]), len(readers))
    assert {"/quad/odom", "/quad/odom_outer", "/quad/reference", "/quad/wrench_cmd",
            "/quad/attitude_setpoint", "/quad/thrust_setpoint", "/clock"} <= set(topics)
    # every node's first report (the graph may just have come up: reports come once a second)
    before = {n: wait_diag(g, n, lambda v: True)[2] for n in nodes}
    t0, t_clock = time.time_ns(), g.monitor.clock_ns
    sent = 0
    for name, (cls, n_readers) in sorted(topics.items()):
        writers = g.monitor.get_publishers_info_by_topic(name)  # their QoS matches the readers
        from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

        w = writers[0].qos_profile if writers else interface.CONTROL_QOS
        qos = interface.qos(10, reliable=w.reliability == ReliabilityPolicy.RELIABLE,
                            transient_local=w.durability == DurabilityPolicy.TRANSIENT_LOCAL)
        pub = inj.node.create_publisher(cls, name, qos)
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() < n_readers:
            assert time.monotonic() < deadline, (
                f"{name}: {pub.get_subscription_count()} of {n_readers} readers matched: " + str(
                    [(i.node_name, i.qos_profile) for i in
                     g.monitor.get_subscriptions_info_by_topic(name)]) + "".join(
                    (Path(g.graph.workdir) / f"{p.spec.name}.log").read_text()[-1500:]
                    for p in g.graph.procs))
            time.sleep(0.05)
        time.sleep(0.3)
        for buf in _garbage(cls):
            pub.publish(buf)
            sent += 1
        dead = g.graph.dead()
        assert not dead, f"after the broken buffers on {name}: {dead}, " + "; ".join(
            f"{p.spec.name}: {(Path(g.graph.workdir) / f'{p.spec.name}.log').read_text()[-1500:]}"
            for p in g.graph.procs if p.popen.poll() is not None)
    print(f"{sent} broken buffers on {len(topics)} topics: {', '.join(sorted(topics))}")
    assert g.wait_until(lambda: g.monitor.clock_ns >= t_clock + 10**9, 60)
    assert not g.graph.dead(), g.graph.exit_codes
    # rejections counted by each node's own readers (rclpy's /clock reader drops what it cannot
    # decode itself; a payload command that decodes to NaN is refused, not rejected)
    own = {"quad_sim_node": 4, "trajectory_node": 4, "asmc_position_node": 8,
           "adrc_attitude_node": 16}
    for n, k in own.items():
        n0 = int(before[n].get("rejected_messages", 0))
        _, _, v = wait_diag(g, n, lambda v, n0=n0, k=k: int(v.get("rejected_messages", 0))
                            >= n0 + k)
        print(n, int(v["rejected_messages"]) - n0, "rejected;", v.get("last_rejection"))
    _finite_commands(g, t0)


def test_launcher_stops_at_start_up():
    """SIGTERM while the nodes are still starting (importing, discovering): the launcher stops
    them at once (it does not wait for the graph to come up first) and exits 0."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(private_domain_id()),
               PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    p = subprocess.Popen([sys.executable, "-m", "quad_sitl", "run", "paper", "--duration", "60",
                          "--no-report", "--quiet", "--domain-id", env["ROS_DOMAIN_ID"]],
                         cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    try:
        deadline = time.monotonic() + 60
        kids = []
        while len(kids) < 4:  # every node process started, none of them up yet
            assert p.poll() is None and time.monotonic() < deadline, p.communicate()
            time.sleep(0.02)
            kids = _children(p.pid)
        t0 = time.monotonic()
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=60)
        took = time.monotonic() - t0
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(30)
    print(f"SIGTERM at start-up: the launcher exited {took:.2f} s later")
    assert p.returncode == 0, out + err
    assert "stopped by SIGTERM" in out, out
    assert took < 10.0  # not the 60 s start timeout, nor the flight
    assert not [k for k in kids if Path(f"/proc/{k}").exists() and _state(k) != "Z"]
