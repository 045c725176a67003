"""A vehicle written elsewhere: only docs/interfaces.md ("Vehicle bridge") was read to write it.

It imports nothing of this project (rclpy, message packages, numpy and the standard library only;
test/test_foreign_vehicle.py checks that) and its physics is not ours: a rigid body with its own
mass, inertia, linear drag and a constant wind, integrated by semi-implicit Euler at 2 kHz (ours:
RK4 at 1 kHz with the paper's disturbances). It publishes ``odom``, in lockstep ``/clock``, and
``payload/mass`` and ``payload/inertia`` (what it knows of itself), nothing else (no
``odom_outer``, no ``/diagnostics``, no ground truth, no ``payload/event``).

Lockstep (as docs/interfaces.md, "Start, run, end"): it waits until ``odom`` has
``expected_odom_subscribers`` readers, ``/clock`` ``expected_clock_subscribers`` and ``wrench_cmd``
a writer, then ``start_delay_s``; then per inner tick: ``/clock`` (at the outer ticks),
``odom`` stamped t_k, wait for ``wrench_cmd`` stamped t_k (re-send after 0.5 s), integrate to
t_k+1. At ``duration_s`` it publishes the final ``/clock`` and stops stepping; SIGINT ends it.
Realtime: a wall-clock timer at the inner rate, stamps on the 2 ms grid of the wall clock, at
rest until the first ``wrench_cmd``; the latest wrench is held.

Parameters of its own (``--vehicle-param KEY=VALUE``): ``mass_kg``, ``wind_n``
(``[fx, fy, fz]``, world), ``drag_n_s_m``.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import InertiaStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

G = 9.81
INNER_HZ = 500
OUTER_HZ = 100
SUBSTEPS = 4  # 2 kHz


def qos(depth, reliable):
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT)


def stamp(t_ns):
    return Time(sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000))


def quat_mul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw])


def rot(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


class Body:
    """Rigid body: world ENU position/velocity, attitude quaternion body FLU -> world."""

    def __init__(self, mass, inertia, drag, wind):
        self.m, self.inertia, self.drag, self.wind = mass, np.diag(inertia), drag, np.array(wind)
        self.inv_inertia = np.linalg.inv(self.inertia)
        self.p = np.zeros(3)
        self.v = np.zeros(3)
        self.q = np.array([1.0, 0.0, 0.0, 0.0])
        self.w = np.zeros(3)

    def step(self, thrust, torque, dt):
        r = rot(self.q)
        f = r @ np.array([0.0, 0.0, thrust]) - np.array([0.0, 0.0, self.m * G]) + self.wind \
            - self.drag * self.v
        self.v = self.v + dt * f / self.m
        self.p = self.p + dt * self.v
        wdot = self.inv_inertia @ (np.asarray(torque) - np.cross(self.w, self.inertia @ self.w)
                                   - 1e-3 * self.w)
        self.w = self.w + dt * wdot
        ang = np.linalg.norm(self.w) * dt
        if ang > 0:
            axis = self.w / np.linalg.norm(self.w)
            dq = np.concatenate(([math.cos(ang / 2)], math.sin(ang / 2) * axis))
            self.q = quat_mul(self.q, dq)
            self.q /= np.linalg.norm(self.q)


class ForeignVehicle(Node):
    def __init__(self):
        super().__init__("foreign_vehicle")
        self.mode = self.declare_parameter("mode", "lockstep").value
        self.n_odom = int(self.declare_parameter("expected_odom_subscribers", 2).value)
        self.n_clock = int(self.declare_parameter("expected_clock_subscribers", 1).value)
        self.duration_ns = int(float(self.declare_parameter("duration_s", 20.0).value) * 1e9)
        mass = float(self.declare_parameter("mass_kg", 3.4).value)
        wind = [float(v) for v in self.declare_parameter("wind_n", [0.4, -0.3, 0.0]).value]
        drag = float(self.declare_parameter("drag_n_s_m", 0.25).value)
        self.body = Body(mass, (0.0135, 0.0150, 0.0240), drag, wind)
        self.lockstep = self.mode == "lockstep"
        control = qos(5000, True) if self.lockstep else qos(1, False)
        self.pub_odom = self.create_publisher(Odometry, "odom", control)
        self.pub_mass = self.create_publisher(Float64, "payload/mass", qos(50, True))
        self.pub_inertia = self.create_publisher(InertiaStamped, "payload/inertia", qos(50, True))
        self.pub_clock = self.create_publisher(Clock, "/clock", qos(50, True)) \
            if self.lockstep else None
        self.create_subscription(WrenchStamped, "wrench_cmd", self.on_wrench, control)
        self.dt_ns = 1_000_000_000 // INNER_HZ
        self.t_ns = 0
        self.cmd = (0.0, (0.0, 0.0, 0.0))
        self.started = False
        self.done = False
        self.ready_wall = None
        self.sent_wall = 0.0
        if self.lockstep:
            self.create_timer(0.02, self.on_watchdog)
        else:
            self.last_ns = None
            self.create_timer(1.0 / INNER_HZ, self.on_realtime_tick)

    # ------------------------------------------------------------------ publishing
    def publish_odom(self, t_ns):
        b = self.body
        m = Odometry()
        m.header.stamp = stamp(t_ns)
        m.header.frame_id = "world"
        m.child_frame_id = "base_link"
        pp = m.pose.pose
        pp.position.x, pp.position.y, pp.position.z = (float(v) for v in b.p)
        pp.orientation.w, pp.orientation.x, pp.orientation.y, pp.orientation.z = \
            (float(v) for v in b.q)
        vb = rot(b.q).T @ b.v  # nav_msgs: twist in child_frame_id
        tw = m.twist.twist
        tw.linear.x, tw.linear.y, tw.linear.z = (float(v) for v in vb)
        tw.angular.x, tw.angular.y, tw.angular.z = (float(v) for v in b.w)
        self.pub_odom.publish(m)

    def publish_tick(self, t_ns):
        outer = t_ns % (1_000_000_000 // OUTER_HZ) == 0
        if self.pub_clock is not None and outer:
            self.pub_clock.publish(Clock(clock=stamp(t_ns)))
        self.publish_odom(t_ns)
        if outer:
            self.pub_mass.publish(Float64(data=float(self.body.m)))
            i = InertiaStamped()
            i.header.stamp = stamp(t_ns)
            i.header.frame_id = "base_link"
            i.inertia.m = float(self.body.m)
            i.inertia.ixx, i.inertia.iyy, i.inertia.izz = (float(v) for v in
                                                           np.diag(self.body.inertia))
            self.pub_inertia.publish(i)
        self.sent_wall = time.monotonic()

    def integrate(self, periods=1):
        h = 1.0 / INNER_HZ / SUBSTEPS
        for _ in range(periods * SUBSTEPS):
            self.body.step(self.cmd[0], self.cmd[1], h)

    # ------------------------------------------------------------------ lockstep
    def on_watchdog(self):
        if self.done:
            return
        now = time.monotonic()
        if not self.started:
            ready = (self.count_subscribers(self.pub_odom.topic_name) >= self.n_odom
                     and self.count_subscribers("/clock") >= self.n_clock
                     and self.count_publishers(self.resolve_topic_name("wrench_cmd")) >= 1)
            if ready and self.ready_wall is None:
                self.ready_wall = now
            if self.ready_wall is not None and now - self.ready_wall >= 0.5:
                self.started = True
                self.publish_tick(self.t_ns)
            return
        if now - self.sent_wall > 0.5:
            self.publish_tick(self.t_ns)  # re-send: nobody answered

    def on_wrench(self, msg):
        f, t = msg.wrench.force, msg.wrench.torque
        vals = (f.z, t.x, t.y, t.z)
        if not all(math.isfinite(v) for v in vals):
            return
        cmd = (f.z, (t.x, t.y, t.z))
        if not self.lockstep:
            self.cmd, self.started = cmd, True
            return
        t_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if not self.started or self.done or t_ns != self.t_ns:
            return  # a duplicate, or for another tick
        self.cmd = cmd
        self.integrate()
        self.t_ns += self.dt_ns
        if self.t_ns >= self.duration_ns:
            self.done = True
            if self.pub_clock is not None:
                self.pub_clock.publish(Clock(clock=stamp(self.t_ns)))
            self.get_logger().info(f"finished at t={self.t_ns * 1e-9:.3f} s")
            return
        self.publish_tick(self.t_ns)

    # ------------------------------------------------------------------ realtime
    def on_realtime_tick(self):
        now = self.get_clock().now().nanoseconds
        t_ns = now - now % self.dt_ns
        if self.last_ns is not None and t_ns <= self.last_ns:
            return
        if self.started and self.last_ns is not None:
            self.integrate(min((t_ns - self.last_ns) // self.dt_ns, 500))
        self.last_ns = t_ns
        self.publish_tick(t_ns)


def main():
    rclpy.init(args=sys.argv)
    node = ForeignVehicle()
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    try:
        ex.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
