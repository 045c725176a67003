"""quad_sim_node: the simulated vehicle as a ROS 2 node.

A thin wrapper of :class:`quad_sim_node.core.vehicle_sim.VehicleSim` (physics, payload events and
commands, sensor model, applied wrench) and its realtime stamp grid: parameters, topics, and the
time protocol; each callback decodes, calls the core, encodes and publishes.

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
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, String

from quad_common.frames import quaternion_from_euler, world_to_body
from quad_common.params import ParamError, check_value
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
from quad_common.ros.tf import TfPublisher
from quad_common.timegrid import snap_period_ns
from quad_common.validate import check_wrench
from quad_sim_node.core import plant, vehicle_sim, world
from quad_sim_node.core.vehicle_sim import RealtimeGrid, VehicleSim


class QuadSimNode(Node):
    """Parameters, topics and the time protocol around a :class:`VehicleSim`."""

    NODE_NAME = "quad_sim_node"
    _PAUSE_RANGE = {"lo": -1.0, "hi": 1e5, "unit": "s"}  # pause_at_s, at start-up and when set
    #: the command interface this vehicle accepts (quad_common.ros.contract, ``accepts``):
    #: ``wrench`` (wrench_cmd) here; quad_sim_node.attitude_node takes ``attitude``
    ACCEPTS = "wrench"
    #: the command topic lockstep waits for at a step (its publisher is part of the graph)
    COMMAND_TOPIC = interface.WRENCH_CMD
    #: who answers a step (for the step-timeout message)
    COMMAND_PEER = "adrc_attitude_node"
    #: realtime: the most inner periods one timer tick catches up (quad_sim_node.core.vehicle_sim)
    MAX_CATCH_UP_TICKS = vehicle_sim.MAX_CATCH_UP_TICKS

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
        self.resend_after_s = declare_simple(self, "resend_after_s", 0.5, 0.001, 60.0, "s",
                                             "lockstep: re-send the tick after this")
        self.applied_every_tick = declare_simple(
            self, "applied_every_tick", False,
            doc="publish wrench_applied at every odometry tick (for an ESO fed the applied "
                "torque), not only on outer ticks")
        publish_tf = declare_simple(
            self, "publish_tf", True,
            doc="publish world -> <ns>/base_link on /tf (outer ticks, while someone listens), "
                "the rotor frames on /tf_static, the flown path and a vehicle marker")
        # lockstep: hold at an exact sim time (a test inspects the graph there; set it again,
        # later or to -1, to go on). Dynamic: ``ros2 param set /quad/quad_sim_node pause_at_s 2``
        pause = declare_simple(self, "pause_at_s", -1.0, **self._PAUSE_RANGE,
                               doc="lockstep: hold once the step at this sim time is answered, "
                                   "until set again (-1: no pause)")
        self.pause_at_ns = self._pause_ns(pause)
        self.held_ns = None  # lockstep: the answered step the vehicle holds at (pause_at_s)
        self.add_on_set_parameters_callback(self._on_set_pause)
        # --- the vehicle (ROS-free) and its time grid
        self.sc = world.load(path)
        self.veh = self.sc.vehicle
        self.rates = self.sc.rates
        self.clock_ns = snap_period_ns(clock_hz, self.rates.inner_ns)
        self.duration_ns = int(round((dur or self.sc.duration_s) * 1e9))
        self.sim = VehicleSim.for_world(self.sc, physics=self.make_physics())
        self.grid = RealtimeGrid(self.rates)  # realtime: the stamps of the timer's ticks
        # --- the time protocol
        self.cmd = (0.0, (0.0, 0.0, 0.0))  # the last good wrench_cmd (T, tau)
        self.done = False
        self.started = False
        self.ready_wall = None  # lockstep: when the graph was first seen up
        self.waiting_ns = None  # lockstep: the stamp whose wrench_cmd is awaited
        self.tick_wall = 0.0
        self.sent_wall = 0.0
        self.t0_wall = time.monotonic()
        self.rejected = 0
        self.wrench_loss = StreamLoss("wrench_cmd", self.rates.inner_ns)  # realtime
        self.guard = InputGuard(self)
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
        self.tf = TfPublisher(self, self.get_namespace()) if publish_tf else None
        # --- subscriptions
        self._subscribe_commands(cq)
        # reliable, volatile: any reliable publisher (``ros2 topic pub`` too) matches
        self.create_subscription(Float64, q.PAYLOAD_COMMAND, self.on_payload_command,
                                 q.CONTROL_QOS, raw=True)
        self.w_odom = OdometryWriter(q.WORLD_FRAME, q.BODY_FRAME)
        self.w_applied = StampedWriter(q.BODY_FRAME, 6)
        self.w_inertia = StampedWriter(q.BODY_FRAME, 10)
        if self.mode == "lockstep":
            self.timer = self.create_timer(0.02, self.on_watchdog)
        else:
            # start the tick timer on an outer-tick boundary of the wall clock, so that its
            # ticks fall on the stamp grid (late by their latency, never early)
            time.sleep(self.grid.delay_to_outer_ns(time.time_ns()) * 1e-9)
            self.timer = self.create_timer(self.rates.inner_ns * 1e-9, self.on_realtime_tick)
        self._announce_payload_changes()  # the scenario's events at t = 0
        r = self.rates
        self.get_logger().info(
            f"{self.sc.name}: {self.mode}, physics {r.physics_hz} Hz, odom {r.inner_hz} Hz, "
            f"{self.duration_ns * 1e-9:g} s")

    # ---------------------------------------------------------------- views of the core
    @property
    def ps(self) -> plant.PlantState:
        """The vehicle's state now."""
        return self.sim.state

    @property
    def k(self) -> int:
        """Physics steps integrated."""
        return self.sim.k

    @property
    def h_ns(self) -> int:
        return self.rates.physics_ns

    @property
    def inner_ns(self) -> int:
        return self.rates.inner_ns

    @property
    def skipped_ticks(self) -> int:
        return self.grid.skipped_ticks

    @property
    def slipped_ticks(self) -> int:
        return self.grid.slipped_ticks

    def _subscribe_commands(self, cq):
        """The command subscriptions (``wrench_cmd``) with the control QoS ``cq``."""
        # raw: messages in and out are CDR bytes (quad_common.ros.convert, "CDR fast path")
        self.create_subscription(WrenchStamped, interface.WRENCH_CMD, self.on_wrench, cq,
                                 raw=True)

    # ---------------------------------------------------------------- physics
    def make_physics(self):
        """The physics backend: ``step(state, thrust, tau, dt, vehicle, disturbances)`` and
        ``change_payload(state, vehicle, delta_kg, offset)`` over PlantState. Default: our RK4
        plant; ``quad_sim_node.mujoco_node`` returns MuJoCo's (quad_sim_node.core.mujoco_plant).
        Called once in ``__init__``, after ``sc``, ``veh`` and ``rates`` are set."""
        return plant

    def _announce_payload_changes(self):
        """payload/event and the log for each payload change the vehicle went through."""
        for ch in self.sim.take_changes():
            what = "pick-up" if ch.delta_kg > 0 else "release"
            how = " (payload/command)" if ch.commanded else ""
            self.pub_event.publish(String(data=(
                f"t={ch.step * self.rates.physics_s:.3f} s {what} {abs(ch.delta_kg):g} kg: "
                f"total {ch.mass_kg:g} kg{how}")))
            src = "payload/command" if ch.commanded else "payload"
            self.get_logger().info(f"{src} {what} {abs(ch.delta_kg):g} kg -> {ch.mass_kg:g} kg")

    def _advance(self, periods: int = 1):
        """Integrate ``periods`` inner periods with the last good wrench_cmd held."""
        thrust, tau = self.cmd
        for _ in range(periods):
            self.sim.advance(thrust, tau)
        self._announce_payload_changes()

    def on_payload_command(self, data: bytes):
        """A runtime pick-up (+kg) or release (-kg): refused if the mass would leave
        (0, max take-off mass] or drop below the empty vehicle's; else applied at the next
        physics step (VehicleSim.command_payload)."""
        try:
            delta = read_float64(data)
        except (struct.error, ValueError) as exc:
            return self.guard.reject(interface.PAYLOAD_COMMAND, str(exc))
        refused = self.sim.command_payload(delta)
        if refused:
            self.get_logger().error(f"payload/command {refused}; the flight goes on")

    def _diagnostics(self):
        """/diagnostics, 1 Hz (wall): rates, counters, the true mass, payload commands."""
        sim = self.sim
        t_ns = sim.t_ns
        steps = sim.inner_ticks
        age = (time.monotonic() - self.tick_wall) if self.started and not self.done else 0.0
        v = {"sim_time_s": t_ns * 1e-9, "inner_steps": steps,
             "saturated_ticks": sim.saturated_ticks, "mass_kg": sim.mass_kg,
             "wrench_wait_s": age, "payload_commands_accepted": sim.commands_accepted,
             "payload_commands_refused": sim.commands_refused,
             "last_payload_refusal": sim.last_refusal or "-",
             **self.rate.values(steps, t_ns), **self.guard.rejections.values()}
        v["rejected_wrench"] = self.guard.rejections.by_topic.get(interface.WRENCH_CMD, 0)
        v["paused_at_s"] = -1.0 if self.held_ns is None else self.held_ns * 1e-9
        v["wrench_wait_s"] = 0.0 if self.held_ns is not None else age
        if self.held_ns is not None:
            return diagnostics.OK, f"paused at t={self.held_ns * 1e-9:.3f} s (pause_at_s)", v
        if self.done:
            return diagnostics.OK, "finished", v
        if not self.started:
            return diagnostics.OK, "waiting for the graph", v
        if sim.last_refusal:
            return diagnostics.WARN, f"running; payload/command {sim.last_refusal}", v
        return diagnostics.OK, "running", v

    # ---------------------------------------------------------------- output
    def _publish_tick(self, t_ns: int):
        """odom (the ADRC and the ASMC wait for it), then /clock and telemetry."""
        x = self.sim.measure(t_ns)  # one draw per tick: a re-sent tick repeats it
        eta = x[6:9]
        odom = self.w_odom.pack(
            t_ns, x[0:3], quaternion_from_euler(*eta), world_to_body(eta, x[3:6]), x[9:12])
        self.pub_odom.publish(odom)
        outer = self.rates.is_outer(t_ns)
        if outer:
            self.pub_odom_outer.publish(odom)
        if self.pub_clock is not None and (t_ns % self.clock_ns == 0 or self.done):
            self.pub_clock.publish(clock_cdr(t_ns))
        if outer:
            self._publish_telemetry(t_ns)

    def _publish_telemetry(self, t_ns):
        ps = self.sim.state
        mass = ps.mass_kg(self.veh)
        publish_if_heard(self.pub_mass, float64_cdr(mass))
        ixx, iyy, izz, ixy, ixz, iyz = (float(v) for v in ps.inertia)
        off = ps.payload_offset_b_m
        k = ps.payload_kg / mass if mass > 0 else 0.0
        publish_if_heard(self.pub_inertia, self.w_inertia.pack(
            t_ns, mass, k * off[0], k * off[1], k * off[2], ixx, ixy, ixz, iyy, iyz, izz))
        if self.mode != "lockstep":  # lockstep: on_wrench publishes it, once the command is in
            self._publish_applied(t_ns - self.rates.inner_ns)
        # the controllers may see a sensor model (odom): the truth, for the metrics
        x = ps.x
        eta = x[6:9]
        q_wxyz = quaternion_from_euler(*eta)
        publish_if_heard(self.pub_truth, self.w_odom.pack(
            t_ns, x[0:3], q_wxyz, world_to_body(eta, x[3:6]), x[9:12]))
        if self.tf is not None and self.tf.heard():
            self.tf.publish(t_ns, x[0:3], q_wxyz)

    def _publish_applied(self, t_ns):
        """wrench_applied stamped t: the mean wrench the actuators applied over the inner period
        from t on, i.e. the answer to the wrench_cmd stamped t (for ideal actuators the command
        itself); lockstep publishes it as soon as the period is integrated, before the next odom.
        """
        mean = self.sim.applied_mean
        if mean is None or t_ns < 0:
            return
        publish_if_heard(self.pub_applied,
                         self.w_applied.pack(t_ns, 0.0, 0.0, *(float(v) for v in mean)))

    def _send_tick(self):
        self.waiting_ns = self.sim.t_ns
        self.sent_wall = time.monotonic()
        self._publish_tick(self.waiting_ns)

    # ---------------------------------------------------------------- lockstep
    def _odom_subscribers(self):
        # matched readers (the writer's own count), not the graph's: a reliable volatile writer
        # delivers only to readers it has matched, and discovery shows a reader before its
        # writer has matched it (on a loaded machine by more than start_delay_s: the first tick
        # was lost, and the run waited for its re-send)
        return (self.pub_odom.get_subscription_count()
                + self.pub_odom_outer.get_subscription_count())

    def _clock_subscribers(self):
        return self.pub_clock.get_subscription_count() if self.pub_clock is not None else 0

    def _unmatched_writers(self) -> list:
        """``"topic: matched of discovered readers"`` for each writer of this node that has not
        matched every reader discovered on its topic. A telemetry writer (/tf,
        payload/inertia, ...) publishes only while it has a matched reader, and discovery
        shows a reader before the writer matches it: a recorder that started with the graph
        lost the first ticks of /tf on a loaded machine. (Bounded by the caller: a reader of
        incompatible QoS is discovered and never matched.)"""
        out = []
        for pub in self.publishers:
            n, m = pub.get_subscription_count(), self.count_subscribers(pub.topic_name)
            if n < m:
                out.append(f"{pub.topic_name} {n} of {m}")
        return out

    def _graph_ready(self):
        return (self._odom_subscribers() >= self.expected_odom_subs
                and self._clock_subscribers() >= self.expected_clock_subs
                and self.count_publishers(interface.resolve(self.get_namespace(),
                                                            self.COMMAND_TOPIC)) >= 1)

    def on_watchdog(self):
        now = time.monotonic()
        if self.done:
            return
        if not self.started:
            if self.ready_wall is None and self._graph_ready():
                self.ready_wall = now  # our writers have matched every reader; let theirs match too
            waited = now - self.ready_wall if self.ready_wall is not None else -1.0
            short = self._unmatched_writers() if waited >= self.start_delay_s else None
            if short == [] or (short and waited >= self.start_delay_s + 5.0):
                if short:
                    self.get_logger().warn(
                        f"after {waited:.1f} s not every reader is matched ({', '.join(short)}"
                        "; a reader of incompatible QoS never is): starting anyway")
                self.started = True
                self.tick_wall = now
                self.get_logger().info("graph is up: lockstep starts")
                self.diag.set(diagnostics.OK, "running")
                self._send_tick()
            elif now - self.t0_wall > self.start_timeout_s:
                wrench = interface.resolve(self.get_namespace(), self.COMMAND_TOPIC)
                raise NodeExit(3, f"graph not up after {self.start_timeout_s:g} s: odom and "
                               f"odom_outer have {self._odom_subscribers()} of "
                               f"{self.expected_odom_subs} subscribers, /clock "
                               f"{self._clock_subscribers()} of "
                               f"{self.expected_clock_subs}, {wrench} "
                               f"{self.count_publishers(wrench)} publishers")
            return
        if self.held_ns is not None:
            if self._holds(self.held_ns):
                return  # paused: no step timeout, no re-sent tick
            t_ns, self.held_ns = self.held_ns, None
            self.get_logger().info(f"resumed at t={t_ns * 1e-9:.3f} s")
            self.tick_wall = now
            self._step_answered(t_ns)
            return
        if now - self.tick_wall > self.step_timeout_s:
            raise NodeExit(3, f"lockstep step timeout: no {self.COMMAND_TOPIC} stamped "
                           f"t={self.waiting_ns * 1e-9:.3f} s within {self.step_timeout_s:g} s "
                           f"({self.COMMAND_PEER}, or what it waits for, is not answering)")
        if now - self.sent_wall > self.resend_after_s:
            self.sent_wall = now
            self._publish_tick(self.waiting_ns)

    # ---------------------------------------------------------------- pause (lockstep)
    @staticmethod
    def _pause_ns(pause_s):
        return None if pause_s < 0 else int(round(pause_s * 1e9))

    def _on_set_pause(self, params):
        for p in params:
            if p.name != "pause_at_s":
                continue
            try:  # the same rule as at start-up (declare_simple)
                v = check_value("pause_at_s", p.value, -1.0, self._PAUSE_RANGE)
            except ParamError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
            if self.mode != "lockstep":
                return SetParametersResult(successful=False,
                                           reason="pause_at_s: lockstep only (realtime vehicles "
                                                  "do not wait)")
            self.pause_at_ns = self._pause_ns(float(v))  # on_watchdog resumes a held step
        return SetParametersResult(successful=True)

    def _holds(self, t_ns) -> bool:
        return self.pause_at_ns is not None and t_ns >= self.pause_at_ns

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
        if self.mode == "realtime":
            self.wrench_loss.update(t_ns)
            self.cmd = (f[2], (tq[0], tq[1], tq[2]))
            self.started = True
            return
        if self.done or t_ns != self.waiting_ns or self.held_ns is not None:
            return  # a duplicate answer to a re-sent tick, or one for another step
        self.cmd = (f[2], (tq[0], tq[1], tq[2]))
        if self._holds(t_ns):  # pause_at_s: everything up to t is out and answered
            self.held_ns = t_ns
            self.get_logger().info(f"paused at t={t_ns * 1e-9:.3f} s (pause_at_s)")
            return
        self._step_answered(t_ns)

    def _step_answered(self, t_ns):
        """The wrench for the step at ``t_ns`` is in (self.cmd): fly to the next tick."""
        self._advance()
        self.tick_wall = time.monotonic()
        if self.applied_every_tick or self.rates.is_outer(t_ns):
            self._publish_applied(t_ns)  # the answer to the command stamped t_ns
        t_next = self.sim.t_ns
        if t_next >= self.duration_ns:
            self.done = True
            self.waiting_ns = None
            self._publish_tick(t_next)
            self.diag.set(diagnostics.OK, "finished", sim_time_s=t_next * 1e-9)
            self.get_logger().info(f"scenario finished at t={t_next * 1e-9:.3f} s")
            return
        self._send_tick()

    # ---------------------------------------------------------------- realtime
    def on_realtime_tick(self):
        """A timer tick: its stamp on the grid (quad_sim_node.core.vehicle_sim.RealtimeGrid); a
        tick the timer skipped is flown too, with the wrench held (a real vehicle does not wait
        for its simulator), so that the state published at a stamp is the state at it."""
        if self.done:
            return
        tick = self.grid.stamp(self.get_clock().now().nanoseconds)
        for t_ns in tick.skipped:  # no odometry for these: no answer is missing
            self.wrench_loss.excuse(t_ns)
        if self.started:  # armed by the first wrench; until then the vehicle rests, reported
            self._advance(self.grid.catch_up(tick.periods, self.MAX_CATCH_UP_TICKS))
        self._publish_tick(tick.stamp_ns)
        grid = self.grid
        if grid.ticks % self.rates.inner_hz == 0:  # once a second
            self.diag.set(diagnostics.OK, "running" if self.started else "waiting for wrench_cmd",
                          sim_time_s=self.sim.k * self.rates.physics_s,
                          rejected_wrench=self.rejected,
                          saturated_ticks=self.sim.saturated_ticks,
                          skipped_ticks=grid.skipped_ticks, slipped_s=grid.slipped_s,
                          max_tick_gap_ms=grid.max_tick_gap_s * 1e3,
                          mass_kg=self.sim.mass_kg, **self.wrench_loss.values())
        if self.sim.t_ns >= self.duration_ns:
            self.done = True
            self.get_logger().info("scenario finished")


main = main_for(QuadSimNode)

if __name__ == "__main__":
    main()
