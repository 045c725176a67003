"""quad_sim_node: the simulated vehicle as a ROS 2 node (thin wrapper of quad_sim_node.core).

Publishes odometry (inner-loop rate; the same messages at outer ticks on ``odom_outer`` too), /clock
and telemetry (outer-loop rate) and payload events;
takes ``wrench_cmd``. Two modes (docs/interfaces.md, "Time"):

* ``lockstep`` (simulation default): the node owns time. At each inner tick t_k it publishes
  /clock (on outer ticks) and ``odom`` stamped t_k, then waits for the ``wrench_cmd`` stamped t_k;
  only then does it integrate to t_{k+1}. A missing answer is re-sent after ``resend_after_s``;
  after ``step_timeout_s`` the node exits with code 3 naming the missing topic.
* ``realtime``: a wall-clock timer at the inner rate integrates with the latest wrench and stamps
  with the wall clock, as a real vehicle would; it starts on the first wrench received. A tick
  the timer skipped is integrated at the next one (the wrench held), so odometry stamped t is the
  state at t.

``wrench_cmd`` is validated (quad_common.validate: finite, thrust in range, torques bounded,
frame ``base_link``, stamps not going backwards); a bad one is rejected, counted and reported and
the last good command kept. ``payload/command`` (std_msgs/Float64, kg: + pick up, - release)
changes the payload at the next physics step unless the total mass would be <= 0, below the empty
vehicle's, or above the maximum take-off mass: then it is refused and reported (log, /diagnostics)
and the flight goes on. Accepted changes are announced on ``payload/event`` like the scenario's.
"""

from __future__ import annotations

import struct
import time

from geometry_msgs.msg import InertiaStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, String

from quad_common.frames import quaternion_from_euler, world_to_body
from quad_common.ros import diagnostics, interface
from quad_common.ros.convert import (
    OdometryWriter,
    StampedWriter,
    clock_cdr,
    float64_cdr,
    read_float64,
    read_frame_ids,
    read_wrench,
)
from quad_common.ros.guard import InputGuard
from quad_common.ros.loss import StreamLoss
from quad_common.ros.params import declare_simple
from quad_common.ros.runtime import NodeExit, main_for, publish_if_heard
from quad_common.timegrid import snap_period_ns
from quad_common.validate import check_wrench, payload_change_error
from quad_sim_node.core import plant, world
from quad_sim_node.core.sensors import SensorModel


class QuadSimNode(Node):
    NODE_NAME = "quad_sim_node"

    def __init__(self, **node_kwargs):
        # node_kwargs (context, namespace, parameter_overrides): composition in one process
        super().__init__(self.NODE_NAME, **node_kwargs)
        # --- parameters
        path = declare_simple(self, "scenario", "paper", doc="scenario file or name")
        self.mode = declare_simple(self, "mode", "lockstep", doc="time mode",
                                   choices=("lockstep", "realtime"))
        dur = declare_simple(self, "duration_s", 0.0, 0.0, 1e5, "s",
                             "stop after this (0: the scenario's duration)")
        self.expected_odom_subs = declare_simple(
            self, "expected_odom_subscribers", 2, 0, 100,
            doc="lockstep starts once this many listen to odom and odom_outer together")
        self.expected_clock_subs = declare_simple(self, "expected_clock_subscribers", 1, 0, 100,
                                                  doc="lockstep starts once this many listen")
        self.start_timeout_s = declare_simple(self, "start_timeout_s", 60.0, 0.1, 3600.0, "s",
                                              "give up if the graph is not up by then")
        self.step_timeout_s = declare_simple(self, "step_timeout_s", 10.0, 0.01, 3600.0, "s",
                                             "lockstep: exit 3 if a step gets no wrench_cmd")
        clock_hz = declare_simple(self, "clock_rate_hz", 20.0, 0.1, 100000.0, "Hz",
                                  "lockstep: /clock rate (every subscriber costs each tick)")
        self.start_delay_s = declare_simple(self, "start_delay_s", 0.5, 0.0, 60.0, "s",
                                            "lockstep: wait this long after the graph is up "
                                            "(discovery settles) before the first tick")
        self.ready_wall = None
        self.resend_after_s = declare_simple(self, "resend_after_s", 0.5, 0.001, 60.0, "s",
                                             "lockstep: re-send the tick after this")
        self.applied_every_tick = declare_simple(
            self, "applied_every_tick", False,
            doc="publish wrench_applied at every odometry tick (for an ESO fed the applied "
                "torque), not only on outer ticks")
        sc = world.load(path)
        self.sc = sc
        self.veh = sc.vehicle
        r = sc.rates
        self.h_ns = r.physics_ns
        self.h_s = r.physics_s
        self.div_in = r.inner_div
        self.inner_ns = r.inner_ns
        self.outer_ns = r.outer_ns
        self.clock_ns = snap_period_ns(clock_hz, self.inner_ns)
        self.duration_ns = int(round((dur or sc.duration_s) * 1e9))
        self.events = [(int(round(e.t_s * r.physics_hz)), e) for e in sc.events]
        self.ev_i = 0
        self.ps = plant.initial_state(self.veh, sc.payload.initial_kg, sc.payload.offset_b_m)
        self.physics = self.make_physics()
        self.k = 0
        self.cmd = (0.0, (0.0, 0.0, 0.0))
        self.applied = None
        self.applied_mean = None  # (T, tau) averaged over the last inner period
        self.sensor = SensorModel(sc.sensors, r.physics_hz)
        self.sensor.push(self.ps.x)
        self.meas = None  # (t_ns, measured 12-state) of the tick being published
        self.done = False
        self.started = False
        self.waiting_ns = None
        self.tick_wall = 0.0
        self.sent_wall = 0.0
        self.rejected = 0
        self.saturated_steps = 0
        self.t0_wall = time.monotonic()
        # realtime: the stamp grid, and the wrench_cmd answers missed (quad_common.ros.loss)
        self.rt_t0_ns = None
        self.rt_tick = None
        self.skipped_ticks = 0
        self.slipped_ticks = 0  # realtime: inner periods not integrated (stalls beyond catch-up)
        self.rt_prev_now = None
        self.rt_ticks = 0
        self.max_tick_gap_s = 0.0  # the largest gap between two ticks: the vehicle's own stall
        self.wrench_loss = StreamLoss("wrench_cmd", self.inner_ns)
        self.guard = InputGuard(self)
        self.payload_commands = []  # accepted, applied at the next physics step
        self.payload_accepted = 0
        self.payload_refused = 0
        self.last_refusal = ""
        self.steps = 0
        self.rate = diagnostics.RateMeter()
        # --- publishers
        q = interface
        cq = q.control_qos(self.mode)  # lockstep: reliable, deep; realtime: best effort, 1
        self.pub_odom = self.create_publisher(Odometry, q.ODOM, cq)
        # the outer-loop controller needs one odometry message in inner_hz/outer_hz: on this
        # topic it is not woken for the others (docs/interfaces.md, "odom_outer")
        self.pub_odom_outer = self.create_publisher(Odometry, q.ODOM_OUTER, cq)
        self.pub_clock = self.create_publisher(Clock, q.CLOCK, q.CLOCK_QOS) \
            if self.mode == "lockstep" else None
        self.pub_truth = self.create_publisher(Odometry, q.GROUND_TRUTH, q.TELEMETRY_QOS)
        self.pub_applied = self.create_publisher(WrenchStamped, q.WRENCH_APPLIED, q.TELEMETRY_QOS)
        self.pub_mass = self.create_publisher(Float64, q.PAYLOAD_MASS, q.TELEMETRY_QOS)
        self.pub_inertia = self.create_publisher(InertiaStamped, q.PAYLOAD_INERTIA,
                                                 q.TELEMETRY_QOS)
        self.pub_event = self.create_publisher(String, q.PAYLOAD_EVENT, q.EVENT_QOS)
        self.diag = diagnostics.Diagnostics(self, collect=self._diagnostics)
        # --- subscriptions
        # raw: messages in and out are CDR bytes (quad_common.ros.convert, "CDR fast path")
        self.create_subscription(WrenchStamped, q.WRENCH_CMD, self.on_wrench, cq,
                                 raw=True)
        # reliable, volatile: any reliable publisher (``ros2 topic pub`` too) matches
        self.create_subscription(Float64, q.PAYLOAD_COMMAND, self.on_payload_command,
                                 q.CONTROL_QOS, raw=True)
        self.w_odom = OdometryWriter(q.WORLD_FRAME, q.BODY_FRAME)
        self.w_applied = StampedWriter(q.BODY_FRAME, 6)
        self.w_inertia = StampedWriter(q.BODY_FRAME, 10)
        if self.mode == "lockstep":
            self.watchdog = self.create_timer(0.02, self.on_watchdog)
        else:
            # start the tick timer on an outer-tick boundary of the wall clock, so that its
            # ticks fall on the stamp grid of _realtime_stamp (late by their latency, never early)
            now = time.time_ns()
            time.sleep(((self.outer_ns - now % self.outer_ns) % self.outer_ns) * 1e-9)
            self.timer = self.create_timer(self.inner_ns * 1e-9, self.on_realtime_tick)
        self._apply_events()
        self.get_logger().info(
            f"{sc.name}: {self.mode}, physics {r.physics_hz} Hz, odom {r.inner_hz} Hz, "
            f"{self.duration_ns * 1e-9:g} s")

    # ---------------------------------------------------------------- physics
    def make_physics(self):
        """The physics backend: ``step(state, thrust, tau, dt, vehicle, disturbances)`` and
        ``change_payload(state, vehicle, delta_kg, offset)`` over PlantState. Default: our RK4
        plant; ``quad_sim_node.mujoco_node`` returns MuJoCo's (quad_sim_node.core.mujoco_plant)."""
        return plant

    def _apply_events(self):
        while self.ev_i < len(self.events) and self.events[self.ev_i][0] <= self.k:
            ev = self.events[self.ev_i][1]
            self.ps = self.physics.change_payload(self.ps, self.veh, ev.delta_kg, ev.offset_b_m)
            self.ev_i += 1
            m = self.ps.mass_kg(self.veh)
            what = "pick-up" if ev.delta_kg > 0 else "release"
            self.pub_event.publish(String(data=(
                f"t={self.k * self.h_s:.3f} s {what} {abs(ev.delta_kg):g} kg: total {m:g} kg")))
            self.get_logger().info(f"payload {what} {abs(ev.delta_kg):g} kg -> {m:g} kg")

    def on_payload_command(self, data: bytes):
        """A runtime pick-up (+kg) or release (-kg): refused if the mass would leave
        (0, max take-off mass] or drop below the empty vehicle's; else applied at the next
        physics step."""
        try:
            delta = read_float64(data)
        except (struct.error, ValueError) as exc:
            return self.guard.reject(interface.PAYLOAD_COMMAND, str(exc))
        carried = self.ps.payload_kg + sum(self.payload_commands)
        why = payload_change_error(carried, delta, self.veh.mass_kg, self.veh.max_takeoff_mass_kg)
        if why:
            self.payload_refused += 1
            self.last_refusal = f"{delta:+g} kg refused: {why}"
            self.get_logger().error(f"payload/command {self.last_refusal}; the flight goes on")
            return
        self.payload_commands.append(delta)

    def _apply_commands(self):
        for delta in self.payload_commands:
            self.ps = plant.change_payload(self.ps, self.veh, delta,
                                           self.sc.payload.offset_b_m)
            self.payload_accepted += 1
            m = self.ps.mass_kg(self.veh)
            what = "pick-up" if delta > 0 else "release"
            self.pub_event.publish(String(data=(
                f"t={self.k * self.h_s:.3f} s {what} {abs(delta):g} kg: total {m:g} kg "
                "(payload/command)")))
            self.get_logger().info(f"payload/command {what} {abs(delta):g} kg -> {m:g} kg")
        self.payload_commands = []

    def _diagnostics(self):
        """/diagnostics, 1 Hz (wall): rates, counters, the true mass, payload commands."""
        t_ns = self.k * self.h_ns
        age = (time.monotonic() - self.tick_wall) if self.started and not self.done else 0.0
        v = {"sim_time_s": t_ns * 1e-9, "inner_steps": self.steps,
             "saturated_ticks": self.saturated_steps, "mass_kg": self.ps.mass_kg(self.veh),
             "wrench_wait_s": age, "payload_commands_accepted": self.payload_accepted,
             "payload_commands_refused": self.payload_refused,
             "last_payload_refusal": self.last_refusal or "-",
             **self.rate.values(self.steps, t_ns), **self.guard.rejections.values()}
        v["rejected_wrench"] = self.guard.rejections.by_topic.get(interface.WRENCH_CMD, 0)
        if self.done:
            return diagnostics.OK, "finished", v
        if not self.started:
            return diagnostics.OK, "waiting for the graph", v
        if self.last_refusal:
            return diagnostics.WARN, f"running; payload/command {self.last_refusal}", v
        return diagnostics.OK, "running", v

    def _advance(self):
        if self.payload_commands:
            self._apply_commands()
        self.steps += 1
        thrust, tau = self.cmd
        acc = [0.0, 0.0, 0.0, 0.0]
        for _ in range(self.div_in):
            self.ps, self.applied = self.physics.step(self.ps, thrust, tau, self.h_s, self.veh,
                                                      self.sc.disturbances)
            self.sensor.push(self.ps.x)
            a = self.applied
            acc = [acc[0] + a.thrust_n, acc[1] + a.tau_nm[0], acc[2] + a.tau_nm[1],
                   acc[3] + a.tau_nm[2]]
            self.k += 1
            self._apply_events()  # events due at the new step, before anything sees it
        self.applied_mean = tuple(v / self.div_in for v in acc)
        if self.applied.saturated:
            self.saturated_steps += 1

    # ---------------------------------------------------------------- output
    def _measure(self, t_ns: int):
        """The odometry content of tick t_ns through the sensor model, drawn once per tick (a
        re-sent tick repeats it)."""
        if self.meas is None or self.meas[0] != t_ns:
            self.meas = (t_ns, self.sensor.measure())
        return self.meas[1]

    def _publish_tick(self, t_ns: int):
        """odom (the ADRC and the ASMC wait for it), then /clock and telemetry."""
        x = self._measure(t_ns)
        eta = x[6:9]
        odom = self.w_odom.pack(
            t_ns, x[0:3], quaternion_from_euler(*eta), world_to_body(eta, x[3:6]), x[9:12])
        self.pub_odom.publish(odom)
        outer = t_ns % self.outer_ns == 0
        if outer:
            self.pub_odom_outer.publish(odom)
        if self.pub_clock is not None and (t_ns % self.clock_ns == 0 or self.done):
            self.pub_clock.publish(clock_cdr(t_ns))
        if outer:
            self._publish_telemetry(t_ns)

    def _publish_telemetry(self, t_ns):
        mass = self.ps.mass_kg(self.veh)
        publish_if_heard(self.pub_mass, float64_cdr(mass))
        ixx, iyy, izz, ixy, ixz, iyz = (float(v) for v in self.ps.inertia)
        off = self.ps.payload_offset_b_m
        k = self.ps.payload_kg / mass if mass > 0 else 0.0
        publish_if_heard(self.pub_inertia, self.w_inertia.pack(
            t_ns, mass, k * off[0], k * off[1], k * off[2], ixx, ixy, ixz, iyy, iyz, izz))
        if self.mode != "lockstep":  # lockstep: on_wrench publishes it, once the command is in
            self._publish_applied(t_ns - self.inner_ns)
        # the controllers may see a sensor model (odom): the truth, for the metrics
        x = self.ps.x
        eta = x[6:9]
        publish_if_heard(self.pub_truth, self.w_odom.pack(
            t_ns, x[0:3], quaternion_from_euler(*eta), world_to_body(eta, x[3:6]), x[9:12]))

    def _publish_applied(self, t_ns):
        """wrench_applied stamped t: the mean wrench the actuators applied over the inner period
        from t on, i.e. the answer to the wrench_cmd stamped t (for ideal actuators the command
        itself); lockstep publishes it as soon as the period is integrated, before the next odom.
        """
        if self.applied_mean is None or t_ns < 0:
            return
        mean = tuple(float(v) for v in self.applied_mean)
        publish_if_heard(self.pub_applied, self.w_applied.pack(t_ns, 0.0, 0.0, *mean))

    def _send_tick(self):
        self.waiting_ns = self.k * self.h_ns
        self.sent_wall = time.monotonic()
        self._publish_tick(self.waiting_ns)

    # ---------------------------------------------------------------- lockstep
    def _odom_subscribers(self):
        return (self.count_subscribers(self.pub_odom.topic_name)
                + self.count_subscribers(self.pub_odom_outer.topic_name))

    def _graph_ready(self):
        return (self._odom_subscribers() >= self.expected_odom_subs
                and self.count_subscribers(interface.CLOCK) >= self.expected_clock_subs
                and self.count_publishers(interface.resolve(self.get_namespace(),
                                                            interface.WRENCH_CMD)) >= 1)

    def on_watchdog(self):
        now = time.monotonic()
        if self.done:
            return
        if not self.started:
            if self.ready_wall is None and self._graph_ready():
                self.ready_wall = now  # every reader is discovered; let the writers match too
            if self.ready_wall is not None and now - self.ready_wall >= self.start_delay_s:
                self.started = True
                self.tick_wall = now
                self.get_logger().info("graph is up: lockstep starts")
                self.diag.set(diagnostics.OK, "running")
                self._send_tick()
            elif now - self.t0_wall > self.start_timeout_s:
                wrench = interface.resolve(self.get_namespace(), interface.WRENCH_CMD)
                raise NodeExit(3, f"graph not up after {self.start_timeout_s:g} s: odom and "
                               f"odom_outer have {self._odom_subscribers()} of "
                               f"{self.expected_odom_subs} subscribers, /clock "
                               f"{self.count_subscribers(interface.CLOCK)} of "
                               f"{self.expected_clock_subs}, {wrench} "
                               f"{self.count_publishers(wrench)} publishers")
            return
        if now - self.tick_wall > self.step_timeout_s:
            raise NodeExit(3, f"lockstep step timeout: no wrench_cmd stamped "
                           f"t={self.waiting_ns * 1e-9:.3f} s within {self.step_timeout_s:g} s "
                           "(adrc_attitude_node, or what it waits for, is not answering)")
        if now - self.sent_wall > self.resend_after_s:
            self.sent_wall = now
            self._publish_tick(self.waiting_ns)

    def on_wrench(self, data: bytes):
        q = interface
        try:
            t_ns, f, tq = read_wrench(data)
            frame = read_frame_ids(data, WrenchStamped)
        except (struct.error, ValueError, UnicodeDecodeError) as exc:
            self.rejected += 1
            return self.guard.reject(q.WRENCH_CMD, f"malformed: {exc}")
        bad = (self.guard.header(q.WRENCH_CMD, t_ns, frame, q.BODY_FRAME)
               or check_wrench(f, tq, self.guard.limits))
        if bad:
            self.rejected += 1
            return self.guard.reject(q.WRENCH_CMD, bad)
        self.guard.accepted(q.WRENCH_CMD, t_ns)
        vals = (f[2], tq[0], tq[1], tq[2])
        if self.mode == "realtime":
            self.wrench_loss.update(t_ns)
            self.cmd = (vals[0], vals[1:])
            self.started = True
            return
        if self.done or t_ns != self.waiting_ns:
            return  # a duplicate answer to a re-sent tick, or one for another step
        self.cmd = (vals[0], vals[1:])
        self._advance()
        self.tick_wall = time.monotonic()
        if self.applied_every_tick or t_ns % self.outer_ns == 0:
            self._publish_applied(t_ns)  # the answer to the command stamped t_ns
        t_next = self.k * self.h_ns
        if t_next >= self.duration_ns:
            self.done = True
            self.waiting_ns = None
            self._publish_tick(t_next)
            self.diag.set(diagnostics.OK, "finished", sim_time_s=t_next * 1e-9)
            self.get_logger().info(f"scenario finished at t={t_next * 1e-9:.3f} s")
            return
        self._send_tick()

    # ---------------------------------------------------------------- realtime
    def _realtime_stamp(self, now_ns: int) -> int:
        """The tick's time on the inner-rate grid t0 + n/inner_hz (t0 an outer tick; the timer
        fires on that grid, late by its latency): stamps step by exactly one period, outer ticks
        are multiples of 1/outer_hz, and a tick the timer skipped (a callback more than a period
        late) leaves a gap that the controllers count as a missed odometry message; the vehicle
        counts it too (``skipped_ticks``)."""
        if self.rt_t0_ns is None:
            self.rt_t0_ns = now_ns - now_ns % self.outer_ns
        n = (now_ns - self.rt_t0_ns) // self.inner_ns
        last = self.rt_tick
        if last is not None:
            if n <= last:
                n = last + 1  # a late tick then an early one: keep the stamps unique
            else:
                self.skipped_ticks += n - last - 1
                for k in range(last + 1, n):  # no odometry for these: no answer is missing
                    self.wrench_loss.excuse(self.rt_t0_ns + k * self.inner_ns)
        self.rt_tick = n
        if self.rt_prev_now is not None and self.rt_ticks >= self.sc.rates.inner_hz:  # after 1 s
            self.max_tick_gap_s = max(self.max_tick_gap_s, (now_ns - self.rt_prev_now) * 1e-9)
        self.rt_prev_now = now_ns
        self.rt_ticks += 1
        return self.rt_t0_ns + n * self.inner_ns

    #: realtime: the most inner periods one timer tick integrates after a stall (5 s at 500 Hz);
    #: a longer stall slips the vehicle's time by the rest (``slipped_s`` on /diagnostics)
    MAX_CATCH_UP_TICKS = 2500

    def on_realtime_tick(self):
        if self.done:
            return
        last = self.rt_tick
        stamp = self._realtime_stamp(self.get_clock().now().nanoseconds)
        if self.started:  # armed by the first wrench; until then the vehicle rests, reported
            # a tick the timer skipped is flown too, with the wrench held (a real vehicle does
            # not wait for its simulator): the state published at a stamp is the state at it
            n = self.rt_tick - last if last is not None else 1
            for _ in range(min(n, self.MAX_CATCH_UP_TICKS)):
                self._advance()
            self.slipped_ticks += max(0, n - self.MAX_CATCH_UP_TICKS)
        self._publish_tick(stamp)
        if self.rt_ticks % self.sc.rates.inner_hz == 0:  # once a second
            self.diag.set(diagnostics.OK, "running" if self.started else "waiting for wrench_cmd",
                          sim_time_s=self.k * self.h_s, rejected_wrench=self.rejected,
                          saturated_ticks=self.saturated_steps, skipped_ticks=self.skipped_ticks,
                          slipped_s=self.slipped_ticks * self.inner_ns * 1e-9,
                          max_tick_gap_ms=self.max_tick_gap_s * 1e3,
                          mass_kg=self.ps.mass_kg(self.veh), **self.wrench_loss.values())
        if self.k * self.h_ns >= self.duration_ns:
            self.done = True
            self.get_logger().info("scenario finished")


main = main_for(QuadSimNode)

if __name__ == "__main__":
    main()
