"""check-vehicle's PASS means ``run --vehicle`` works: per item of the contract
(quad_common/ros/contract.py) a vehicle that breaks it (test/broken_vehicle.py) fails
check-vehicle on that item by name, and ``quad-sitl run`` refuses it with one line naming it,
exit 1, no traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from quad_sitl import vehicle_check as vc
from quad_sitl.testing import private_domain_id

pytestmark = pytest.mark.graph

BROKEN = str(Path(__file__).with_name("broken_vehicle.py"))
ROOT = Path(__file__).resolve().parents[1]

#: defect, mode, the check-vehicle item that fails, what run's one line says
CASES = [
    ("no_odom", "lockstep", "odom type",
     "odom (publish, required in lockstep): not published by the vehicle"),
    ("odom_type", "lockstep", "odom type",
     "odom (publish, required in lockstep): type std_msgs/msg/String"),
    ("odom_best_effort", "lockstep", "odom QoS",
     "odom (publish, required in lockstep): the vehicle publishes best effort"),
    ("no_clock", "lockstep", "/clock type",
     "/clock (publish, required in lockstep): not published by the vehicle"),
    ("no_wrench", "lockstep", "wrench_cmd type",
     "wrench_cmd (accept, required in lockstep): not subscribed by the vehicle"),
    ("wrench_reliable", "realtime", "wrench_cmd QoS",
     "wrench_cmd (accept, required in realtime): the vehicle subscribes reliable"),
    ("dies", "lockstep", "odom type",
     "node quad_sim_node exited with code 1: broken vehicle: cannot reach the autopilot"),
]


@pytest.mark.parametrize("defect,mode,item,line", CASES, ids=[c[0] for c in CASES])
def test_check_vehicle_names_the_item_and_run_refuses_it(defect, mode, item, line):
    env = {"BROKEN_VEHICLE": defect}
    g = vc.vehicle_alone_graph(BROKEN, "check", domain_id=private_domain_id(), mode=mode,
                               env=env)
    with g:
        rep = vc.check(g.namespace, domain_id=g.domain_id, scenario="check", timeout_s=8.0,
                       mode=mode, label=f"broken vehicle {defect}, {mode}")
    print(rep.format())
    assert item in rep.failed(), rep.format()

    import os

    p = subprocess.run([sys.executable, "-m", "quad_sitl.cli", "run", "paper", "--vehicle",
                        BROKEN, "--mode", mode, "--duration", "2", "--start-timeout", "6",
                        "--quiet"], cwd=ROOT, capture_output=True, text=True, timeout=180,
                       env={**os.environ, **env})
    print(p.stdout, p.stderr)
    assert p.returncode == 1
    assert "Traceback" not in p.stderr + p.stdout
    err = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(err) == 1, err
    assert err[0].startswith("quad-sitl run: ") and line in err[0], err[0]
