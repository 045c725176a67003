"""quad_sim_node.attitude_node: an attitude-level vehicle -- our plant with its own onboard
attitude and rate loop, as a real autopilot in offboard attitude mode (PX4
``VehicleAttitudeSetpoint``, MAVROS ``setpoint_raw/attitude``).

``--vehicle attitude``. It accepts ``attitude_setpoint`` (geometry_msgs/QuaternionStamped, frame
``world``, body -> world) and ``thrust_setpoint`` (geometry_msgs/Vector3Stamped, frame
``base_link``, z = collective thrust in N) -- what the position controller publishes -- instead
of ``wrench_cmd``; its onboard loop (quad_sim_node.core.onboard_attitude, PX4-style attitude P
-> rate PID, with rate and tilt limits) turns them into the torque at every inner tick. It
publishes what quad_sim_node publishes (docs/interfaces.md, "Attitude-level vehicles").

Time protocol, lockstep: odometry every inner tick as quad_sim_node; it waits only at outer ticks,
for both setpoints stamped with that tick; between outer ticks its onboard loop runs on the
latest setpoint without waiting. Realtime: the latest setpoints are used; it starts on the first
pair. ``pause_at_s`` holds at an outer tick (the first at or after it).

Parameters: those of quad_sim_node, and ``onboard.<field>`` for every field of
:class:`~quad_sim_node.core.onboard_attitude.OnboardAttitudeParams` (default: PX4's gains, the
scenario vehicle's inertia), e.g. ``quad-sitl run paper --vehicle attitude --vehicle-param
onboard.att_p=[5,5,2.5]``.

A setpoint that is not finite, not a unit quaternion (tolerance 1e-3), in the wrong frame, with a
thrust outside [0, max], or stamped backwards is rejected, counted and reported; the last good one
is kept.
"""

from __future__ import annotations

import struct

from geometry_msgs.msg import QuaternionStamped, Vector3Stamped

from quad_common.frames import check_unit_quaternion, quaternion_from_euler
from quad_common.ros import interface
from quad_common.ros.convert import read_frame_ids, read_quaternion, read_vector3
from quad_common.ros.params import declare_dataclass
from quad_common.ros.runtime import main_for
from quad_common.validate import check_finite, check_thrust
from quad_sim_node.core import onboard_attitude
from quad_sim_node.node import QuadSimNode


class AttitudeVehicleNode(QuadSimNode):
    """quad_sim_node with an onboard attitude loop, commanded by attitude + thrust."""

    ACCEPTS = "attitude"
    COMMAND_TOPIC = interface.ATTITUDE_SETPOINT
    COMMAND_PEER = "asmc_position_node"

    def _subscribe_commands(self, cq):
        q = interface
        self.onboard_params = declare_dataclass(
            self, onboard_attitude.OnboardAttitudeParams, "onboard.",
            onboard_attitude.for_vehicle(self.sc.vehicle))
        self.onboard = onboard_attitude.OnboardLoop(self.onboard_params,
                                                    1.0 / self.rates.inner_hz)
        # (attitude, thrust): level and no thrust until the first setpoint, which the vehicle
        # does not fly without (lockstep waits for it at t = 0, realtime starts on it)
        self.setpoint = (quaternion_from_euler(0.0, 0.0, 0.0), 0.0)
        self.pending = {q.ATTITUDE_SETPOINT: {}, q.THRUST_SETPOINT: {}}  # lockstep, by stamp
        self.heard = set()  # realtime: the setpoint topics received (it starts on both)
        self.create_subscription(QuaternionStamped, q.ATTITUDE_SETPOINT, self.on_attitude, cq,
                                 raw=True)
        self.create_subscription(Vector3Stamped, q.THRUST_SETPOINT, self.on_thrust, cq,
                                 raw=True)

    # ---------------------------------------------------------------- inputs
    def on_attitude(self, data: bytes):
        q = interface
        try:
            t_ns, quat = read_quaternion(data)
            frame = read_frame_ids(data, QuaternionStamped)
        except (struct.error, ValueError, UnicodeDecodeError) as exc:
            self.rejected += 1
            return self.guard.reject(q.ATTITUDE_SETPOINT, f"malformed: {exc}")
        bad = self.guard.header(q.ATTITUDE_SETPOINT, t_ns, frame, q.WORLD_FRAME)
        if not bad:
            try:
                check_unit_quaternion(quat)
            except ValueError as exc:
                bad = str(exc)
        self._take(q.ATTITUDE_SETPOINT, t_ns, quat, bad)

    def on_thrust(self, data: bytes):
        q = interface
        try:
            t_ns, v = read_vector3(data)
            frame = read_frame_ids(data, Vector3Stamped)
        except (struct.error, ValueError, UnicodeDecodeError) as exc:
            self.rejected += 1
            return self.guard.reject(q.THRUST_SETPOINT, f"malformed: {exc}")
        bad = (self.guard.header(q.THRUST_SETPOINT, t_ns, frame, q.BODY_FRAME)
               or check_finite("thrust_setpoint", v) or check_thrust(v[2], self.guard.limits))
        self._take(q.THRUST_SETPOINT, t_ns, v[2], bad)

    def _take(self, topic, t_ns, value, bad):
        if bad:
            self.rejected += 1
            return self.guard.reject(topic, bad)
        self.guard.accepted(topic, t_ns)
        q = interface
        if self.mode == "realtime":
            att, thr = self.setpoint
            self.setpoint = (value, thr) if topic == q.ATTITUDE_SETPOINT else (att, value)
            self.heard.add(topic)
            self.started = self.started or len(self.heard) == 2
            return
        if self.done or self.waiting_ns is None or t_ns < self.waiting_ns:
            return  # a duplicate answer to a re-sent tick
        self.pending[topic][t_ns] = value
        t = self.waiting_ns
        att = self.pending[q.ATTITUDE_SETPOINT].get(t)
        thr = self.pending[q.THRUST_SETPOINT].get(t)
        if att is None or thr is None or self.held_ns is not None:
            return
        for d in self.pending.values():
            for k in [k for k in d if k <= t]:
                del d[k]
        self.setpoint = (att, thr)
        if self._holds(t):  # pause_at_s
            self.held_ns = t
            self.get_logger().info(f"paused at t={t * 1e-9:.3f} s (pause_at_s)")
            return
        self._step_answered(t)

    # ---------------------------------------------------------------- the onboard loop
    def _advance(self, periods: int = 1):
        """``periods`` inner periods, each: the onboard loop on the odometry of its tick and
        the latest setpoint, then the plant with that wrench held."""
        q_sp, thrust_sp = self.setpoint
        for _ in range(periods):
            x = self.sim.measure()  # the tick's draw: what odom published at this stamp
            out = self.onboard.step(q_sp, thrust_sp, quaternion_from_euler(*x[6:9]), x[9:12])
            self.cmd = (out.thrust_n, out.tau_nm)
            self.sim.advance(out.thrust_n, out.tau_nm)
        self._announce_payload_changes()

    def _send_tick(self):
        """Lockstep: publish the tick; wait at an outer tick, fly through the others."""
        t = self.sim.t_ns
        if self.rates.is_outer(t):
            return super()._send_tick()
        self.waiting_ns = t
        self._publish_tick(t)
        self._step_answered(t)  # at most inner/outer - 1 deep before the next outer tick


main = main_for(AttitudeVehicleNode)

if __name__ == "__main__":
    main()
