"""The realtime table kept as messages arrive (realtime_stats.Accumulator) equals the one computed
from every message kept (compute), and a realtime run of the graph keeps no message in the
launcher, only those numbers (a flight of any length in bounded memory; docs/performance.md,
"Soak")."""

import pytest

from quad_common.ros import interface as q
from quad_sitl.launch import realtime_stats

NS = "/quad"


def _serialized():
    """(topic, recv_ns, bytes) of a 4 s flight: odometry at 500 Hz with x = t, a reference at
    100 Hz 1 cm ahead, setpoints at 100 Hz, one of them 30 ms late, two diagnostics reports and a
    broken odometry buffer."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import QuaternionStamped, Transform, Twist
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

    def stamp(m, t_ns):
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(t_ns, 10**9)
        return m

    out = []
    for k in range(2000):
        t = k * 2_000_000
        o = stamp(Odometry(), t)
        o.header.frame_id, o.child_frame_id = "world", "base_link"
        o.pose.pose.position.x, o.pose.pose.position.z = t * 1e-9, 1.0
        o.pose.pose.orientation.w = 1.0
        out.append((q.resolve(NS, q.ODOM), t + 300_000, serialize_message(o)))
    for k in range(400):
        t = k * 10_000_000
        r = stamp(MultiDOFJointTrajectory(), t)
        tr = Transform()
        tr.translation.x, tr.translation.z, tr.rotation.w = t * 1e-9 + 0.01, 1.0, 1.0
        r.points = [MultiDOFJointTrajectoryPoint(transforms=[tr], velocities=[Twist()],
                                                 accelerations=[Twist()])]
        out.append((q.resolve(NS, q.REFERENCE), t + 500_000, serialize_message(r)))
        late = 30_000_000 if k == 300 else 0
        out.append((q.resolve(NS, q.ATTITUDE_SETPOINT), t + 700_000 + late,
                    serialize_message(stamp(QuaternionStamped(), t))))
    for k, missed in enumerate(("3", "7")):
        st = DiagnosticStatus(name=f"{NS}/adrc_attitude_node", message="tracking",
                              values=[KeyValue(key="odom_missed", value=missed)])
        out.append((q.DIAGNOSTICS, (k + 1) * 10**9, serialize_message(DiagnosticArray(
            status=[st]))))
    out.append((q.resolve(NS, q.ODOM), 4 * 10**9, b"\x00\x01\x00\x00\x01"))
    return out


class _Kept:
    """What a listener that keeps every message holds (Monitor.msgs)."""

    def __init__(self, items):
        self.msgs = {}
        for topic, t, data in items:
            self.msgs.setdefault(topic, []).append((t, data))


def test_the_accumulator_gives_what_the_kept_messages_give():
    items = _serialized()
    acc = realtime_stats.Accumulator(NS)
    for topic, t, data in sorted(items, key=lambda x: x[1]):  # as they arrive
        acc.add(topic, None, data, t)
    live = acc.result()
    kept = realtime_stats.compute(_Kept(items), NS)
    assert live == kept
    tr = live["tracking"]  # the reference 1 cm ahead of x = t: 1 cm everywhere
    assert tr["max_error_m"] == pytest.approx(0.01, abs=1e-9)
    assert tr["rms_error_m"] == pytest.approx(0.01, abs=1e-9)
    assert tr["max_abs_error_m"]["z"] == 0.0
    s = live["streams"]
    assert s[q.ODOM]["received"] == 2001  # the broken buffer arrived (and is no sample)
    # the one 30 ms late arrives after the next two: arrivals 2.99, 3.01, 3.02, 3.03 s ...
    assert s[q.ATTITUDE_SETPOINT]["max_gap_ms"] == pytest.approx(20.0)
    assert s[q.WRENCH_CMD] == {"received": 0}
    assert live["diagnostics"][f"{NS}/adrc_attitude_node"]["odom_missed"] == 7.0


@pytest.mark.wallclock
@pytest.mark.graph
def test_a_realtime_run_keeps_numbers_not_messages():
    from quad_sitl.launch.run import Runner, RunOptions
    from quad_sitl.testing import private_domain_id

    res = Runner("paper", RunOptions(mode="realtime", duration_s=4.0,
                                     domain_id=private_domain_id())).run()
    assert res.exit_code == 0, res.reason
    assert not any(res.monitor.msgs.values())  # nothing kept in the launcher
    rt = res.realtime
    odom = rt["streams"][q.ODOM]
    assert odom["received"] == res.counts[q.resolve(NS, q.ODOM)] > 1000
    assert 400 < odom["rate_hz"] < 520
    assert 0 < rt["tracking"]["max_error_m"] < 0.5 and rt["tracking"]["samples"] > 100
    assert {"/quad/quad_sim_node", "/quad/adrc_attitude_node"} <= set(rt["diagnostics"])
