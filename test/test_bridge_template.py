"""The bridge template's NED/FRD <-> ENU/FLU conversions (docs/interfaces.md, "Vehicle bridge")."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from quad_common.frames import body_to_world, quaternion_from_euler
from quad_sim_node import bridge_template as bt


def _mat(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def test_vectors():
    assert bt.ned_to_enu((1.0, 2.0, 3.0)) == (2.0, 1.0, -3.0)  # north 1, east 2, down 3
    assert bt.frd_to_flu((1.0, 2.0, 3.0)) == (1.0, -2.0, -3.0)


def test_attitude_round_trip_and_meaning():
    rng = np.random.default_rng(3)
    for _ in range(50):
        eta = rng.uniform([-1.0, -1.0, -math.pi], [1.0, 1.0, math.pi])
        q_enu_flu = quaternion_from_euler(*eta)
        q_ned_frd = bt.q_flu_enu_to_frd_ned(q_enu_flu)
        back = bt.q_frd_ned_to_flu_enu(q_ned_frd)
        assert abs(abs(np.dot(back, q_enu_flu)) - 1.0) < 1e-12  # same rotation (sign free)
        # a body vector means the same physical direction in both conventions
        v_flu = rng.normal(size=3)
        world_enu = np.array(body_to_world(eta, v_flu))
        world_ned = _mat(q_ned_frd) @ np.array(bt.flu_to_frd(v_flu))
        assert np.allclose(bt.ned_to_enu(world_ned), world_enu, atol=1e-12)


def test_level_north_facing_vehicle():
    """ENU yaw 90 deg (nose north) is NED yaw 0, and level stays level."""
    q_ned = bt.q_flu_enu_to_frd_ned(quaternion_from_euler(0.0, 0.0, math.pi / 2))
    assert np.allclose(np.abs(q_ned), (1.0, 0.0, 0.0, 0.0), atol=1e-12)


@pytest.mark.wallclock
@pytest.mark.graph
def test_the_template_flies_the_paper_scenario_in_realtime():
    """``run --vehicle template --mode realtime`` (issue 13: it waited for odom_outer and died;
    then its reliable wrench_cmd reader never matched the ADRC's best-effort writer; then it
    fell from the start, before its first wrench). Measured: max |e| 3.5 mm over 3.4 s."""
    p = subprocess.run([sys.executable, "-m", "quad_sitl.cli", "run", "paper", "--vehicle",
                        "template", "--mode", "realtime", "--duration", "5", "--quiet"],
                       cwd=Path(__file__).resolve().parents[1], capture_output=True, text=True,
                       timeout=300)
    print(p.stdout[-2000:], p.stderr[-2000:])
    assert p.returncode == 0, p.stderr
    line = next(ln for ln in p.stdout.splitlines() if "tracking over" in ln)
    assert float(line.split("max |e|")[1].split("m,")[0]) < 0.1


# ---- hand-worked examples of the conversions (quad_common.frames, docs/bridges.md)
def test_hand_worked_vectors():
    from quad_common import frames as f

    # 1 m north, 2 m east, 3 m below the origin = x 2 (east), y 1 (north), z -3 (down) in ENU
    assert f.ned_to_enu((1.0, 2.0, 3.0)) == (2.0, 1.0, -3.0)
    assert f.enu_to_ned((2.0, 1.0, -3.0)) == (1.0, 2.0, 3.0)
    # a hover thrust of 38 N along +z FLU is -38 N along z FRD; a +0.1 N m roll torque stays
    # +0.1 about x, a +0.2 N m (nose-left) yaw torque is -0.2 about z FRD
    assert f.flu_to_frd((0.0, 0.0, 38.0)) == (0.0, 0.0, -38.0)
    assert f.flu_to_frd((0.1, 0.05, 0.2)) == (0.1, -0.05, -0.2)


def test_hand_worked_attitudes():
    from quad_common import frames as f

    s = math.sqrt(0.5)
    # level, nose north: NED identity; in ENU that is yaw +90 deg about z: (cos 45, 0, 0, sin 45)
    # (q and -q are the same rotation: compared by |q1 . q2| = 1)
    same = lambda a, b: abs(abs(float(np.dot(a, b))) - 1.0) < 1e-12  # noqa: E731
    assert same(f.q_frd_ned_to_flu_enu((1.0, 0.0, 0.0, 0.0)), (s, 0.0, 0.0, s))
    # level, nose east: NED yaw +90 deg (cos 45, 0, 0, sin 45) is ENU identity (yaw 0)
    q = f.q_frd_ned_to_flu_enu((s, 0.0, 0.0, s))
    assert np.allclose(np.abs(q), (1.0, 0.0, 0.0, 0.0))
    # nose north, rolled right 30 deg (NED roll +30) is ENU yaw +90 deg with roll +30 deg (FLU x
    # forward: right wing down is a positive roll in both conventions)
    r = math.radians(30.0)
    q_ned = (math.cos(r / 2), math.sin(r / 2), 0.0, 0.0)
    want = quaternion_from_euler(r, 0.0, math.pi / 2)
    assert abs(abs(np.dot(f.q_frd_ned_to_flu_enu(q_ned), want)) - 1.0) < 1e-12


def test_px4_normalised_setpoints_and_guards():
    from quad_common import frames as f

    assert f.normalised_thrust_frd(26.0, 52.0) == (0.0, 0.0, -0.5)
    assert f.normalised_thrust_frd(80.0, 52.0) == (0.0, 0.0, -1.0)  # clipped
    assert f.normalised_thrust_frd(-1.0, 52.0) == (0.0, 0.0, 0.0)  # never negative thrust
    assert f.normalised_torque_frd((0.1, 0.1, 0.1), (0.2, 0.2, 0.05)) == (0.5, -0.5, -1.0)
    for bad in ((math.nan, 52.0), (10.0, 0.0), (math.inf, 52.0)):
        with pytest.raises(ValueError):
            f.normalised_thrust_frd(*bad)
    with pytest.raises(ValueError):
        f.normalised_torque_frd((math.nan, 0.0, 0.0), (1.0, 1.0, 1.0))
    assert f.check_unit_quaternion((1.0, 0.0, 0.0, 0.0)) == (1.0, 0.0, 0.0, 0.0)
    for bad in ((1.0, 0.1, 0.0, 0.0), (math.nan, 0.0, 0.0, 1.0)):
        with pytest.raises(ValueError):
            f.check_unit_quaternion(bad)
