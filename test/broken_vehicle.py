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

from geometry_msgs.msg import WrenchStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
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
        q = interface
        if DEFECT == "frame":
            self.w_odom = OdometryWriter("map", interface.BODY_FRAME)
        elif DEFECT in ("no_odom", "odom_type", "odom_best_effort"):
            self.destroy_publisher(self.pub_odom)
            topic, cls, qos = {"no_odom": ("odom_elsewhere", Odometry, q.CONTROL_QOS),
                               "odom_type": (q.ODOM, String, q.CONTROL_QOS),
                               "odom_best_effort": (q.ODOM, Odometry, q.REALTIME_CONTROL_QOS),
                               }[DEFECT]
            self.pub_odom = self.create_publisher(cls, topic, qos)
        elif DEFECT == "no_clock" and self.pub_clock is not None:
            self.destroy_publisher(self.pub_clock)
            self.pub_clock = None
        elif DEFECT in ("no_wrench", "wrench_reliable"):
            for sub in list(self.subscriptions):
                if sub.topic_name.endswith("/" + q.WRENCH_CMD):
                    self.destroy_subscription(sub)
            if DEFECT == "wrench_reliable":
                self.create_subscription(WrenchStamped, q.WRENCH_CMD, self.on_wrench,
                                         q.CONTROL_QOS, raw=True)
        self.get_logger().warn(f"deliberately broken vehicle: {DEFECT}")

    def make_physics(self):
        return _ThrustFlipped if DEFECT == "thrust_sign" else plant


if __name__ == "__main__":
    if DEFECT == "dies":
        print("broken vehicle: cannot reach the autopilot at udp://192.0.2.1:14540",
              file=sys.stderr, flush=True)
        sys.exit(1)
    main_for(BrokenVehicle)()
