"""The MuJoCo vehicle: ``quad_sim_node`` with its rigid-body integration done by MuJoCo.

Everything but the physics is the sim node's (lockstep protocol, /clock, payload events,
disturbances, odometry, telemetry, parameters): this module only swaps the backend
(:class:`quad_sim_node.core.mujoco_plant.MujocoPlant`). ``quad-sitl run --vehicle mujoco``
starts it in place of ``quad_sim_node.node``; the node keeps the name ``quad_sim_node`` so that it
is a drop-in for the parameter file and the launcher.
"""

from __future__ import annotations

from quad_common.ros.runtime import main_for
from quad_sim_node.core import vehicle_sim
from quad_sim_node.core.mujoco_plant import MujocoPlant
from quad_sim_node.node import QuadSimNode


class MujocoSimNode(QuadSimNode):
    NODE_NAME = "quad_sim_node"

    def make_physics(self):
        import mujoco

        self.get_logger().info(f"physics: MuJoCo {mujoco.__version__}, RK4 at "
                               f"{self.rates.physics_s * 1e3:g} ms")
        return MujocoPlant(self.veh, vehicle_sim.initial_state(self.sc), self.rates.physics_s)


main = main_for(MujocoSimNode)

if __name__ == "__main__":
    main()
