"""asmc_position_node: the outer loop (ASMC with online mass estimate) as a ROS 2 node.

Takes ``odom`` and ``reference``; publishes ``attitude_setpoint`` + ``thrust_setpoint`` (same
stamp), ``mass_estimate`` / ``inertia_estimate`` and telemetry (sliding surface, Delta_1_hat,
tracking error). Parameters: the fields of :class:`quad_control.core.asmc.AsmcParams` plus
``rate_hz`` and ``mode``.

lockstep: computes when the odometry stamped at an outer tick (a multiple of 1/rate_hz) and the
reference stamped at that same time are both in; a re-sent odometry gets the same answer again.
realtime: a timer at ``rate_hz`` computes from the latest odometry and reference.

``feedforward_payload``: a cargo drone knows what its gripper holds. The node then takes the
vehicle's report of its total mass (``payload/inertia``, ``inertia.m``) and, on each outer tick,
steps m_hat by the change since the previous tick before it computes
(:func:`quad_control.core.asmc.feedforward_mass_change`), as the in-process loop does at a payload
event. lockstep: the tick waits for ``payload/inertia`` stamped t; realtime: the latest is used.
"""

from __future__ import annotations

import struct

from geometry_msgs.msg import InertiaStamped, QuaternionStamped, Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from std_msgs.msg import Float64
from trajectory_msgs.msg import MultiDOFJointTrajectory

from quad_control.core import asmc
from quad_control.core.frames import quaternion_from_euler
from quad_control.ros import diagnostics, interface
from quad_control.ros.convert import (
    StampedWriter,
    all_finite,
    float64_cdr,
    odometry_state,
    peek_stamp_ns,
    read_odometry,
    read_reference,
)
from quad_control.ros.params import declare_dataclass, declare_simple, validating_callback
from quad_control.ros.runtime import main_for


class AsmcPositionNode(Node):
    NODE_NAME = "asmc_position_node"

    def __init__(self, **node_kwargs):
        # node_kwargs (context, namespace, parameter_overrides): composition in one process
        super().__init__(self.NODE_NAME, **node_kwargs)
        self.params = declare_dataclass(self, asmc.AsmcParams)
        self.mode = declare_simple(self, "mode", "lockstep", doc="time mode",
                                   choices=("lockstep", "realtime"))
        rate = declare_simple(self, "rate_hz", 100.0, 0.1, 10000.0, "Hz", "outer-loop rate")
        self.feedforward = declare_simple(self, "feedforward_payload", False,
                                          doc="step m_hat by the mass change reported on "
                                              "payload/inertia (a known payload event)")
        self.period_ns = int(round(1e9 / rate))
        self.dt_s = self.period_ns * 1e-9
        self.state = asmc.initial_state(self.params)
        validating_callback(self, asmc.AsmcParams, "", lambda: self.params, self._set_params)
        q = interface
        cq = q.control_qos(self.mode)  # lockstep: reliable, deep; realtime: best effort, 1
        self.pub_att = self.create_publisher(QuaternionStamped, q.ATTITUDE_SETPOINT, cq)
        self.pub_thr = self.create_publisher(Vector3Stamped, q.THRUST_SETPOINT, cq)
        self.pub_mass = self.create_publisher(Float64, q.MASS_ESTIMATE, q.TELEMETRY_QOS)
        self.pub_inertia = self.create_publisher(InertiaStamped, q.INERTIA_ESTIMATE,
                                                 q.TELEMETRY_QOS)
        self.pub_s = self.create_publisher(Vector3Stamped, q.SLIDING_SURFACE, q.TELEMETRY_QOS)
        self.pub_delta = self.create_publisher(Vector3Stamped, q.FORCE_DISTURBANCE_ESTIMATE,
                                               q.TELEMETRY_QOS)
        self.pub_err = self.create_publisher(Vector3Stamped, q.TRACKING_ERROR, q.TELEMETRY_QOS)
        self.diag = diagnostics.Diagnostics(self)
        # raw: messages in and out are CDR bytes (quad_control.ros.convert, "CDR fast path");
        # the odometry stamp is peeked first, and only outer-tick odometry is decoded
        self.create_subscription(Odometry, q.ODOM, self.on_odom_raw, cq, raw=True)
        self.create_subscription(MultiDOFJointTrajectory, q.REFERENCE, self.on_reference,
                                 cq, raw=True)
        if self.feedforward:
            self.create_subscription(InertiaStamped, q.PAYLOAD_INERTIA, self.on_payload,
                                     q.TELEMETRY_QOS)
        self.masses = {}  # stamp_ns -> reported total mass (kg), with feedforward_payload
        self.latest_mass = None
        self.ff_mass = None  # the mass m_hat was last fed forward to
        self.refs = {}  # stamp_ns -> Reference (lockstep)
        self.latest_ref = None
        self.latest_odom = None
        self.pending = None  # (t_ns, state) waiting for its reference
        self.last_t_ns = None
        self.last_out = None
        self.rejected = 0
        self.saturated = 0
        self.steps = 0
        self.w_att = StampedWriter(q.WORLD_FRAME, 4)
        self.w_thr = StampedWriter(q.BODY_FRAME, 3)
        self.w_vec = StampedWriter(q.WORLD_FRAME, 3)
        self.w_inertia = StampedWriter(q.BODY_FRAME, 10)
        if self.mode == "realtime":
            self.create_timer(self.dt_s, self.on_timer)
        self.diag.set(diagnostics.OK, "waiting for odom and reference")

    def _set_params(self, p):
        self.params = p

    def _reject(self, what, why):
        self.rejected += 1
        self.get_logger().warn(f"{what} rejected: {why}", throttle_duration_sec=1.0)

    def on_odom_raw(self, data: bytes):
        try:
            if self.mode == "lockstep" and peek_stamp_ns(data) % self.period_ns:
                return  # between outer ticks: the ASMC does not need this one
            t_ns, *fields = read_odometry(data)
            meas = odometry_state(*fields)
        except (struct.error, ValueError) as exc:
            return self._reject("odom", str(exc))
        if not all_finite(*meas[0], *meas[1]):
            return self._reject("odom", "non-finite position or velocity")
        self.latest_odom = (t_ns, meas)
        if self.mode != "lockstep" or t_ns % self.period_ns:
            return
        if t_ns == self.last_t_ns:  # a re-sent tick: answer again, do not step twice
            return self._publish(*self.last_out)
        self.pending = (t_ns, meas)
        self._try_step()

    def on_reference(self, data: bytes):
        try:
            t_ns, ref = read_reference(data)
        except (struct.error, ValueError) as exc:
            return self._reject("reference", str(exc))
        if not all_finite(*ref.pos_m, *ref.vel_m_s, *ref.acc_m_s2, ref.yaw_rad):
            return self._reject("reference", "non-finite value")
        self.latest_ref = ref
        if self.mode == "lockstep":
            self.refs[t_ns] = ref
            self._try_step()

    def on_payload(self, msg):
        m = msg.inertia.m
        if not all_finite(m) or m <= 0.0:
            return self._reject("payload/inertia", f"mass {m!r} kg is not finite and > 0")
        t_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        self.latest_mass = m
        if self.mode == "lockstep":
            self.masses[t_ns] = m
            self._try_step()

    def _feed_forward(self, mass):
        if self.ff_mass is not None and mass != self.ff_mass:
            self.state = asmc.feedforward_mass_change(self.state, mass - self.ff_mass,
                                                      self.params)
        self.ff_mass = mass

    def _try_step(self):
        if self.pending is None:
            return
        t_ns, meas = self.pending
        ref = self.refs.get(t_ns)
        if ref is None:
            return
        if self.feedforward:
            mass = self.masses.get(t_ns)
            if mass is None:
                return  # wait for the vehicle's payload report of this tick
            for k in [k for k in self.masses if k <= t_ns]:
                del self.masses[k]
            self._feed_forward(mass)
        self.pending = None
        for k in [k for k in self.refs if k < t_ns]:
            del self.refs[k]
        self._step(t_ns, ref, meas)

    def on_timer(self):
        if self.latest_odom is None or self.latest_ref is None:
            return
        if self.feedforward and self.latest_mass is not None:
            self._feed_forward(self.latest_mass)
        self._step(self.get_clock().now().nanoseconds, self.latest_ref, self.latest_odom[1])

    def _step(self, t_ns, ref, meas):
        used = self.state
        out, self.state = asmc.step(self.state, ref, meas[0], meas[1], self.dt_s, self.params)
        self.steps += 1
        self.saturated += bool(out.saturated)
        self.last_t_ns = t_ns
        self.last_out = (t_ns, out, used)
        self._publish(t_ns, out, used)
        if self.steps % 100 == 0:
            self.diag.set(diagnostics.WARN if out.saturated else diagnostics.OK,
                          "saturated" if out.saturated else "tracking",
                          mass_estimate_kg=float(used.mass_hat_kg), steps=self.steps,
                          saturated_steps=self.saturated, rejected_messages=self.rejected,
                          error_norm_m=sum(e * e for e in out.error_m) ** 0.5)

    def _publish(self, t_ns, out, used):
        """The setpoints first (the ADRC waits for them), then telemetry."""
        w, x, y, z = quaternion_from_euler(out.roll_rad, out.pitch_rad, out.yaw_rad)
        self.pub_att.publish(self.w_att.pack(t_ns, x, y, z, w))
        self.pub_thr.publish(self.w_thr.pack(t_ns, 0.0, 0.0, float(out.thrust_n)))
        m_hat = float(used.mass_hat_kg)
        self.pub_mass.publish(float64_cdr(m_hat))
        self.pub_inertia.publish(self.w_inertia.pack(t_ns, m_hat, *(0.0,) * 9))
        vec = self.w_vec
        for pub, v in ((self.pub_s, out.s), (self.pub_delta, used.delta_hat_n),
                       (self.pub_err, out.error_m)):
            pub.publish(vec.pack(t_ns, float(v[0]), float(v[1]), float(v[2])))


main = main_for(AsmcPositionNode)

if __name__ == "__main__":
    main()
