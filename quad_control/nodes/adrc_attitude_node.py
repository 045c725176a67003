"""adrc_attitude_node: the inner loop (ESO + TD + PD per Euler axis) as a ROS 2 node.

Takes ``odom`` (each message is one inner-loop step) and ``attitude_setpoint`` +
``thrust_setpoint``; publishes ``wrench_cmd`` (body frame: force.z = T_d, torque = tau) stamped
like the odometry it answers, and the ESO disturbance estimates. Parameters: the fields of
:class:`quad_control.core.adrc.AdrcParams` plus ``rate_hz`` (the ESO's discretisation rate,
equal to the odometry rate), ``setpoint_rate_hz`` and ``mode``.

lockstep: the answer to odometry stamped t uses the setpoint stamped at the latest outer tick
<= t (t minus t mod 1/setpoint_rate_hz); if it is not in yet, the step waits for it.
realtime: every odometry message is answered at once with the latest setpoint.
"""

from __future__ import annotations

from geometry_msgs.msg import QuaternionStamped, Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node

from quad_control.core import adrc
from quad_control.ros import diagnostics, interface
from quad_control.ros.convert import (
    all_finite,
    ns_to_stamp,
    quaternion_euler,
    set_vector3,
    stamp_to_ns,
)
from quad_control.ros.params import declare_dataclass, declare_simple, validating_callback
from quad_control.ros.runtime import main_for


class AdrcAttitudeNode(Node):
    NODE_NAME = "adrc_attitude_node"

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.params = declare_dataclass(self, adrc.AdrcParams)
        self.mode = declare_simple(self, "mode", "lockstep", doc="time mode",
                                   choices=("lockstep", "realtime"))
        rate = declare_simple(self, "rate_hz", 500.0, 1.0, 100000.0, "Hz",
                              "inner-loop rate = odometry rate")
        sp_rate = declare_simple(self, "setpoint_rate_hz", 100.0, 0.1, 100000.0, "Hz",
                                 "rate of the ASMC setpoints")
        self.dt_s = 1.0 / rate
        self.sp_period_ns = int(round(1e9 / sp_rate))
        self.ctl = adrc.Adrc(self.params, self.dt_s)
        validating_callback(self, adrc.AdrcParams, "", lambda: self.params, self._set_params)
        q = interface
        self.pub_wrench = self.create_publisher(WrenchStamped, q.WRENCH_CMD, q.CONTROL_QOS)
        self.pub_eso = self.create_publisher(Vector3Stamped, q.ESO_DISTURBANCE, q.TELEMETRY_QOS)
        self.pub_rate = self.create_publisher(Vector3Stamped, q.RATE_SETPOINT, q.TELEMETRY_QOS)
        self.diag = diagnostics.Diagnostics(self)
        self.create_subscription(Odometry, q.ODOM, self.on_odom, q.CONTROL_QOS)
        self.create_subscription(QuaternionStamped, q.ATTITUDE_SETPOINT, self.on_attitude,
                                 q.CONTROL_QOS)
        self.create_subscription(Vector3Stamped, q.THRUST_SETPOINT, self.on_thrust,
                                 q.CONTROL_QOS)
        self.att = {}  # stamp_ns -> (roll, pitch, yaw)
        self.thr = {}  # stamp_ns -> thrust N
        self.latest_sp = None  # (t_ns, eta_d, thrust)
        self.state = None
        self.pending = None
        self.last_t_ns = None
        self.rejected = 0
        self.saturated = 0
        self.steps = 0
        self.m_w = WrenchStamped()
        self.m_w.header.frame_id = q.BODY_FRAME
        self.m_eso, self.m_rate = Vector3Stamped(), Vector3Stamped()
        self.m_eso.header.frame_id = self.m_rate.header.frame_id = q.BODY_FRAME
        self.diag.set(diagnostics.OK, "waiting for odom and setpoints")

    def _set_params(self, p):
        self.params = p
        self.ctl = adrc.Adrc(p, self.dt_s)

    def _reject(self, what, why):
        self.rejected += 1
        self.get_logger().warn(f"{what} rejected: {why}", throttle_duration_sec=1.0)

    # ---------------------------------------------------------------- inputs
    def on_attitude(self, msg):
        t_ns = stamp_to_ns(msg.header.stamp)
        try:
            eta_d = quaternion_euler(msg.quaternion)
        except ValueError as exc:
            return self._reject("attitude_setpoint", str(exc))
        self.att[t_ns] = eta_d
        self._setpoint_in(t_ns)

    def on_thrust(self, msg):
        t_ns = stamp_to_ns(msg.header.stamp)
        thrust = msg.vector.z
        if not all_finite(thrust) or thrust < 0.0:
            return self._reject("thrust_setpoint", f"thrust {thrust!r} N is not finite and >= 0")
        self.thr[t_ns] = thrust
        self._setpoint_in(t_ns)

    def _setpoint_in(self, t_ns):
        if t_ns in self.att and t_ns in self.thr:
            if self.latest_sp is None or t_ns >= self.latest_sp[0]:
                self.latest_sp = (t_ns, self.att[t_ns], self.thr[t_ns])
            for d in (self.att, self.thr):
                for k in [k for k in d if k < t_ns]:
                    del d[k]
            if self.pending is not None:
                self._try_step()

    def on_odom(self, msg):
        t_ns = stamp_to_ns(msg.header.stamp)
        try:
            eta = quaternion_euler(msg.pose.pose.orientation)
        except ValueError as exc:
            return self._reject("odom", str(exc))
        if self.mode == "lockstep" and t_ns == self.last_t_ns:
            self.pub_wrench.publish(self.m_w)  # a re-sent tick: same answer, no second step
            return
        self.pending = (t_ns, eta)
        self._try_step()

    # ---------------------------------------------------------------- step
    def _try_step(self):
        t_ns, eta = self.pending
        if self.mode == "lockstep":
            need = t_ns - t_ns % self.sp_period_ns
            sp = self.latest_sp
            if sp is None or sp[0] != need:
                if need in self.att and need in self.thr:
                    sp = (need, self.att[need], self.thr[need])
                else:
                    return  # wait for the setpoint of this outer tick
        else:
            sp = self.latest_sp
            if sp is None:
                return
        self.pending = None
        if self.state is None:
            self.state = adrc.initial_state(eta)
        out, self.state = self.ctl.step(self.state, sp[1], eta)
        self.steps += 1
        self.saturated += bool(out.saturated)
        self.last_t_ns = t_ns
        m = self.m_w
        ns_to_stamp(t_ns, m.header.stamp)
        m.wrench.force.z = float(sp[2])
        set_vector3(m.wrench.torque, out.tau_nm)
        self.pub_wrench.publish(m)
        if t_ns % self.sp_period_ns == 0:
            ns_to_stamp(t_ns, self.m_eso.header.stamp)
            ns_to_stamp(t_ns, self.m_rate.header.stamp)
            set_vector3(self.m_eso.vector, out.disturbance_rad_s2)
            set_vector3(self.m_rate.vector, out.eta_d_dot_rad_s)
            self.pub_eso.publish(self.m_eso)
            self.pub_rate.publish(self.m_rate)
        if self.steps % 500 == 0:
            self.diag.set(diagnostics.WARN if out.saturated else diagnostics.OK,
                          "torque saturated" if out.saturated else "tracking",
                          steps=self.steps, saturated_steps=self.saturated,
                          rejected_messages=self.rejected,
                          eso_disturbance=str(tuple(round(v, 4) for v in out.disturbance_rad_s2)))


main = main_for(AdrcAttitudeNode)

if __name__ == "__main__":
    main()
