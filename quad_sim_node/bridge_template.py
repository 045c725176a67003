"""A minimal vehicle bridge: the template of docs/interfaces.md, "Vehicle bridge".

Copy this file to bridge your own vehicle. It keeps the contract for a vehicle that takes a body
wrench (``wrench_cmd``) and runs in **realtime**: it publishes ``odom`` (world ENU / base_link
FLU, REP 103) at the inner rate from the vehicle's latest state, stamped with the time that state
was measured, and forwards each ``wrench_cmd`` to the vehicle; with no ``wrench_cmd`` for
``failsafe_after_s`` it tells the vehicle to fail safe (here: hold level at hover thrust).

The vehicle's side here is :class:`ToyNedAutopilot`, a stand-in for your autopilot's API (MAVLink,
a vendor SDK, DDS): like PX4 or ArduPilot it speaks NED (world: x north, y east, z down) and FRD
(body: x forward, y right, z down). Its physics is our RK4 plant, so that the template runs and
``quad-sitl check-vehicle`` can check it (``test/test_vehicle_check.py``). The NED/FRD <-> ENU/FLU
conversion lives in this bridge only (``ned_to_enu``, ``frd_to_flu``, ``q_frd_ned_to_flu_enu``):
nothing else in the stack knows about NED.

Run it: ``quad-sitl run --vehicle template --mode realtime`` (the whole graph), or alone with
``quad-sitl vehicle --vehicle template --mode realtime`` and check it with
``quad-sitl check-vehicle``.
"""

from __future__ import annotations

import math
import time

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from std_msgs.msg import Float64

from quad_common.frames import (  # noqa: F401 - the conversions are part of the template's API
    Q_ENU_NED,
    Q_FRD_FLU,
    enu_to_ned,
    flu_to_frd,
    frd_to_flu,
    ned_to_enu,
    q_flu_enu_to_frd_ned,
    q_frd_ned_to_flu_enu,
    quaternion_from_euler,
    rotate_inverse,
)
from quad_common.ros import contract, interface
from quad_common.ros.params import declare_simple
from quad_common.ros.runtime import main_for
from quad_sim_node.core import plant, world

# ---------------------------------------------------------------- frame conversions (bridge only)
# ned_to_enu, frd_to_flu, q_frd_ned_to_flu_enu and their inverses: the tested functions of
# quad_common.frames (test/test_bridge_template.py, docs/bridges.md), imported above.


# ---------------------------------------------------------------- the vehicle (replace this)
class ToyNedAutopilot:
    """Stands in for a NED/FRD autopilot: takes a body wrench in FRD, reports its state in
    NED/FRD with a timestamp. Its physics is our RK4 plant (ENU/FLU inside, converted at its
    API so that it looks like a PX4-style vehicle from outside)."""

    def __init__(self, scenario_name):
        self._plant = plant
        sc = world.load(scenario_name)
        self.veh, self.dist = sc.vehicle, sc.disturbances
        self.state = plant.initial_state(self.veh, sc.payload.initial_kg, sc.payload.offset_b_m)
        self.h_s = 1.0 / sc.rates.physics_hz
        self.cmd_flu = (0.0, (0.0, 0.0, 0.0))
        self.t_wall = None
        #: on the ground, motors idle, until the first command (docs/interfaces.md, "Start, run,
        #: end": a vehicle is at rest before its first wrench_cmd)
        self.armed = False

    def set_body_wrench_frd(self, force_frd, torque_frd):
        """The autopilot's 'offboard' body-wrench input: FRD, thrust along −z."""
        self.cmd_flu = (-force_frd[2], frd_to_flu(torque_frd))
        self.armed = True

    def failsafe(self):
        """Hold: level-ish at hover thrust, no torque (a real autopilot would hold or land)."""
        self.cmd_flu = (self.state.mass_kg(self.veh) * self.veh.gravity_m_s2, (0.0, 0.0, 0.0))

    def update(self, now_s):
        """Integrate to wall time ``now_s`` (the real vehicle does this by itself)."""
        if self.t_wall is None or not self.armed:
            self.t_wall = now_s  # at rest until the first command
            return
        n = min(int((now_s - self.t_wall) / self.h_s), 100)
        for _ in range(n):
            self.state, _ = self._plant.step(self.state, self.cmd_flu[0], self.cmd_flu[1],
                                             self.h_s, self.veh, self.dist)
        self.t_wall += n * self.h_s

    def state_ned(self):
        """(timestamp s, position NED, attitude quaternion FRD -> NED, velocity NED (world),
        angular rate FRD (body)) — the shape of PX4's vehicle_odometry."""
        x = self.state.x
        q_enu_flu = quaternion_from_euler(*x[6:9])
        return (self.t_wall, enu_to_ned(x[0:3]), q_flu_enu_to_frd_ned(q_enu_flu),
                enu_to_ned(x[3:6]), flu_to_frd(x[9:12]))

    def mass_kg(self):
        return self.state.mass_kg(self.veh)


# ---------------------------------------------------------------- the bridge node
class BridgeTemplate(Node):
    NODE_NAME = "quad_sim_node"  # the launcher remaps it anyway (vehicles.VEHICLE_NODE)
    #: the launcher gives every vehicle these; a realtime bridge uses only ``scenario`` (any
    #: other unknown name stops it with one line: quad_common.ros.params.unknown_parameters)
    TOLERATED_PARAMETERS = contract.LAUNCHER_VEHICLE_PARAMETERS

    def __init__(self, **kw):
        super().__init__(self.NODE_NAME, **kw)
        scenario = declare_simple(self, "scenario", "paper", doc="scenario (the toy vehicle)")
        rate_hz = declare_simple(self, "rate_hz", 500.0, 1.0, 10000.0, "Hz", "odometry rate")
        self.failsafe_after_s = declare_simple(self, "failsafe_after_s", 0.1, 0.001, 10.0, "s",
                                               "no wrench_cmd for this long: fail safe")
        self.vehicle = ToyNedAutopilot(scenario)
        q = interface
        # realtime QoS, as the controllers use it (quad_common.ros.contract): the ADRC publishes
        # wrench_cmd best effort, keep last 1, which a reliable reader would never match
        cq = q.control_qos("realtime")
        self.pub_odom = self.create_publisher(Odometry, q.ODOM, cq)
        self.pub_mass = self.create_publisher(Float64, q.PAYLOAD_MASS, q.TELEMETRY_QOS)
        self.create_subscription(WrenchStamped, q.WRENCH_CMD, self.on_wrench, cq)
        self.last_cmd_wall = None
        self.failsafe = False
        self.n = 0
        self.create_timer(1.0 / rate_hz, self.on_tick)

    def on_wrench(self, msg: WrenchStamped):
        f, t = msg.wrench.force, msg.wrench.torque
        vals = (f.x, f.y, f.z, t.x, t.y, t.z)
        if not all(math.isfinite(v) for v in vals):
            self.get_logger().warn("non-finite wrench_cmd rejected", throttle_duration_sec=1.0)
            return
        # FLU -> FRD here, and nowhere else
        self.vehicle.set_body_wrench_frd(flu_to_frd(vals[0:3]), flu_to_frd(vals[3:6]))
        self.last_cmd_wall = time.monotonic()
        if self.failsafe:
            self.failsafe = False
            self.get_logger().info("wrench_cmd back: failsafe cleared")

    def on_tick(self):
        now = self.get_clock().now()
        if (self.last_cmd_wall is not None and not self.failsafe
                and time.monotonic() - self.last_cmd_wall > self.failsafe_after_s):
            self.failsafe = True
            self.vehicle.failsafe()
            self.get_logger().warn(f"no wrench_cmd for {self.failsafe_after_s:g} s: failsafe")
        self.vehicle.update(time.monotonic())
        _t, p_ned, q_ned_frd, v_ned, w_frd = self.vehicle.state_ned()
        # a real bridge maps the autopilot's timestamp to ROS time; the toy's state is "now"
        q = q_frd_ned_to_flu_enu(q_ned_frd)
        v_enu = ned_to_enu(v_ned)
        m = Odometry()
        m.header.stamp = now.to_msg()
        m.header.frame_id = interface.WORLD_FRAME
        m.child_frame_id = interface.BODY_FRAME
        pp = m.pose.pose
        pp.position.x, pp.position.y, pp.position.z = ned_to_enu(p_ned)
        pp.orientation.w, pp.orientation.x, pp.orientation.y, pp.orientation.z = q
        # nav_msgs/Odometry: the twist is in child_frame_id (body FLU)
        vb = rotate_inverse(q, v_enu)
        tw = m.twist.twist
        tw.linear.x, tw.linear.y, tw.linear.z = vb
        tw.angular.x, tw.angular.y, tw.angular.z = frd_to_flu(w_frd)
        self.pub_odom.publish(m)
        self.n += 1
        if self.n % 5 == 0:
            self.pub_mass.publish(Float64(data=float(self.vehicle.mass_kg())))


main = main_for(BridgeTemplate)

if __name__ == "__main__":
    main()
