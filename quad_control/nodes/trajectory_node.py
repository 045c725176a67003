"""trajectory_node: publishes the scenario's reference on ``reference`` at the outer-loop rate.

lockstep: driven by /clock. When the clock reads t it publishes every reference up to
t + ``lead_s``, stamped with the time each is valid for, so the ASMC normally holds the reference
for its next steps before it needs them (no extra hop on the critical path). ``lead_s`` must be
at least the /clock period.
realtime: a timer at ``rate_hz`` publishes the reference for the current time, the trajectory's
t = 0 being the node's first tick; stamps are the node's clock.

A /clock going backwards (older than the latest one; an equal one is a re-sent tick) is rejected,
counted and reported on /diagnostics (1 Hz, wall clock).
"""

from __future__ import annotations

import struct

from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from trajectory_msgs.msg import MultiDOFJointTrajectory

from quad_common import scenario_file
from quad_common.frames import quaternion_from_euler
from quad_common.ros import diagnostics, interface
from quad_common.ros.convert import ReferenceWriter, read_clock
from quad_common.ros.guard import InputGuard
from quad_common.ros.params import declare_mode, declare_simple
from quad_common.ros.runtime import main_for
from quad_common.ros.tf import PathPublisher, reference_pose
from quad_common.timegrid import period_ns
from quad_common.validate import check_stamp
from quad_control.core.trajectory import from_spec


class TrajectoryNode(Node):
    NODE_NAME = "trajectory_node"

    def __init__(self, **node_kwargs):
        # node_kwargs (context, namespace, parameter_overrides): composition in one process
        super().__init__(self.NODE_NAME, **node_kwargs)
        path = declare_simple(self, "scenario", "paper", doc="scenario whose trajectory to fly")
        self.mode = declare_mode(self)
        data, _ = scenario_file.load_mapping(path)
        rates = scenario_file.rates(data)
        rate = declare_simple(self, "rate_hz", float(rates.outer_hz), 0.1, 10000.0, "Hz",
                              "reference rate (= the ASMC rate)")
        self.traj = from_spec(data.get("trajectory"))
        self.period_ns = period_ns(rate, "rate_hz")
        lead = declare_simple(self, "lead_s", 0.2, 0.0, 60.0, "s",
                              "lockstep: publish references this far ahead of /clock")
        self.lead_ns = int(round(lead * 1e9))
        self.next_ns = 0
        self.skipped = 0  # references never published: the clock had passed them (a pause)
        self.last_clock_ns = -1
        self.t_start_ns = None  # realtime: the trajectory's t = 0
        self.pub = self.create_publisher(MultiDOFJointTrajectory, interface.REFERENCE,
                                         interface.control_qos(self.mode))
        # published as CDR bytes (quad_common.ros.convert, "CDR fast path")
        self.writer = ReferenceWriter(interface.WORLD_FRAME, interface.BODY_FRAME)
        self.guard = InputGuard(self)
        self.rate = diagnostics.RateMeter()
        self.diag = diagnostics.Diagnostics(self, collect=self._diagnostics)
        self.count = 0
        # the reference path for RViz / Foxglove (nav_msgs/Path), while someone listens
        self.path = PathPublisher(self, interface.REFERENCE_PATH)
        if self.mode == "lockstep":
            self.create_subscription(Clock, interface.CLOCK, self.on_clock, interface.CLOCK_QOS,
                                     raw=True)
        else:
            self.create_timer(self.period_ns * 1e-9, self.on_timer)
        self.diag.set(diagnostics.OK, f"{type(self.traj).__name__} at {rate:g} Hz")

    def _publish(self, t_ns: int, t_traj_ns: int | None = None):
        ref = self.traj.sample((t_ns if t_traj_ns is None else t_traj_ns) * 1e-9)
        f3 = lambda v: (float(v[0]), float(v[1]), float(v[2]))  # noqa: E731
        self.pub.publish(self.writer.pack(
            t_ns, f3(ref.pos_m), quaternion_from_euler(0.0, 0.0, ref.yaw_rad), f3(ref.vel_m_s),
            float(ref.yaw_rate_rad_s), f3(ref.acc_m_s2)))
        self.count += 1
        if self.path.heard():
            self.path.add(t_ns, *reference_pose(ref))

    def on_clock(self, data: bytes):
        try:
            t_ns = read_clock(data)
        except (ValueError, IndexError, struct.error) as exc:
            return self.guard.reject(interface.CLOCK, str(exc))
        bad = check_stamp(t_ns, self.last_clock_ns if self.last_clock_ns >= 0 else None)
        if bad:
            return self.guard.reject(interface.CLOCK, bad)
        horizon = t_ns + max(self.lead_ns, self.period_ns)
        if t_ns <= self.last_clock_ns:  # a re-sent tick: a reader may have missed these
            k = t_ns - t_ns % self.period_ns
            while k < self.next_ns:
                self._publish(k)
                k += self.period_ns
        self.last_clock_ns = max(self.last_clock_ns, t_ns)
        floor = t_ns - t_ns % self.period_ns
        if self.next_ns < floor:
            # back after a pause (a SIGSTOP, a starved process): the references of the past are
            # of no use to anyone, and a burst of them would sit, on a reliable in-order stream,
            # in front of the current one (a reader's overflowing queue is then repaired at the
            # heartbeat period: tens of seconds for thousands of messages)
            self.skipped += (floor - self.next_ns) // self.period_ns
            self.next_ns = floor
        while self.next_ns <= horizon:
            self._publish(self.next_ns)
            self.next_ns += self.period_ns

    def _diagnostics(self):
        """/diagnostics, 1 Hz (wall): references published, rate, rejected /clock messages."""
        now = self.get_clock().now().nanoseconds
        v = {"published": self.count, "skipped": self.skipped,
             "sim_time_s": max(self.last_clock_ns, 0) * 1e-9,
             "lead_s": (self.next_ns - max(self.last_clock_ns, 0)) * 1e-9
             if self.mode == "lockstep" else 0.0,
             **self.rate.values(self.count, now), **self.guard.rejections.values()}
        return diagnostics.OK, "publishing" if self.count else "waiting for /clock", v

    def on_timer(self):
        now = self.get_clock().now().nanoseconds
        if self.t_start_ns is None:
            self.t_start_ns = now
        self._publish(now, now - self.t_start_ns)


main = main_for(TrajectoryNode)

if __name__ == "__main__":
    main()
