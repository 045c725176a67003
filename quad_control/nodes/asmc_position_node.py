"""asmc_position_node: the outer loop as a ROS 2 node; by default the ASMC with online mass
estimate, any registered position controller with ``controller`` (quad_control.core.controllers).

The per-tick rules (inputs joined by stamp, the payload feed-forward, the step, what the
telemetry reports) are quad_control.core.loops', shared with the in-process runner and
replay-check; this node decodes, joins, steps and encodes.

Takes ``odom`` (in lockstep with our vehicles the launcher remaps it to ``odom_outer``, the same
odometry at the outer ticks only) and ``reference``; publishes ``attitude_setpoint`` +
``thrust_setpoint`` (same stamp), ``mass_estimate`` / ``inertia_estimate`` and telemetry (sliding
surface, Delta_1_hat, tracking error). Parameters: ``controller`` (default ``asmc``), the fields
of that law's Params (:class:`quad_control.core.asmc.AsmcParams`) plus ``rate_hz`` and ``mode``.

lockstep: computes when the odometry stamped at an outer tick (a multiple of 1/rate_hz) and the
reference stamped at that same time are both in; a re-sent odometry gets the same answer again.
realtime: a timer at ``rate_hz`` computes from the latest odometry and reference.

Every message is validated first (quad_common.validate; ``validation.*`` parameters): a bad
one is rejected, counted and reported, and the last good state kept. Failsafe
(quad_control.core.failsafe; ``failsafe.*`` parameters): in lockstep, once armed, a step whose
reference has not come within ``failsafe.lockstep_wait_s`` of wall time goes on without it; in
realtime, odometry older than ``failsafe.odom_timeout_s`` or a reference older than
``failsafe.setpoint_timeout_s`` does the same. The setpoints are then the failsafe's (level, hover
thrust from m_hat, then descend) until ``failsafe.recover_samples`` consecutive steps have fresh,
valid inputs again; m_hat and Delta_1_hat are frozen meanwhile.

``feedforward_payload``: a cargo drone knows what its gripper holds. The node then takes the
vehicle's report of its total mass (``payload/inertia``, ``inertia.m``) and, on each outer tick,
steps m_hat by the change since the previous tick before it computes
(quad_control.core.loops.outer_feedforward), as the in-process loop does. lockstep: the tick
waits for ``payload/inertia`` stamped t; realtime: the latest is used.
"""

from __future__ import annotations

import struct

from geometry_msgs.msg import InertiaStamped, QuaternionStamped, Vector3Stamped
from nav_msgs.msg import Odometry
from std_msgs.msg import Float64
from trajectory_msgs.msg import MultiDOFJointTrajectory

from quad_common.frames import quaternion_from_euler
from quad_common.params import ParamError
from quad_common.ros import diagnostics, interface
from quad_common.ros.convert import (
    StampedWriter,
    all_finite,
    float64_cdr,
    odometry_state,
    peek_stamp_ns,
    read_frame_ids,
    read_odometry,
    read_reference,
)
from quad_common.ros.guard import steady_timer, wall_s
from quad_common.ros.params import declare_simple
from quad_common.ros.runtime import main_for, publish_if_heard
from quad_common.timegrid import period_ns
from quad_common.validate import check_reference
from quad_control.core import controllers, failsafe, loops
from quad_control.nodes.base import ControllerNode


class AsmcPositionNode(ControllerNode):
    NODE_NAME = "asmc_position_node"
    KIND = "position"

    def __init__(self, **node_kwargs):
        super().__init__(controllers.POSITION, "asmc", **node_kwargs)
        name = self.law.name
        rate = declare_simple(self, "rate_hz", 100.0, 0.1, 10000.0, "Hz", "outer-loop rate")
        self.feedforward = declare_simple(self, "feedforward_payload", False,
                                          doc="step m_hat by the mass change reported on "
                                              "payload/inertia (a known payload event)")
        if self.feedforward and self.law.feedforward_mass_change is None:
            raise ParamError(f"feedforward_payload: the {name} position controller takes no "
                             "payload feed-forward")
        self.period_ns = period_ns(rate, "rate_hz")
        self.dt_s = self.period_ns * 1e-9
        self.outer = loops.outer_initial(self.law, self.params)
        self.last_yaw = 0.0  # the last commanded yaw: the failsafe holds it
        self.latest_ref_ns = None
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
        self.diag = diagnostics.Diagnostics(self, collect=self._diagnostics)
        # raw: messages in and out are CDR bytes (quad_common.ros.convert, "CDR fast path");
        # the odometry stamp is peeked first, and only outer-tick odometry is decoded
        self.create_subscription(Odometry, q.ODOM, self.on_odom_raw, cq, raw=True)
        self.create_subscription(MultiDOFJointTrajectory, q.REFERENCE, self.on_reference,
                                 cq, raw=True)
        if self.feedforward:
            self.create_subscription(InertiaStamped, q.PAYLOAD_INERTIA, self.on_payload,
                                     q.TELEMETRY_QOS)
        # lockstep: references and (feedforward_payload) the reported total mass, by stamp
        self.join = loops.StampJoin("reference", "payload_mass")
        self.needs = loops.outer_needs(self.feedforward)
        self.latest_mass = None
        self.latest_ref = None
        self.latest_odom = None
        self.pending = None  # (t_ns, state) waiting for its reference
        self.last_t_ns = None
        self.resend = None  # answers a re-sent tick with the last setpoints
        self.last_error_m = 0.0
        self.last_delta = (0.0, 0.0, 0.0)  # the force-disturbance estimate after the last step
        self.w_att = StampedWriter(q.WORLD_FRAME, 4)
        self.w_thr = StampedWriter(q.BODY_FRAME, 3)
        self.w_vec = StampedWriter(q.WORLD_FRAME, 3)
        self.w_inertia = StampedWriter(q.BODY_FRAME, 10)
        if self.mode == "realtime":
            self.create_timer(self.dt_s, self.on_timer)
        else:
            steady_timer(self, 0.02, self.on_wait_check)
        self.diag.set(diagnostics.OK, "waiting for odom and reference")

    def on_odom_raw(self, data: bytes):
        q = interface
        try:
            if self.mode == "lockstep" and peek_stamp_ns(data) % self.period_ns:
                return  # between outer ticks: the ASMC does not need this one
            t_ns, pos, quat, lin, ang = read_odometry(data)
            bad = self.guard.odometry(data, t_ns, pos, quat, lin, ang)
            if bad:
                return self._reject(q.ODOM, bad)
            meas = odometry_state(pos, quat, lin, ang)
        except (struct.error, ValueError, UnicodeDecodeError) as exc:
            return self._reject(q.ODOM, str(exc))
        if not all_finite(*meas[0], *meas[1]):
            return self._reject(q.ODOM, "non-finite position or velocity")
        self.guard.accepted(q.ODOM, t_ns)
        self.latest_odom = (t_ns, meas)
        if self.mode != "lockstep" or t_ns % self.period_ns:
            return
        if t_ns == self.last_t_ns and self.resend is not None:  # a re-sent tick: answer again,
            return self.resend()  # do not step twice
        self.pending = (t_ns, meas)
        self._try_step()

    def on_reference(self, data: bytes):
        q = interface
        try:
            t_ns, ref = read_reference(data)
            frame = read_frame_ids(data, MultiDOFJointTrajectory)
        except (struct.error, ValueError, UnicodeDecodeError) as exc:
            return self._reject(q.REFERENCE, str(exc))
        # lockstep: references come ahead and are re-sent with a re-sent /clock tick, so only
        # one older than the last step computed counts as going backwards
        lockstep = self.mode == "lockstep"
        bad = (self.guard.header(q.REFERENCE, t_ns, frame, q.WORLD_FRAME,
                                 floor_ns=self.last_t_ns if lockstep else None,
                                 monotonic=not lockstep)
               or check_reference(ref.pos_m, ref.vel_m_s, ref.acc_m_s2, ref.yaw_rad,
                                  ref.yaw_rate_rad_s, self.guard.limits))
        if bad:
            return self._reject(q.REFERENCE, bad)
        self.guard.accepted(q.REFERENCE, t_ns)
        self.latest_ref = ref
        self.latest_ref_ns = t_ns
        if lockstep:
            self.join.put("reference", t_ns, ref)
            self._try_step()

    def on_payload(self, msg):
        m = msg.inertia.m
        if not all_finite(m) or m <= 0.0:
            return self._reject("payload/inertia", f"mass {m!r} kg is not finite and > 0")
        t_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        self.latest_mass = m
        if self.mode == "lockstep":
            self.join.put("payload_mass", t_ns, m)
            self._try_step()

    def _feed_forward(self, mass):
        self.outer = loops.outer_feedforward(self.law, self.params, self.outer, mass)

    def _try_step(self):
        if self.pending is None:
            return
        t_ns, meas = self.pending
        join = self.join
        ref = join.get("reference", t_ns)
        if ref is None and not self.fs.active:
            if self.wait_since is None:
                self.wait_since = wall_s()
            return  # wait for it (on_wait_check bounds the wait once the failsafe is armed)
        if self.feedforward:
            mass = join.get("payload_mass", t_ns)
            if mass is None and not self.fs.active:
                return  # wait for the vehicle's payload report of this tick
            join.prune("payload_mass", t_ns + 1)
            if mass is not None:
                self._feed_forward(mass)
        self.pending = None
        self.wait_since = None
        join.prune("reference", t_ns)
        self._control(t_ns, ref, meas, ref is not None,
                      f"no reference stamped t={t_ns * 1e-9:.3f} s")

    def on_wait_check(self):
        """lockstep, steady clock: a step that has waited too long for its reference goes on
        in the failsafe (sim time stands still while it waits, so this is wall time)."""
        waited = self.guard.lockstep_overdue(self.pending, self.wait_since, self.fs)
        if waited is None:
            return
        t_ns, meas = self.pending
        self.pending = None
        self.wait_since = None
        self._control(t_ns, None, meas, False,
                      f"reference silent: none stamped t={t_ns * 1e-9:.3f} s after "
                      f"{waited:.2f} s (wall)")

    def on_timer(self):
        if self.latest_odom is None or self.latest_ref is None:
            return
        if self.feedforward and self.latest_mass is not None:
            self._feed_forward(self.latest_mass)
        now = self.get_clock().now().nanoseconds
        fp = self.guard.failsafe
        odom_stale = failsafe.stale(now, self.latest_odom[0], fp.odom_timeout_s)
        ref_stale = failsafe.stale(now, self.latest_ref_ns, fp.setpoint_timeout_s)
        cause = ", ".join(
            f"{what} {(now - t) * 1e-9:.3f} s old" for what, t, st in (
                ("odometry", self.latest_odom[0], odom_stale),
                ("reference", self.latest_ref_ns, ref_stale)) if st)
        self._control(now, None if ref_stale else self.latest_ref,
                      None if odom_stale else self.latest_odom[1], not cause, cause)

    def _control(self, t_ns, ref, meas, healthy, cause):
        """The failsafe state machine, then the nominal step or the failsafe's setpoints."""
        self._transition(t_ns, healthy, cause)
        if self.fs.active:
            if self.mode == "lockstep":
                self.pacer.pace(t_ns)
            self._failsafe_step(t_ns, meas)
        else:
            self.pacer.reset()
            self._step(t_ns, ref, meas)

    def _failsafe_step(self, t_ns, meas):
        """Level attitude, the last commanded yaw, hover thrust from m_hat, then descend."""
        vz = float(meas[1][2]) if meas is not None else None
        m_hat = float(self.law.mass_estimate_kg(self.outer.law, self.params))
        roll, pitch, yaw, thrust = failsafe.command(
            self.fs, m_hat, self.last_yaw, vz, self.guard.failsafe,
            self.law.gravity_m_s2(self.params))
        self.fs_steps += 1
        self.last_t_ns = t_ns
        last = (t_ns, roll, pitch, yaw, thrust)
        self.resend = lambda: self._publish_setpoints(*last)
        self.resend()
        publish_if_heard(self.pub_mass, float64_cdr(m_hat))
        publish_if_heard(self.pub_inertia, self.w_inertia.pack(t_ns, m_hat, *(0.0,) * 9))

    def _step(self, t_ns, ref, meas):
        law = self.law
        out, used, new = loops.outer_step(law, self.params, self.outer, ref, meas[0], meas[1],
                                          self.dt_s)
        s_vec, delta = controllers.position_telemetry(law, out, new.law, self.params)
        if not all_finite(out.roll_rad, out.pitch_rad, out.yaw_rad, out.thrust_n,
                          law.mass_estimate_kg(new.law, self.params), *delta):
            # never publish a non-finite command: keep the last good state, fail safe
            self._transition(t_ns, False, "controller output not finite")
            return self._failsafe_step(t_ns, meas)
        self.outer = new
        self.last_delta = delta
        self.steps += 1
        self.saturated += bool(out.saturated)
        self.last_yaw = float(out.yaw_rad)
        self.last_t_ns = t_ns
        error = loops.tracking_error(ref, meas[0])
        last = (t_ns, out, used, error)
        self.resend = lambda: self._publish(*last)
        self._publish(*last)
        self.last_error_m = sum(e * e for e in error) ** 0.5

    def _diagnostics(self):
        """/diagnostics, 1 Hz (wall): rates, data ages, counters, m_hat, failsafe state."""
        lockstep = self.mode == "lockstep"
        now = (self.latest_odom[0] if self.latest_odom else 0) if lockstep else \
            self.get_clock().now().nanoseconds
        age = lambda t: (now - t) * 1e-9 if t is not None else -1.0  # noqa: E731
        v = {"steps": self.steps, "failsafe_steps": self.fs_steps,
             "saturated_steps": self.saturated,
             "odom_age_s": age(self.latest_odom[0] if self.latest_odom else None),
             "reference_age_s": age(self.latest_ref_ns),
             "mass_estimate_kg": float(self.law.mass_estimate_kg(self.outer.law, self.params)),
             "disturbance_estimate_n": str(tuple(round(float(d), 4) for d in self.last_delta)),
             "error_norm_m": self.last_error_m,
             **self.rate.values(self.steps + self.fs_steps, now),
             **self.guard.rejections.values(), **failsafe.values(self.fs, now * 1e-9)}
        if self.fs.active:
            return diagnostics.ERROR, f"failsafe {self.fs.mode}: {self.fs.cause}", v
        if not self.fs.armed:
            return diagnostics.OK, "waiting for odom and reference", v
        return diagnostics.OK, "tracking", v

    def _publish_setpoints(self, t_ns, roll, pitch, yaw, thrust):
        w, x, y, z = quaternion_from_euler(roll, pitch, yaw)
        self.pub_att.publish(self.w_att.pack(t_ns, x, y, z, w))
        self.pub_thr.publish(self.w_thr.pack(t_ns, 0.0, 0.0, float(thrust)))

    def _publish(self, t_ns, out, used, error):
        """The setpoints first (the attitude loop waits for them), then telemetry: the mass
        estimate and the disturbance estimate of the state the step used."""
        self._publish_setpoints(t_ns, out.roll_rad, out.pitch_rad, out.yaw_rad, out.thrust_n)
        m_hat = float(self.law.mass_estimate_kg(used, self.params))
        publish_if_heard(self.pub_mass, float64_cdr(m_hat))
        publish_if_heard(self.pub_inertia, self.w_inertia.pack(t_ns, m_hat, *(0.0,) * 9))
        vec = self.w_vec
        s_vec, delta = controllers.position_telemetry(self.law, out, used, self.params)
        for pub, v in ((self.pub_s, s_vec), (self.pub_delta, delta), (self.pub_err, error)):
            publish_if_heard(pub, vec.pack(t_ns, float(v[0]), float(v[1]), float(v[2])))


main = main_for(AsmcPositionNode)

if __name__ == "__main__":
    main()
