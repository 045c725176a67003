"""The vehicle-bridge conformance kit (quad-sitl check-vehicle) against real vehicle processes:
our sim and the MuJoCo vehicle pass; a deliberately broken vehicle fails with a named item."""

import subprocess
import sys
from pathlib import Path

import pytest

from quad_sitl.testing import check_vehicle, private_domain_id, vehicle_check  # noqa: F401

pytestmark = pytest.mark.graph

BROKEN = str(Path(__file__).with_name("broken_vehicle.py"))


@pytest.mark.parametrize("vehicle,namespace", [("sim", "/quad"), ("mujoco", "/uav2")])
def test_our_vehicles_pass(vehicle_check, vehicle, namespace):  # noqa: F811 - the fixture
    rep = vehicle_check(vehicle, namespace=namespace)
    print(rep.format())
    assert rep.passed, rep.format()
    names = [i.name for i in rep.items]
    for name in ("odom type", "frames", "odom rate", "stamps increasing",
                 "thrust step (+z body force: accelerates up)", "torque step yaw (+tau_z: +r)"):
        assert name in names
    # lockstep: the stamps are sim time on the configured tick, exactly
    assert "2.000 ms" in rep.item("odom rate").detail
    assert f"{namespace}/odom" in rep.item("odom type").detail


def _realtime_check(vehicle):
    """Realtime runs on the wall clock: on a loaded machine (other graphs at real-time
    priority) a vehicle can stall for tens of ms, which the checker reports as a FAIL of
    `odom continuity` or of a response item. One retry; both reports are printed."""
    rep = check_vehicle(vehicle, mode="realtime")
    print(rep.format())
    if not rep.passed:
        rep = check_vehicle(vehicle, mode="realtime")
        print(rep.format())
    return rep


@pytest.mark.wallclock
def test_sim_passes_in_realtime():
    rep = _realtime_check("sim")
    assert rep.passed, rep.format()
    assert rep.item("/clock type").optional  # a realtime vehicle publishes no /clock


def test_wrong_frame_fails_the_frames_item(tmp_path):
    """Started as an arbitrary executable (a shell script), as --vehicle PATH allows."""
    exe = tmp_path / "my_vehicle"
    exe.write_text(f'#!/bin/sh\nexec "{sys.executable}" "{BROKEN}" "$@"\n')
    exe.chmod(0o755)
    rep = check_vehicle(str(exe), env={"BROKEN_VEHICLE": "frame"})
    print(rep.format())
    assert not rep.passed
    assert rep.failed() == ["frames"]
    assert "'map'/'base_link'" in rep.item("frames").detail


def test_thrust_sign_flip_fails_the_response_items():
    rep = check_vehicle(BROKEN, env={"BROKEN_VEHICLE": "thrust_sign"})
    print(rep.format())
    assert set(rep.failed()) == {"hover (thrust m g: holds)",
                                 "thrust step (+z body force: accelerates up)"}
    assert rep.item("frames").ok and rep.item("gravity (no thrust: falls at g, z up)").ok


def test_cli_exit_codes_and_report():
    """quad-sitl vehicle + quad-sitl check-vehicle as a user runs them: exit 0 and PASS lines;
    against an empty domain: exit 1 with a FAIL naming odometry."""
    from quad_sitl import vehicle_check as vc

    domain = private_domain_id()
    g = vc.vehicle_alone_graph("sim", "check", domain_id=domain)
    with g:
        out = subprocess.run([sys.executable, "-m", "quad_sitl.cli", "check-vehicle",
                              "--domain-id", str(domain)], capture_output=True, text=True,
                             timeout=180)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "check-vehicle: PASS" in out.stdout and "FAIL" not in out.stdout
    empty = subprocess.run([sys.executable, "-m", "quad_sitl.cli", "check-vehicle",
                            "--domain-id", str(private_domain_id()), "--timeout", "3"],
                           capture_output=True, text=True, timeout=60)
    assert empty.returncode == 1
    assert "FAIL  odom received" in empty.stdout


def test_paper_scenario_on_the_mujoco_vehicle():
    """`quad-sitl run --vehicle mujoco`: the tuned paper scenario, 120 s (all three payload
    events and the whole steady-state window), closed loop through the four-process graph with
    MuJoCo as the physics. The issue's bar: X, Y, Z <= 0.02 m and attitude <= 0.5 deg. Measured:
    X 0.00252 m, Y 0.00250 m, Z 0.00004 m, 0.032 deg (our own plant: the same to 0.0001 m).
    It also flies the same trajectory as the in-process run on our RK4 plant: measured gap
    6.5e-5 m in position over the 120 s (bound 2 mm)."""
    import numpy as np

    from quad_sitl import scenario, sim
    from quad_sitl.testing import run_scenario

    res = run_scenario("paper", vehicle="mujoco")
    assert res.exit_code == 0, res.reason
    assert res.sim_s == pytest.approx(120.0)
    ss = res.results["steady_state"]
    print({a: ss["max_abs_error_m"][a] for a in "xyz"}, ss["max_attitude_error_deg"])
    for a in "xyz":
        assert ss["max_abs_error_m"][a] <= 0.02
    assert ss["max_attitude_error_deg"] <= 0.5
    assert len(res.event_times) == 3
    tr = sim.run(scenario.load("paper"))
    gap = max(float(np.max(np.abs(res.data[f"{a}_m"] - tr[f"{a}_m"]))) for a in "xyz")
    print(f"max |MuJoCo graph - RK4 in-process| position: {gap:.2e} m")
    assert gap < 2e-3


@pytest.mark.wallclock
def test_bridge_template_passes_in_realtime():
    """The minimal bridge of docs/interfaces.md (a NED/FRD vehicle behind it) keeps the
    contract: frames, rates, stamps, latency, the wrench moves it the right way."""
    rep = _realtime_check("template")
    assert rep.passed, rep.format()
