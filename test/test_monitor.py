"""The launcher's listener (quad_sitl.launch.monitor.Monitor): what it takes the simulation time
to be. Its callbacks are fed serialized messages directly (no graph)."""

from __future__ import annotations

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from quad_common.ros import interface
from quad_sitl.launch import monitor as monitor_mod
from quad_sitl.testing import private_domain_id, release_domain_id


@pytest.fixture
def make_monitor():
    ctx = rclpy.context.Context()
    d = private_domain_id()
    rclpy.init(context=ctx, domain_id=d)
    made = []

    def make(**kw):
        made.append(monitor_mod.Monitor("/quad", context=ctx, high_rate=True, **kw))
        return made[-1]
    yield make
    for m in made:
        m.destroy_node()
    rclpy.try_shutdown(context=ctx)
    release_domain_id(d)


def _odom(t_ns):
    m = Odometry()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(t_ns, 10**9)
    m.header.frame_id = "world"
    return serialize_message(m)


def _clock(t_ns):
    m = Clock()
    m.clock.sec, m.clock.nanosec = divmod(t_ns, 10**9)
    return serialize_message(m)


def _diag(t_ns):
    m = DiagnosticArray()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(t_ns, 10**9)
    return serialize_message(m)


def test_lockstep_sim_time_follows_the_vehicle_odometry_when_clock_comes_late(make_monitor):
    mon = make_monitor(sim_time_topics=monitor_mod.SIM_TIME_TOPICS)
    gt = interface.resolve("/quad", interface.GROUND_TRUTH)
    odom = interface.resolve("/quad", interface.ODOM)
    diag = interface.resolve("/quad", interface.DIAGNOSTICS)
    assert mon.clock_ns == -1 and mon.first_clock_wall is None
    mon._cb(gt, "nav_msgs/msg/Odometry")(_odom(2_500_000_000))
    assert mon.clock_ns == 2_500_000_000 and mon.first_clock_wall is not None
    mon._cb(odom, "nav_msgs/msg/Odometry")(_odom(2_502_000_000))
    assert mon.clock_ns == 2_502_000_000
    mon._cb(interface.CLOCK, "rosgraph_msgs/msg/Clock")(_clock(2_450_000_000))  # an older one
    assert mon.clock_ns == 2_502_000_000  # time never goes back
    mon._cb(interface.CLOCK, "rosgraph_msgs/msg/Clock")(_clock(2_550_000_000))
    assert mon.clock_ns == 2_550_000_000
    mon._cb(diag, "diagnostic_msgs/msg/DiagnosticArray")(_diag(9_000_000_000))
    assert mon.clock_ns == 2_550_000_000  # a node's report is no clock
    mon._cb(gt, "nav_msgs/msg/Odometry")(b"\x00\x01\x00")  # a broken buffer: kept, not read
    assert mon.clock_ns == 2_550_000_000 and mon.counts[gt] == 2


def test_without_sim_time_topics_only_clock_counts(make_monitor):
    mon = make_monitor()  # realtime: odometry is stamped with the wall clock
    gt = interface.resolve("/quad", interface.GROUND_TRUTH)
    mon._cb(gt, "nav_msgs/msg/Odometry")(_odom(1_700_000_000 * 10**9))
    assert mon.clock_ns == -1 and mon.first_clock_wall is None
    mon._cb(interface.CLOCK, "rosgraph_msgs/msg/Clock")(_clock(1_000_000))
    assert mon.clock_ns == 1_000_000


def test_messages_are_decoded_when_read_and_only_once(make_monitor, monkeypatch):
    """wait_for_topics returns these: on a long flight a topic holds 10^5 messages, and
    decoding them all took 16-26 s in test_plugin's graph; len, an index, a slice read only
    what they need."""
    mon = make_monitor()
    gt = interface.resolve("/quad", interface.GROUND_TRUTH)
    cb = mon._cb(gt, "nav_msgs/msg/Odometry")
    for k in range(1000):
        cb(_odom(k * 10_000_000))
    cb(b"\x00\x01\x00")  # a broken buffer someone published
    calls = []
    real = monitor_mod.deserialize_message
    monkeypatch.setattr(monitor_mod, "deserialize_message",
                        lambda b, cls: calls.append(1) or real(b, cls))
    got = mon.messages(gt)
    assert len(got) == 1001 and not calls
    assert got[0].header.stamp.sec == 0 and got[-2].header.stamp.nanosec == 990_000_000
    assert [m.header.stamp.nanosec for m in got[1:3]] == [10_000_000, 20_000_000]
    assert got[0] is got[0] and len(calls) == 4  # kept once decoded
    with pytest.raises(ValueError, match=r"ground_truth/odom: message 1000 does not decode"):
        got[-1]
    with pytest.raises(IndexError):
        got[1001]
    assert sum(1 for _ in got[:1000]) == 1000 and len(calls) == 1001  # and the broken one


def test_the_trace_read_from_bytes_is_what_the_decoded_messages_say(make_monitor):
    """build_trace reads the signals with the struct readers (READERS), not rclpy: on random
    messages of every signal each column equals the field of the rclpy-decoded message (the
    Euler angles through the one conversion), a message that does not read is left out, a
    second message of a stamp does not count, and a tick without every row signal is missing."""
    import math
    import random

    from geometry_msgs.msg import (
        InertiaStamped,
        QuaternionStamped,
        Transform,
        Vector3Stamped,
        WrenchStamped,
    )
    from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

    from quad_common.frames import euler_from_quaternion

    rnd = random.Random(7)
    mon = make_monitor()
    ns = lambda n: interface.resolve("/quad", n)  # noqa: E731
    period, ticks = 10_000_000, 6

    def stamp(m, t):
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(t, 10**9)
        return m

    def unit_q():
        q = [rnd.gauss(0, 1) for _ in range(4)]
        n = math.sqrt(sum(v * v for v in q))
        return [v / n for v in q]

    expect = {c: [] for c in ("x_m", "y_m", "z_m", "roll_rad", "x_ref_m", "roll_ref_rad",
                              "yaw_ref_rad", "mass_kg", "mass_est_kg", "thrust_n", "tau_z_nm",
                              "s_y", "delta_hat_z_n", "eso_d_pitch")}
    feed = lambda topic, typ, m: mon._cb(ns(topic), typ)(serialize_message(m))  # noqa: E731
    for k in range(ticks):
        t = k * period
        o = stamp(Odometry(), t)
        p = o.pose.pose
        p.position.x, p.position.y, p.position.z = (rnd.uniform(-5, 5) for _ in range(3))
        p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z = unit_q()
        r = stamp(MultiDOFJointTrajectory(), t)
        tr = Transform()
        tr.translation.x, tr.translation.y, tr.translation.z = (rnd.uniform(-5, 5)
                                                                for _ in range(3))
        tr.rotation.w = 1.0
        r.points = [MultiDOFJointTrajectoryPoint(transforms=[tr])]
        a = stamp(QuaternionStamped(), t)
        a.quaternion.w, a.quaternion.x, a.quaternion.y, a.quaternion.z = unit_q()
        inertia, est = stamp(InertiaStamped(), t), stamp(InertiaStamped(), t)
        inertia.inertia.m, est.inertia.m = rnd.uniform(1, 4), rnd.uniform(1, 4)
        thr, s, dh, eso = (stamp(Vector3Stamped(), t) for _ in range(4))
        for v in (thr, s, dh, eso):
            v.vector.x, v.vector.y, v.vector.z = (rnd.uniform(-30, 30) for _ in range(3))
        w = stamp(WrenchStamped(), t)
        w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z = (rnd.uniform(-1, 1)
                                                                  for _ in range(3))
        msgs = [(interface.GROUND_TRUTH, "nav_msgs/msg/Odometry", o),
                (interface.REFERENCE, "trajectory_msgs/msg/MultiDOFJointTrajectory", r),
                (interface.PAYLOAD_INERTIA, "geometry_msgs/msg/InertiaStamped", inertia),
                (interface.INERTIA_ESTIMATE, "geometry_msgs/msg/InertiaStamped", est),
                (interface.THRUST_SETPOINT, "geometry_msgs/msg/Vector3Stamped", thr),
                (interface.WRENCH_CMD, "geometry_msgs/msg/WrenchStamped", w),
                (interface.SLIDING_SURFACE, "geometry_msgs/msg/Vector3Stamped", s),
                (interface.FORCE_DISTURBANCE_ESTIMATE, "geometry_msgs/msg/Vector3Stamped", dh),
                (interface.ESO_DISTURBANCE, "geometry_msgs/msg/Vector3Stamped", eso)]
        if k != 3:  # tick 3 lacks its attitude setpoint: a missing row
            msgs.append((interface.ATTITUDE_SETPOINT, "geometry_msgs/msg/QuaternionStamped", a))
        if k == 2:  # a broken buffer first, then a second message of the stamp: neither counts
            mon._cb(ns(interface.THRUST_SETPOINT), "geometry_msgs/msg/Vector3Stamped")(b"\x00")
        for topic, typ, m in msgs:
            feed(topic, typ, m)
        if k == 2:
            again = stamp(Vector3Stamped(), t)
            again.vector.z = 1e9
            feed(interface.THRUST_SETPOINT, "geometry_msgs/msg/Vector3Stamped", again)
        if k == 3:
            continue
        q, qa = p.orientation, a.quaternion
        rpy = euler_from_quaternion(q.w, q.x, q.y, q.z)
        rpy_ref = euler_from_quaternion(qa.w, qa.x, qa.y, qa.z)
        for c, v in (("x_m", p.position.x), ("y_m", p.position.y), ("z_m", p.position.z),
                     ("roll_rad", rpy[0]), ("x_ref_m", tr.translation.x),
                     ("roll_ref_rad", rpy_ref[0]), ("yaw_ref_rad", rpy_ref[2]),
                     ("mass_kg", inertia.inertia.m), ("mass_est_kg", est.inertia.m),
                     ("thrust_n", thr.vector.z), ("tau_z_nm", w.wrench.torque.z),
                     ("s_y", s.vector.y), ("delta_hat_z_n", dh.vector.z),
                     ("eso_d_pitch", eso.vector.y)):
            expect[c].append(v)
    lacking = {}
    data, missing = monitor_mod.build_trace(mon, "/quad", period, ticks * period, lacking)
    assert missing == 1 and lacking == {"attitude_setpoint": 1}
    assert list(data["t_s"]) == [k * period * 1e-9 for k in range(ticks) if k != 3]
    for c, vals in expect.items():
        assert list(data[c]) == vals, c  # the same doubles, not close ones


def test_a_run_whose_results_left_ticks_out_says_so(capsys):
    """The rows a lockstep listener did not get are not silently dropped from the results."""
    from quad_sitl.launch.result import RunResult, print_end

    res = RunResult(0, "finished", sim_s=35.0, wall_s=10.0)
    assert print_end(res) and "warning" not in capsys.readouterr().err
    res.missing_ticks, res.lacking = 256, {"pose": 256, "torque": 3}
    assert print_end(res)
    err = capsys.readouterr().err
    assert ("warning: the results leave out 256 outer ticks whose signals the listener did not "
            "all receive (absent: pose 256, torque 3)") in err
