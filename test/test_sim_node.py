"""quad_sim_node's realtime clock handling, in-process (no graph): its timer callback driven by a
fake wall clock."""

import pytest
import rclpy
from rclpy.parameter import Parameter

from quad_sim_node.node import QuadSimNode

MS = 1_000_000


class FakeClock:
    def __init__(self, ns):
        self.ns = ns

    def now(self):
        return type("T", (), {"nanoseconds": self.ns})()


@pytest.fixture
def realtime_sim():
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    node = QuadSimNode(context=ctx, parameter_overrides=[Parameter("mode", value="realtime")])
    clock = FakeClock(1_000_000_000_000)  # on the outer grid
    node.get_clock = lambda: clock
    node.started = True  # as after the first wrench_cmd
    node.cmd = (node.ps.mass_kg(node.veh) * 9.81, (0.0, 0.0, 0.0))
    published = []
    node._publish_tick = published.append
    yield node, clock, published
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)


def test_a_skipped_tick_is_flown_so_that_the_state_is_the_state_at_its_stamp(realtime_sim):
    """Before: one physics period per timer callback, so a late timer left the vehicle's time
    behind its stamps for good (a 10 ms stall: 4 periods lost)."""
    node, clock, published = realtime_sim
    for dt_ms in (0, 2, 4, 14, 16, 516):  # a 10 ms and a 500 ms stall
        clock.ns = 1_000_000_000_000 + dt_ms * MS
        node.on_realtime_tick()
    sim_ns = [node.k * node.h_ns]
    assert published[-1] - published[0] == 516 * MS
    # the physics has run one inner period per stamp step: state time = stamp - first stamp
    # + the one period integrated at the first tick
    assert sim_ns[0] == published[-1] - published[0] + node.inner_ns
    assert node.skipped_ticks == 4 + 249 and node.slipped_ticks == 0


def test_a_stall_beyond_the_catch_up_slips_and_is_counted(realtime_sim):
    node, clock, published = realtime_sim
    node.MAX_CATCH_UP_TICKS = 10
    for dt_ms in (0, 2, 102):  # 50 periods late, 10 caught up
        clock.ns = 1_000_000_000_000 + dt_ms * MS
        node.on_realtime_tick()
    assert node.k * node.h_ns == (1 + 1 + 10) * node.inner_ns
    assert node.slipped_ticks == 40
