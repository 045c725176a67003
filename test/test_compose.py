"""The four nodes composed in one process (quad_sitl.launch.compose) fly like the graph (each
test in a private domain of the plugin's ``ros_domain`` fixture, given back after)."""

import numpy as np
import pytest

from quad_sitl import scenario, sim

pytestmark = pytest.mark.graph


def test_composed_run_matches_the_in_process_run(ros_domain):
    from quad_sitl.launch.compose import run_composed

    res = run_composed("paper", duration_s=12.0, domain_id=ros_domain)
    assert res.exit_code == 0, res.reason
    assert res.exit_codes == {"quad_sim_node": 0, "trajectory_node": 0,
                              "asmc_position_node": 0, "adrc_attitude_node": 0}
    assert res.sim_s == pytest.approx(12.0)
    assert len(res.data["t_s"]) == 1200  # every outer tick was carried
    tr = sim.run(scenario.load("paper"), duration_s=12.0)
    for col in ("x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad", "mass_est_kg",
                "thrust_n"):
        np.testing.assert_allclose(res.data[col], tr[col], atol=1e-9, err_msg=col)
    assert res.counts["/quad/ground_truth/odom"] == 1201  # 0 .. 12 s at 100 Hz


def test_run_compose_from_the_cli_writes_the_same_json_keys(tmp_path, ros_domain):
    import json
    import os
    import subprocess
    import sys

    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    out = tmp_path / "c.json"
    r = subprocess.run([sys.executable, "-m", "quad_sitl.cli", "run", "paper", "--compose",
                        "--duration", "3", "--quiet", "--json", str(out)],
                       capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "composed graph max" in r.stdout
    assert set(json.loads(out.read_text())) == {"scenario", "steady_state", "mass_events",
                                                 "peaks", "real_time_factor"}
    r = subprocess.run([sys.executable, "-m", "quad_sitl.cli", "run", "paper", "--compose",
                        "--mode", "realtime"], capture_output=True, text=True, timeout=60,
                       env=env)
    assert r.returncode == 2 and "--compose runs lockstep only" in r.stderr

