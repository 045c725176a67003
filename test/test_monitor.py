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
