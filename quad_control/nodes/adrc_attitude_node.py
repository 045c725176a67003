"""adrc_attitude_node: the inner loop (ESO + TD + PD per Euler axis) as a ROS 2 node.

Takes ``odom`` (each message is one inner-loop step) and ``attitude_setpoint`` +
``thrust_setpoint``; publishes ``wrench_cmd`` (body frame: force.z = T_d, torque = tau) stamped
like the odometry it answers, and the ESO disturbance estimates. Parameters: the fields of
:class:`quad_control.core.adrc.AdrcParams` plus ``rate_hz`` (the ESO's discretisation rate,
equal to the odometry rate), ``setpoint_rate_hz`` and ``mode``.

lockstep: the answer to odometry stamped t uses the setpoint stamped at the latest outer tick
<= t (t minus t mod 1/setpoint_rate_hz); if it is not in yet, the step waits for it.
realtime: every odometry message is answered at once with the latest setpoint.

With ``use_applied_torque`` (an AdrcParams field) the ESO is fed the torque of
``wrench_applied`` (the mean torque the vehicle applied over an inner period, stamped with its
start) instead of the torque it commanded. lockstep: the answer to odometry stamped t (t > 0)
waits for ``wrench_applied`` stamped t - h (the period that ends at t); realtime: the latest one
received is used.
"""

from __future__ import annotations

import struct

from geometry_msgs.msg import QuaternionStamped, Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node

from quad_control.core import adrc
from quad_control.ros import diagnostics, interface
from quad_control.ros.convert import (
    StampedWriter,
    all_finite,
    quaternion_euler_wxyz,
    read_odometry,
    read_quaternion,
    read_vector3,
    read_wrench,
)
from quad_control.ros.loss import StreamLoss
from quad_control.ros.params import declare_dataclass, declare_simple, validating_callback
from quad_control.ros.runtime import main_for


class AdrcAttitudeNode(Node):
    NODE_NAME = "adrc_attitude_node"

    def __init__(self, **node_kwargs):
        # node_kwargs (context, namespace, parameter_overrides): composition in one process
        super().__init__(self.NODE_NAME, **node_kwargs)
        self.params = declare_dataclass(self, adrc.AdrcParams)
        self.mode = declare_simple(self, "mode", "lockstep", doc="time mode",
                                   choices=("lockstep", "realtime"))
        rate = declare_simple(self, "rate_hz", 500.0, 1.0, 100000.0, "Hz",
                              "inner-loop rate = odometry rate")
        sp_rate = declare_simple(self, "setpoint_rate_hz", 100.0, 0.1, 100000.0, "Hz",
                                 "rate of the ASMC setpoints")
        self.dt_s = 1.0 / rate
        self.period_ns = int(round(1e9 / rate))
        self.sp_period_ns = int(round(1e9 / sp_rate))
        self.ctl = adrc.Adrc(self.params, self.dt_s)
        validating_callback(self, adrc.AdrcParams, "", lambda: self.params, self._set_params)
        q = interface
        cq = q.control_qos(self.mode)  # lockstep: reliable, deep; realtime: best effort, 1
        self.pub_wrench = self.create_publisher(WrenchStamped, q.WRENCH_CMD, cq)
        self.pub_eso = self.create_publisher(Vector3Stamped, q.ESO_DISTURBANCE, q.TELEMETRY_QOS)
        self.pub_rate = self.create_publisher(Vector3Stamped, q.RATE_SETPOINT, q.TELEMETRY_QOS)
        self.diag = diagnostics.Diagnostics(self)
        # raw: messages in and out are CDR bytes (quad_control.ros.convert, "CDR fast path")
        self.create_subscription(Odometry, q.ODOM, self.on_odom, cq, raw=True)
        self.create_subscription(QuaternionStamped, q.ATTITUDE_SETPOINT, self.on_attitude,
                                 cq, raw=True)
        self.create_subscription(Vector3Stamped, q.THRUST_SETPOINT, self.on_thrust,
                                 cq, raw=True)
        if self.params.use_applied_torque:
            self.create_subscription(WrenchStamped, q.WRENCH_APPLIED, self.on_applied,
                                     q.TELEMETRY_QOS, raw=True)
        self.applied = {}  # stamp_ns -> applied torque (N m), with use_applied_torque
        self.latest_applied = None
        self.att = {}  # stamp_ns -> (roll, pitch, yaw)
        self.thr = {}  # stamp_ns -> thrust N
        self.latest_sp = None  # (t_ns, eta_d, thrust)
        self.state = None
        self.pending = None
        self.last_t_ns = None
        self.rejected = 0
        self.saturated = 0
        self.steps = 0
        self.w_wrench = StampedWriter(q.BODY_FRAME, 6)
        self.w_vec = StampedWriter(q.BODY_FRAME, 3)
        self.last_wrench = None  # the bytes of the last answer, for a re-sent tick
        self.diag.set(diagnostics.OK, "waiting for odom and setpoints")
        # odometry messages missed (stamp gaps) and the age of the last, on /diagnostics
        self.odom_loss = StreamLoss("odom", int(round(1e9 / rate)))
        # the setpoints come from the same host: their largest arrival gap is this node's (or
        # the ASMC's) own stall, which tells a scheduling stall from a network one
        self.sp_arrivals = StreamLoss("setpoint", self.sp_period_ns, warmup=100)
        self.create_timer(0.5, self._diag_loss)

    def _diag_loss(self):
        self.diag.set(self.diag.level, self.diag.message, **self.odom_loss.values(),
                      setpoint_max_gap_ms=self.sp_arrivals.max_gap_s * 1e3)

    def _set_params(self, p):
        self.params = p
        self.ctl = adrc.Adrc(p, self.dt_s)

    def _reject(self, what, why):
        self.rejected += 1
        self.get_logger().warn(f"{what} rejected: {why}", throttle_duration_sec=1.0)

    # ---------------------------------------------------------------- inputs
    def on_attitude(self, data: bytes):
        try:
            t_ns, quat = read_quaternion(data)
            eta_d = quaternion_euler_wxyz(*quat)
        except (struct.error, ValueError) as exc:
            return self._reject("attitude_setpoint", str(exc))
        self.att[t_ns] = eta_d
        self.sp_arrivals.update(t_ns)
        self._setpoint_in(t_ns)

    def on_thrust(self, data: bytes):
        try:
            t_ns, vec = read_vector3(data)
        except (struct.error, ValueError) as exc:
            return self._reject("thrust_setpoint", str(exc))
        thrust = vec[2]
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

    def on_applied(self, data: bytes):
        try:
            t_ns, _, tq = read_wrench(data)
        except (struct.error, ValueError) as exc:
            return self._reject("wrench_applied", str(exc))
        if not all_finite(*tq):
            return self._reject("wrench_applied", "non-finite torque")
        self.latest_applied = tuple(tq)
        if self.mode != "lockstep":
            return
        self.applied[t_ns] = tuple(tq)
        if self.pending is not None and self.pending[0] == t_ns:
            self._try_step()

    def on_odom(self, data: bytes):
        try:
            t_ns, _, quat, _, _ = read_odometry(data)
            eta = quaternion_euler_wxyz(*quat)
        except (struct.error, ValueError) as exc:
            return self._reject("odom", str(exc))
        self.odom_loss.update(t_ns)
        if self.mode == "lockstep" and t_ns == self.last_t_ns:
            self.pub_wrench.publish(self.last_wrench)  # a re-sent tick: same answer, no 2nd step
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
        applied = None
        if self.params.use_applied_torque and self.state is not None:
            if self.mode == "lockstep":
                prev = t_ns - self.period_ns  # wrench_applied stamped t - h: over [t - h, t]
                applied = self.applied.get(prev)
                if applied is None:
                    return  # wait for the torque applied over the period that ends at t
                for k in [k for k in self.applied if k < prev]:
                    del self.applied[k]
            else:
                applied = self.latest_applied
        self.pending = None
        if self.state is None:  # the first step: no torque has acted yet (zero assumed)
            self.state = adrc.initial_state(eta)
        out, self.state = self.ctl.step(self.state, sp[1], eta, applied)
        self.steps += 1
        self.saturated += bool(out.saturated)
        self.last_t_ns = t_ns
        tau = out.tau_nm
        self.last_wrench = self.w_wrench.pack(t_ns, 0.0, 0.0, float(sp[2]), float(tau[0]),
                                              float(tau[1]), float(tau[2]))
        self.pub_wrench.publish(self.last_wrench)  # first: the simulator waits for it
        if t_ns % self.sp_period_ns == 0:
            d, r = out.disturbance_rad_s2, out.eta_d_dot_rad_s
            self.pub_eso.publish(self.w_vec.pack(t_ns, float(d[0]), float(d[1]), float(d[2])))
            self.pub_rate.publish(self.w_vec.pack(t_ns, float(r[0]), float(r[1]), float(r[2])))
        if self.steps % 500 == 0:
            self.diag.set(diagnostics.WARN if out.saturated else diagnostics.OK,
                          "torque saturated" if out.saturated else "tracking",
                          steps=self.steps, saturated_steps=self.saturated,
                          rejected_messages=self.rejected,
                          eso_disturbance=str(tuple(round(v, 4) for v in out.disturbance_rad_s2)))


main = main_for(AdrcAttitudeNode)

if __name__ == "__main__":
    main()
