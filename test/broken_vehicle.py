"""A deliberately broken vehicle for the conformance-kit tests (test-only; never installed).

Our sim node with one defect, chosen by the environment variable ``BROKEN_VEHICLE``; each breaks
one item of the contract (quad_common/ros/contract.py, docs/interfaces.md "Vehicle bridge"):

* ``frame``: odometry stamped in frame ``map`` instead of ``world``;
* ``thrust_sign``: the thrust is applied downwards (a NED-style sign error in a bridge);
* ``no_odom``: publishes no ``odom`` (a required topic missing);
* ``odom_type``: ``odom`` published as std_msgs/String (the wrong type);
* ``odom_best_effort``: ``odom`` published best effort in lockstep (the controllers read it
  reliable: no match);
* ``no_clock``: no ``/clock`` in lockstep;
* ``no_wrench``: does not subscribe to ``wrench_cmd``;
* ``wrench_reliable``: reads ``wrench_cmd`` reliable in realtime (the ADRC writes best effort: the
  bridge template's old defect);
* ``dies``: exits 1 during start-up (cannot reach its autopilot).

Started as ``--vehicle test/broken_vehicle.py`` (a ``.py`` path runs with the launcher's Python).
"""

import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from std_msgs.msg import String  # noqa: E402

from quad_common.ros import interface  # noqa: E402
from quad_common.ros.convert import OdometryWriter  # noqa: E402
from quad_common.ros.runtime import main_for  # noqa: E402
from quad_sim_node.core import plant  # noqa: E402
from quad_sim_node.node import QuadSimNode  # noqa: E402

DEFECT = os.environ.get("BROKEN_VEHICLE", "frame")
DEFECTS = ("frame", "thrust_sign", "no_odom", "odom_type", "odom_best_effort", "no_clock",
           "no_wrench", "wrench_reliable", "dies")


class _ThrustFlipped:
    """Our RK4 plant with the thrust's sign flipped."""

    change_payload = staticmethod(plant.change_payload)

    @staticmethod
    def step(state, thrust_n, tau_nm, dt_s, vehicle, disturbances):
        return plant.step(state, -thrust_n, tau_nm, dt_s, vehicle, disturbances)


class BrokenVehicle(QuadSimNode):
    def __init__(self, **kw):
        super().__init__(**kw)
        if DEFECT == "frame":
            self.w_odom = OdometryWriter("map", interface.BODY_FRAME)
        self.get_logger().warn(f"deliberately broken vehicle: {DEFECT}")

    # the topic defects are made where the endpoints are created (none exists even for a moment)
    def create_publisher(self, msg_type, topic, qos, **kw):
        q = interface
        if topic == q.ODOM:
            if DEFECT == "no_odom":
                topic = "odom_elsewhere"
            elif DEFECT == "odom_type":
                msg_type = String
            elif DEFECT == "odom_best_effort":
                qos = q.REALTIME_CONTROL_QOS
        if topic == q.CLOCK and DEFECT == "no_clock":
            topic = "/clock_elsewhere"
        return super().create_publisher(msg_type, topic, qos, **kw)

    def create_subscription(self, msg_type, topic, callback, qos, **kw):
        q = interface
        if topic == q.WRENCH_CMD:
            if DEFECT == "no_wrench":
                topic = "wrench_elsewhere"
            elif DEFECT == "wrench_reliable":
                qos = q.CONTROL_QOS
        return super().create_subscription(msg_type, topic, callback, qos, **kw)

    def make_physics(self):
        return _ThrustFlipped if DEFECT == "thrust_sign" else plant


if __name__ == "__main__":
    if DEFECT == "dies":
        print("broken vehicle: cannot reach the autopilot at udp://192.0.2.1:14540",
              file=sys.stderr, flush=True)
        sys.exit(1)
    main_for(BrokenVehicle)()
