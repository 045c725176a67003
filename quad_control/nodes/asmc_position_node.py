"""asmc_position_node: the outer loop (ASMC with online mass estimate) as a ROS 2 node.

Takes ``odom`` and ``reference``; publishes ``attitude_setpoint`` + ``thrust_setpoint`` (same
stamp), ``mass_estimate`` / ``inertia_estimate`` and telemetry (sliding surface, Delta_1_hat,
tracking error). Parameters: the fields of :class:`quad_control.core.asmc.AsmcParams` plus
``rate_hz`` and ``mode``.

lockstep: computes when the odometry stamped at an outer tick (a multiple of 1/rate_hz) and the
reference stamped at that same time are both in; a re-sent odometry gets the same answer again.
realtime: a timer at ``rate_hz`` computes from the latest odometry and reference.
"""

from __future__ import annotations

from geometry_msgs.msg import InertiaStamped, QuaternionStamped, Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64
from trajectory_msgs.msg import MultiDOFJointTrajectory

from quad_control.core import asmc
from quad_control.ros import diagnostics, interface
from quad_control.ros.convert import (
    all_finite,
    ns_to_stamp,
    odom_to_state,
    peek_stamp_ns,
    reference_from_msg,
    set_quaternion,
    set_vector3,
    stamp_to_ns,
)
from quad_control.ros.params import declare_dataclass, declare_simple, validating_callback
from quad_control.ros.runtime import main_for


class AsmcPositionNode(Node):
    NODE_NAME = "asmc_position_node"

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.params = declare_dataclass(self, asmc.AsmcParams)
        self.mode = declare_simple(self, "mode", "lockstep", doc="time mode",
                                   choices=("lockstep", "realtime"))
        rate = declare_simple(self, "rate_hz", 100.0, 0.1, 10000.0, "Hz", "outer-loop rate")
        self.period_ns = int(round(1e9 / rate))
        self.dt_s = self.period_ns * 1e-9
        self.state = asmc.initial_state(self.params)
        validating_callback(self, asmc.AsmcParams, "", lambda: self.params, self._set_params)
        q = interface
        self.pub_att = self.create_publisher(QuaternionStamped, q.ATTITUDE_SETPOINT, q.CONTROL_QOS)
        self.pub_thr = self.create_publisher(Vector3Stamped, q.THRUST_SETPOINT, q.CONTROL_QOS)
        self.pub_mass = self.create_publisher(Float64, q.MASS_ESTIMATE, q.TELEMETRY_QOS)
        self.pub_inertia = self.create_publisher(InertiaStamped, q.INERTIA_ESTIMATE,
                                                 q.TELEMETRY_QOS)
        self.pub_s = self.create_publisher(Vector3Stamped, q.SLIDING_SURFACE, q.TELEMETRY_QOS)
        self.pub_delta = self.create_publisher(Vector3Stamped, q.FORCE_DISTURBANCE_ESTIMATE,
                                               q.TELEMETRY_QOS)
        self.pub_err = self.create_publisher(Vector3Stamped, q.TRACKING_ERROR, q.TELEMETRY_QOS)
        self.diag = diagnostics.Diagnostics(self)
        # raw: the stamp is read from the bytes, and only outer-tick odometry is deserialized
        self.create_subscription(Odometry, q.ODOM, self.on_odom_raw, q.CONTROL_QOS, raw=True)
        self.create_subscription(MultiDOFJointTrajectory, q.REFERENCE, self.on_reference,
                                 q.CONTROL_QOS)
        self.refs = {}  # stamp_ns -> Reference (lockstep)
        self.latest_ref = None
        self.latest_odom = None
        self.pending = None  # (t_ns, state) waiting for its reference
        self.last_t_ns = None
        self.last_out = None
        self.rejected = 0
        self.saturated = 0
        self.steps = 0
        # reusable messages
        self.m_att, self.m_thr = QuaternionStamped(), Vector3Stamped()
        self.m_att.header.frame_id = q.WORLD_FRAME
        self.m_thr.header.frame_id = q.BODY_FRAME
        self.m_s, self.m_delta, self.m_err = Vector3Stamped(), Vector3Stamped(), Vector3Stamped()
        for m in (self.m_s, self.m_delta, self.m_err):
            m.header.frame_id = q.WORLD_FRAME
        self.m_inertia = InertiaStamped()
        self.m_inertia.header.frame_id = q.BODY_FRAME
        if self.mode == "realtime":
            self.create_timer(self.dt_s, self.on_timer)
        self.diag.set(diagnostics.OK, "waiting for odom and reference")

    def _set_params(self, p):
        self.params = p

    def _reject(self, what, why):
        self.rejected += 1
        self.get_logger().warn(f"{what} rejected: {why}", throttle_duration_sec=1.0)

    def on_odom_raw(self, data: bytes):
        if self.mode == "lockstep" and peek_stamp_ns(data) % self.period_ns:
            return  # between outer ticks: the ASMC does not need this one
        self.on_odom(deserialize_message(data, Odometry))

    def on_odom(self, msg):
        t_ns = stamp_to_ns(msg.header.stamp)
        try:
            meas = odom_to_state(msg)
        except ValueError as exc:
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

    def on_reference(self, msg):
        t_ns = stamp_to_ns(msg.header.stamp)
        try:
            ref = reference_from_msg(msg)
        except ValueError as exc:
            return self._reject("reference", str(exc))
        if not all_finite(*ref.pos_m, *ref.vel_m_s, *ref.acc_m_s2, ref.yaw_rad):
            return self._reject("reference", "non-finite value")
        self.latest_ref = ref
        if self.mode == "lockstep":
            self.refs[t_ns] = ref
            self._try_step()

    def _try_step(self):
        if self.pending is None:
            return
        t_ns, meas = self.pending
        ref = self.refs.get(t_ns)
        if ref is None:
            return
        self.pending = None
        for k in [k for k in self.refs if k < t_ns]:
            del self.refs[k]
        self._step(t_ns, ref, meas)

    def on_timer(self):
        if self.latest_odom is None or self.latest_ref is None:
            return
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
        for m in (self.m_att, self.m_thr, self.m_s, self.m_delta, self.m_err, self.m_inertia):
            ns_to_stamp(t_ns, m.header.stamp)
        set_quaternion(self.m_att.quaternion, out.roll_rad, out.pitch_rad, out.yaw_rad)
        self.m_thr.vector.z = float(out.thrust_n)
        self.pub_att.publish(self.m_att)
        self.pub_thr.publish(self.m_thr)
        self.pub_mass.publish(Float64(data=float(used.mass_hat_kg)))
        self.m_inertia.inertia.m = float(used.mass_hat_kg)
        self.pub_inertia.publish(self.m_inertia)
        set_vector3(self.m_s.vector, out.s)
        set_vector3(self.m_delta.vector, used.delta_hat_n)
        set_vector3(self.m_err.vector, out.error_m)
        self.pub_s.publish(self.m_s)
        self.pub_delta.publish(self.m_delta)
        self.pub_err.publish(self.m_err)


main = main_for(AsmcPositionNode)

if __name__ == "__main__":
    main()
