"""A replacement controller in place of the ASMC node (same name, parameters and remappings)."""

import sys
from pathlib import Path

from quad_sitl.pytest_plugin import Process

HERE = Path(__file__).resolve().parent


def test_my_controller_flies_the_paper_start(launch_graph):
    mine = Process("asmc_position_node", cmd=[sys.executable, str(HERE / "my_controller.py")])
    g = launch_graph("paper", duration_s=4.0, replace={"asmc_position_node": mine})
    g.proc_output.wait_for("asmc_position_node", r"my_controller: flying")
    assert g.run_until(2.0) >= 2.0            # mid-flight: sim time 2 s has been heard
    assert g.history("attitude_setpoint")     # decoded, [(receive ns, msg)]
    res = g.run_to_end()
    g.assert_exit_codes()
    assert res.exit_code == 0 and len(res.data["t_s"]) == 400
