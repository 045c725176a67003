"""adrc_attitude_node: the inner loop as a ROS 2 node; by default the ADRC (ESO + TD + PD per
Euler axis), any registered attitude controller with ``controller``
(quad_control.core.controllers).

The per-tick rules (the setpoint of the latest outer tick, the applied torque of the period
ending at t, the state started from the first attitude) are quad_control.core.loops', shared
with the in-process runner and replay-check; this node decodes, joins, steps and encodes.

Takes ``odom`` (each message is one inner-loop step) and ``attitude_setpoint`` +
``thrust_setpoint``; publishes ``wrench_cmd`` (body frame: force.z = T_d, torque = tau) stamped
like the odometry it answers, and the ESO disturbance estimates. Parameters: ``controller``
(default ``adrc``), the fields of that law's Params (:class:`quad_control.core.adrc.AdrcParams`)
plus ``rate_hz`` (the ESO's discretisation rate,
equal to the odometry rate), ``setpoint_rate_hz`` and ``mode``.

lockstep: the answer to odometry stamped t uses the setpoint stamped at the latest outer tick
<= t (t minus t mod 1/setpoint_rate_hz); if it is not in yet, the step waits for it.
realtime: every odometry message is answered at once with the latest setpoint.

Every message is validated first (quad_common.validate; ``validation.*`` parameters): a bad
one is rejected, counted and reported, and the last good state kept. Failsafe
(quad_control.core.failsafe; ``failsafe.*`` parameters), once armed by a first nominal step:
in lockstep, a step whose setpoint has not come within ``failsafe.lockstep_wait_s`` of wall time
goes on without it; in realtime, a setpoint older than ``failsafe.setpoint_timeout_s`` does the
same, and odometry older than ``failsafe.odom_timeout_s`` makes a steady timer send a wrench with
zero torque and the failsafe thrust (no attitude feedback is left). The attitude setpoint is then
level with the last setpoint's yaw and the thrust the hover thrust from ``mass_estimate`` (m_hat),
then a descent, until ``failsafe.recover_samples`` consecutive steps have a fresh setpoint again.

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
from std_msgs.msg import Float64

from quad_common.frames import body_to_world
from quad_common.ros import diagnostics, interface
from quad_common.ros.convert import (
    StampedWriter,
    all_finite,
    quaternion_euler_wxyz,
    read_float64,
    read_frame_ids,
    read_odometry,
    read_quaternion,
    read_vector3,
    read_wrench,
)
from quad_common.ros.guard import steady_timer, wall_s
from quad_common.ros.loss import StreamLoss
from quad_common.ros.params import declare_simple
from quad_common.ros.runtime import main_for, publish_if_heard
from quad_common.timegrid import period_ns
from quad_common.validate import (
    check_mass,
    check_quaternion,
    check_thrust,
)
from quad_control.core import controllers, failsafe, loops
from quad_control.nodes.base import ControllerNode


class AdrcAttitudeNode(ControllerNode):
    NODE_NAME = "adrc_attitude_node"
    KIND = "attitude"

    def __init__(self, **node_kwargs):
        super().__init__(controllers.ATTITUDE, "adrc", **node_kwargs)
        rate = declare_simple(self, "rate_hz", 500.0, 1.0, 100000.0, "Hz",
                              "inner-loop rate = odometry rate")
        sp_rate = declare_simple(self, "setpoint_rate_hz", 100.0, 0.1, 100000.0, "Hz",
                                 "rate of the ASMC setpoints")
        self.gravity_m_s2 = declare_simple(self, "gravity_m_s2", 9.81, 0.0, 30.0, "m/s^2",
                                           "g, for the failsafe's hover thrust")
        self.dt_s = 1.0 / rate
        self.period_ns = period_ns(rate, "rate_hz")
        self.sp_period_ns = period_ns(sp_rate, "setpoint_rate_hz")
        self.loop = loops.InnerLoop(self.law, self.params, self.dt_s)
        self.m_hat_kg = None  # the latest mass_estimate (failsafe hover thrust)
        self.latest_odom_ns = None
        self.odom_fields = None  # (quat, linear) of the pending odometry (failsafe v_z)
        q = interface
        cq = q.control_qos(self.mode)  # lockstep: reliable, deep; realtime: best effort, 1
        self.pub_wrench = self.create_publisher(WrenchStamped, q.WRENCH_CMD, cq)
        self.pub_eso = self.create_publisher(Vector3Stamped, q.ESO_DISTURBANCE, q.TELEMETRY_QOS)
        self.pub_rate = self.create_publisher(Vector3Stamped, q.RATE_SETPOINT, q.TELEMETRY_QOS)
        self.diag = diagnostics.Diagnostics(self, collect=self._diagnostics)
        # raw: messages in and out are CDR bytes (quad_common.ros.convert, "CDR fast path")
        self.create_subscription(Odometry, q.ODOM, self.on_odom, cq, raw=True)
        self.create_subscription(Float64, q.MASS_ESTIMATE, self.on_mass, q.TELEMETRY_QOS,
                                 raw=True)
        self.create_subscription(QuaternionStamped, q.ATTITUDE_SETPOINT, self.on_attitude,
                                 cq, raw=True)
        self.create_subscription(Vector3Stamped, q.THRUST_SETPOINT, self.on_thrust,
                                 cq, raw=True)
        if self.loop.uses_applied:
            self.create_subscription(WrenchStamped, q.WRENCH_APPLIED, self.on_applied,
                                     q.TELEMETRY_QOS, raw=True)
        # by stamp: attitude setpoint (roll, pitch, yaw), thrust (N), applied torque (N m)
        self.join = loops.StampJoin("attitude", "thrust", "applied")
        self.latest_applied = None
        self.latest_sp = None  # (t_ns, eta_d, thrust)
        self.state = None  # the law's state; None until the first step
        self.step_applied = None  # the applied torque the pending step uses
        self.last_wrench_vals = None  # (T, tau) of the last good answer
        self.last_eso = (0.0, 0.0, 0.0)
        self.pending = None
        self.last_t_ns = None
        self.w_wrench = StampedWriter(q.BODY_FRAME, 6)
        self.w_vec = StampedWriter(q.BODY_FRAME, 3)
        self.last_wrench = None  # the bytes of the last answer, for a re-sent tick
        if self.mode == "lockstep":
            steady_timer(self, 0.02, self.on_wait_check)
        else:
            self.create_timer(self.sp_period_ns * 1e-9, self.on_odom_watchdog)
        self.diag.set(diagnostics.OK, "waiting for odom and setpoints")
        # odometry messages missed (stamp gaps) and the age of the last, on /diagnostics
        self.odom_loss = StreamLoss("odom", self.period_ns)
        # the setpoints come from the same host: their largest arrival gap is this node's (or
        # the ASMC's) own stall, which tells a scheduling stall from a network one
        self.sp_arrivals = StreamLoss("setpoint", self.sp_period_ns, warmup=100)
        self.create_timer(0.5, self._diag_loss)

    def _diag_loss(self):
        self.diag.set(self.diag.level, self.diag.message, **self.odom_loss.values(),
                      setpoint_max_gap_ms=self.sp_arrivals.max_gap_s * 1e3)

    def _set_params(self, p):
        self.params = p
        self.loop = loops.InnerLoop(self.law, p, self.dt_s)

    # ---------------------------------------------------------------- inputs
    def on_attitude(self, data: bytes):
        q = interface
        try:
            t_ns, quat = read_quaternion(data)
            bad = (self.guard.header(q.ATTITUDE_SETPOINT, t_ns,
                                     read_frame_ids(data, QuaternionStamped), q.WORLD_FRAME)
                   or check_quaternion("quaternion", quat, self.guard.limits))
            if bad:
                return self._reject(q.ATTITUDE_SETPOINT, bad)
            eta_d = quaternion_euler_wxyz(*quat)
        except (struct.error, ValueError, UnicodeDecodeError) as exc:
            return self._reject(q.ATTITUDE_SETPOINT, str(exc))
        self.guard.accepted(q.ATTITUDE_SETPOINT, t_ns)
        self.join.put("attitude", t_ns, eta_d)
        self.sp_arrivals.update(t_ns)
        self._setpoint_in(t_ns)

    def on_thrust(self, data: bytes):
        q = interface
        try:
            t_ns, vec = read_vector3(data)
            bad = (self.guard.header(q.THRUST_SETPOINT, t_ns,
                                     read_frame_ids(data, Vector3Stamped), q.BODY_FRAME)
                   or check_thrust(vec[2], self.guard.limits))
        except (struct.error, ValueError, UnicodeDecodeError) as exc:
            return self._reject(q.THRUST_SETPOINT, str(exc))
        if bad:
            return self._reject(q.THRUST_SETPOINT, bad)
        self.guard.accepted(q.THRUST_SETPOINT, t_ns)
        self.join.put("thrust", t_ns, vec[2])
        self._setpoint_in(t_ns)

    def on_mass(self, data: bytes):
        try:
            m = read_float64(data)
        except (struct.error, ValueError) as exc:
            return self._reject(interface.MASS_ESTIMATE, str(exc))
        bad = check_mass("mass estimate", m)
        if bad:
            return self._reject(interface.MASS_ESTIMATE, bad)
        self.m_hat_kg = m

    def _setpoint_in(self, t_ns):
        join = self.join
        if not join.missing(t_ns, ("attitude", "thrust")):
            if self.latest_sp is None or t_ns >= self.latest_sp[0]:
                self.latest_sp = (t_ns, join.get("attitude", t_ns), join.get("thrust", t_ns))
            join.prune("attitude", t_ns)
            join.prune("thrust", t_ns)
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
        self.join.put("applied", t_ns, tuple(tq))
        if self.pending is not None and self.pending[0] == t_ns:
            self._try_step()

    def on_odom(self, data: bytes):
        q = interface
        try:
            t_ns, pos, quat, lin, ang = read_odometry(data)
            if not (self.mode == "lockstep" and t_ns == self.last_t_ns):
                bad = self.guard.odometry(data, t_ns, pos, quat, lin, ang)
                if bad:
                    return self._reject(q.ODOM, bad)
            eta = quaternion_euler_wxyz(*quat)
        except (struct.error, ValueError, UnicodeDecodeError) as exc:
            return self._reject(q.ODOM, str(exc))
        self.odom_loss.update(t_ns)
        if self.mode == "lockstep" and t_ns == self.last_t_ns:
            self.pub_wrench.publish(self.last_wrench)  # a re-sent tick: same answer, no 2nd step
            return
        self.guard.accepted(q.ODOM, t_ns)
        self.latest_odom_ns = t_ns
        self.odom_fields = (eta, lin)
        self.pending = (t_ns, eta, tuple(ang))
        self._try_step()

    # ---------------------------------------------------------------- step
    def _try_step(self):
        t_ns, eta, omega = self.pending
        healthy, cause = True, ""
        join = self.join
        if self.mode == "lockstep":
            need = loops.setpoint_tick(t_ns, self.sp_period_ns)
            sp = self.latest_sp
            if sp is None or sp[0] != need:
                live = sp is not None and sp[0] >= need - self.sp_period_ns
                if not join.missing(need, ("attitude", "thrust")):
                    sp = (need, join.get("attitude", need), join.get("thrust", need))
                elif self.fs.active and not live:
                    # in the failsafe, wait only for a stream that is back (it had the last
                    # outer tick): that is how it recovers; a silent one is not waited for
                    healthy, cause = False, f"no setpoint stamped t={need * 1e-9:.3f} s"
                else:
                    if self.wait_since is None:
                        self.wait_since = wall_s()
                    return  # wait for the setpoint of this outer tick (on_wait_check bounds it)
        else:
            sp = self.latest_sp
            if sp is None:
                return
            age_s = (self.get_clock().now().nanoseconds - sp[0]) * 1e-9
            if age_s > self.guard.failsafe.setpoint_timeout_s:
                healthy, cause = False, f"setpoints {age_s:.3f} s old"
        applied = None
        if self.loop.needs_applied(self.state):
            if self.mode == "lockstep":
                prev = loops.applied_tick(t_ns, self.period_ns)
                applied = join.get("applied", prev)
                if applied is None:
                    return  # wait for the torque applied over the period that ends at t
                join.prune("applied", prev)
            else:
                applied = self.latest_applied
        self.step_applied = applied
        self.pending = None
        self.wait_since = None
        self._control(t_ns, eta, omega, sp, healthy, cause)

    def on_wait_check(self):
        """lockstep, steady clock: a step that has waited too long for its setpoint goes on in
        the failsafe (sim time stands still while it waits, so this is wall time)."""
        waited = self.guard.lockstep_overdue(self.pending, self.wait_since, self.fs)
        if waited is None:
            return
        t_ns, eta, omega = self.pending
        need = loops.setpoint_tick(t_ns, self.sp_period_ns)
        self.pending = None
        self.wait_since = None
        self.step_applied = self.latest_applied if self.loop.uses_applied else None
        self._control(t_ns, eta, omega, self.latest_sp, False,
                      f"setpoints silent: none stamped t={need * 1e-9:.3f} s after "
                      f"{waited:.2f} s (wall)")

    def on_odom_watchdog(self):
        """realtime: odometry stale -> the failsafe's thrust, zero torque (no attitude left)."""
        if not self.fs.armed:
            return
        now = self.get_clock().now().nanoseconds
        fp = self.guard.failsafe
        if not failsafe.stale(now, self.latest_odom_ns, fp.odom_timeout_s):
            return
        self._transition(now, False, "odometry stale")
        _, _, _, thrust = failsafe.command(self.fs, self._failsafe_mass(), 0.0, None, fp,
                                           self.gravity_m_s2)
        self.fs_steps += 1
        self.last_wrench = self.w_wrench.pack(now, 0.0, 0.0, float(thrust), 0.0, 0.0, 0.0)
        self.pub_wrench.publish(self.last_wrench)

    def _failsafe_mass(self):
        if self.m_hat_kg is not None:
            return self.m_hat_kg
        thrust = self.latest_sp[2] if self.latest_sp is not None else 0.0
        return max(thrust / self.gravity_m_s2, 1e-3)

    def _control(self, t_ns, eta, omega, sp, healthy, cause):
        self._transition(t_ns, healthy, cause)
        if not self.fs.active:
            self.pacer.reset()
        elif self.mode == "lockstep" and t_ns % self.sp_period_ns == 0:
            self.pacer.pace(t_ns)
        if self.fs.active:
            eta_last, lin = self.odom_fields
            vz = float(body_to_world(eta_last, lin)[2])
            yaw = sp[1][2] if sp is not None else 0.0
            roll, pitch, yaw, thrust = failsafe.command(self.fs, self._failsafe_mass(), yaw, vz,
                                                        self.guard.failsafe, self.gravity_m_s2)
            self.fs_steps += 1
            sp = (t_ns, (roll, pitch, yaw), thrust)
        self._step(t_ns, eta, omega, sp)

    def _step(self, t_ns, eta, omega, sp):
        out, new = self.loop.step(self.state, sp[1], eta, omega, self.step_applied)
        tau = out.tau_nm
        if not all_finite(float(sp[2]), *(float(v) for v in tau)):
            # never publish a non-finite command: keep the last good state and answer again
            self._reject("wrench_cmd (own output)", "not finite: the last good wrench is sent")
            vals = self.last_wrench_vals
            if vals is not None:
                self.last_t_ns = t_ns
                self.last_wrench = self.w_wrench.pack(t_ns, 0.0, 0.0, *vals)
                self.pub_wrench.publish(self.last_wrench)
            return
        self.state = new
        self.steps += 1
        self.saturated += bool(out.saturated)
        self.last_t_ns = t_ns
        tau = out.tau_nm
        self.last_wrench_vals = (float(sp[2]), float(tau[0]), float(tau[1]), float(tau[2]))
        self.last_wrench = self.w_wrench.pack(t_ns, 0.0, 0.0, *self.last_wrench_vals)
        self.pub_wrench.publish(self.last_wrench)  # first: the simulator waits for it
        d, r = controllers.attitude_telemetry(self.law, out)
        if t_ns % self.sp_period_ns == 0:
            publish_if_heard(self.pub_eso, self.w_vec.pack(t_ns, float(d[0]), float(d[1]),
                                                           float(d[2])))
            publish_if_heard(self.pub_rate, self.w_vec.pack(t_ns, float(r[0]), float(r[1]),
                                                            float(r[2])))
        self.last_eso = d

    def _diagnostics(self):
        """/diagnostics, 1 Hz (wall): rates, data ages, counters, ESO state, failsafe state."""
        lockstep = self.mode == "lockstep"
        now = (self.latest_odom_ns or 0) if lockstep else self.get_clock().now().nanoseconds
        age = lambda t: (now - t) * 1e-9 if t is not None else -1.0  # noqa: E731
        eso = self.last_eso
        v = {"steps": self.steps, "failsafe_steps": self.fs_steps,
             "saturated_steps": self.saturated,
             "odom_age_s": age(self.latest_odom_ns),
             "setpoint_age_s": age(self.latest_sp[0] if self.latest_sp else None),
             "mass_estimate_kg": self.m_hat_kg if self.m_hat_kg is not None else -1.0,
             "eso_disturbance": str(tuple(round(float(d), 4) for d in eso)),
             **self.rate.values(self.steps, now),
             **self.guard.rejections.values(), **failsafe.values(self.fs, now * 1e-9)}
        if self.fs.active:
            return diagnostics.ERROR, f"failsafe {self.fs.mode}: {self.fs.cause}", v
        if not self.fs.armed:
            return diagnostics.OK, "waiting for odom and setpoints", v
        return diagnostics.OK, "tracking", v


main = main_for(AdrcAttitudeNode)

if __name__ == "__main__":
    main()
