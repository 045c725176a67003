"""Node-side plumbing of input validation (quad_common.validate) and of a controller's failsafe
(its Params class passed in by the controller node): their ROS parameters, per-stream stamp
bookkeeping, counted and throttled rejections, and a steady-clock timer for lockstep waits.

Parameters are declared under ``validation.`` and ``failsafe.`` (e.g.
``validation.max_abs_position_m``, ``failsafe.odom_timeout_s``) with their ranges, validated at
start-up like every other parameter (a bad value: exit 2 naming it).
"""

from __future__ import annotations

import time

from rclpy.clock import Clock, ClockType

from quad_common.ros import interface
from quad_common.ros.convert import read_frame_ids
from quad_common.ros.params import declare_dataclass
from quad_common.validate import (
    Rejections,
    ValidationParams,
    check_frame,
    check_odometry,
    check_stamp,
)


class InputGuard:
    """Validation state of one node: limits, last accepted stamp per stream, rejection counts."""

    def __init__(self, node, failsafe=None):
        """``failsafe``: the Params class of the node's failsafe (declared under ``failsafe.``),
        for a controller; None for a node without one."""
        self.node = node
        self.limits = declare_dataclass(node, ValidationParams, "validation.")
        self.failsafe = declare_dataclass(node, failsafe, "failsafe.") if failsafe else None
        self.rejections = Rejections()
        self.last_ns = {}

    def reject(self, topic: str, reason: str):
        """Count the rejection and log it (throttled to one line per second)."""
        self.rejections.add(topic, reason)
        self.node.get_logger().warn(f"{topic} rejected: {reason}", throttle_duration_sec=1.0)

    def header(self, topic: str, t_ns: int, frame: str, expected: str, floor_ns=None,
               monotonic: bool = True):
        """The reason a message's header is bad (wrong frame, stamp older than the stream's last
        accepted one (``monotonic``) or than ``floor_ns``), else None."""
        bad = check_frame("frame_id", frame, expected)
        if bad:
            return bad
        last = self.last_ns.get(topic) if monotonic else None
        if floor_ns is not None:
            last = floor_ns if last is None else max(last, floor_ns)
        return check_stamp(t_ns, last)

    def odometry(self, data: bytes, t_ns, pos, quat, lin, ang):
        """The reason the odometry read from ``data`` is bad (its frames, its stamp, the
        limits of every field), else None. Malformed CDR raises, as the readers do."""
        from nav_msgs.msg import Odometry

        frame, child = read_frame_ids(data, Odometry, child=True)
        return (self.header(interface.ODOM, t_ns, frame, interface.WORLD_FRAME)
                or check_frame("child_frame_id", child, interface.BODY_FRAME)
                or check_odometry(pos, quat, lin, ang, self.limits))

    def lockstep_overdue(self, pending, wait_since, fs):
        """Seconds the pending lockstep step has waited (wall) for a missing input, if that is
        past ``failsafe.lockstep_wait_s`` and the failsafe ``fs`` is armed; else None."""
        if pending is None or wait_since is None or not fs.armed:
            return None
        waited = wall_s() - wait_since
        return waited if waited >= self.failsafe.lockstep_wait_s else None

    def accepted(self, topic: str, t_ns: int):
        """Record ``t_ns`` as the stream's last accepted stamp."""
        if t_ns > self.last_ns.get(topic, -1):
            self.last_ns[topic] = t_ns


def steady_timer(node, period_s: float, callback):
    """A timer on the steady clock (lockstep waits: sim time stands still meanwhile)."""
    return node.create_timer(period_s, callback, clock=Clock(clock_type=ClockType.STEADY_TIME))


def wall_s() -> float:
    return time.monotonic()


class RealTimePacer:
    """lockstep, while a controller flies the failsafe: keep sim time from running ahead of the
    wall clock since the failsafe engaged. Without it the real-time-priority nodes, no longer
    waiting for the silent one, ping-pong at full speed and can starve a normal-priority node
    that would come back (the trajectory node after SIGCONT, seen here); and a failsafe flight
    then has the timing it would have on a vehicle. Sleeps at most ``max_sleep_s`` a call."""

    def __init__(self, max_sleep_s: float = 0.05):
        self.origin = None
        self.max_sleep_s = max_sleep_s

    def reset(self):
        self.origin = None

    def pace(self, t_ns: int):
        now = time.monotonic()
        if self.origin is None:
            self.origin = (t_ns, now)
            return
        ahead = (t_ns - self.origin[0]) * 1e-9 - (now - self.origin[1])
        if ahead > 0.0:
            time.sleep(min(ahead, self.max_sleep_s))
