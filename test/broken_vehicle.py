"""A deliberately broken vehicle for the conformance-kit tests (test-only; never installed).

Our sim node with one defect, chosen by the environment variable ``BROKEN_VEHICLE``:

* ``frame``: odometry stamped in frame ``map`` instead of ``world``;
* ``thrust_sign``: the thrust is applied downwards (a NED-style sign error in a bridge).

Started as ``--vehicle test/broken_vehicle.py`` (a ``.py`` path runs with the launcher's Python).
"""

import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from quad_common.ros import interface  # noqa: E402
from quad_common.ros.convert import OdometryWriter  # noqa: E402
from quad_common.ros.runtime import main_for  # noqa: E402
from quad_sim_node.core import plant  # noqa: E402
from quad_sim_node.node import QuadSimNode  # noqa: E402

DEFECT = os.environ.get("BROKEN_VEHICLE", "frame")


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

    def make_physics(self):
        return _ThrustFlipped if DEFECT == "thrust_sign" else plant


if __name__ == "__main__":
    main_for(BrokenVehicle)()
