"""quad_sim_node's node over its vehicle core, in-process (no graph): a payload command reaches
the physics backend the node was given."""

import pytest
import rclpy

from quad_common.ros.convert import float64_cdr
from quad_sim_node.core import plant
from quad_sim_node.node import QuadSimNode

CHANGES = []  # the payload changes asked of the backend


class RecordingPlant:
    """Our RK4 plant, recording the payload changes asked of it."""

    def change_payload(self, state, vehicle, delta_kg, offset_b_m=None):
        CHANGES.append(delta_kg)
        return plant.change_payload(state, vehicle, delta_kg, offset_b_m)

    def step(self, *args):
        return plant.step(*args)


class RecordingNode(QuadSimNode):
    def make_physics(self):
        return RecordingPlant()


@pytest.fixture
def node():
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    CHANGES.clear()
    n = RecordingNode(context=ctx)
    yield n
    n.destroy_node()
    rclpy.try_shutdown(context=ctx)


def test_a_payload_command_goes_through_the_nodes_physics_backend(node):
    """Before: _apply_commands called plant.change_payload past the backend (a MuJoCo vehicle
    only saw the new mass because its step re-synced it)."""
    m0 = node.ps.mass_kg(node.veh)
    node.on_payload_command(float64_cdr(0.5))
    node.on_payload_command(float64_cdr(100.0))  # above the maximum take-off mass: refused
    node.cmd = (m0 * 9.81, (0.0, 0.0, 0.0))
    node._advance()
    assert CHANGES == [0.5]
    assert node.ps.mass_kg(node.veh) == pytest.approx(m0 + 0.5)
    status, _, values = node._diagnostics()
    assert values["payload_commands_accepted"] == 1
    assert values["payload_commands_refused"] == 1
    assert "refused" in values["last_payload_refusal"]
