"""check-vehicle's PASS means ``run --vehicle`` works: per item of the contract
(quad_common/ros/contract.py) a vehicle that breaks it (test/broken_vehicle.py) fails
check-vehicle on that item by name, and ``quad-sitl run`` refuses it with one line naming it,
exit 1, no traceback."""

from __future__ import annotations

import os
import subprocess
import sys
import time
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



def _wait_for_the_vehicle(g, timeout_s=60.0):
    """Until the broken vehicle has made its endpoints (its log says so) or exited: on a loaded
    machine its start-up alone can outlast the check's timeout."""
    p = g.procs[0]
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and p.popen.poll() is None:
        if "deliberately broken vehicle" in p.tail(50):
            return
        time.sleep(0.05)


def _start_timeout_s(defect) -> str:
    """``run --start-timeout``: a missing endpoint is judged when the timeout ends, and its line
    is true whether the vehicle is broken or only slow to start, so a short one does; a wrong
    endpoint or an exit is refused as soon as it shows, so a long one costs nothing but keeps a
    slow start from being taken for a missing endpoint."""
    return "6" if defect.startswith("no_") else "60"


@pytest.mark.parametrize("defect,mode,item,line", CASES, ids=[c[0] for c in CASES])
def test_check_vehicle_names_the_item_and_run_refuses_it(defect, mode, item, line):
    env = {"BROKEN_VEHICLE": defect}
    g = vc.vehicle_alone_graph(BROKEN, "check", domain_id=private_domain_id(), mode=mode,
                               env=env)
    with g:
        _wait_for_the_vehicle(g)
        rep = vc.check(g.namespace, domain_id=g.domain_id, scenario="check", timeout_s=8.0,
                       mode=mode, label=f"broken vehicle {defect}, {mode}")
    print(rep.format())
    assert item in rep.failed(), rep.format()

    p = subprocess.run([sys.executable, "-m", "quad_sitl.cli", "run", "paper", "--vehicle",
                        BROKEN, "--mode", mode, "--duration", "2",
                        "--start-timeout", _start_timeout_s(defect), "--quiet"],
                       cwd=ROOT, capture_output=True, text=True, timeout=180,
                       env={**os.environ, **env})
    print(p.stdout, p.stderr)
    assert p.returncode == 1
    assert "Traceback" not in p.stderr + p.stdout
    err = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(err) == 1, err
    assert err[0].startswith("quad-sitl run: ") and line in err[0], err[0]
