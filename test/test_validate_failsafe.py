"""The ROS-free validation rules and failsafe state machine, in-process."""

import math

import pytest

from quad_common import validate as v
from quad_control.core import failsafe as fs

P = v.ValidationParams()
GOOD_ODOM = ((1.0, -2.0, 3.0), (1.0, 0.0, 0.0, 0.0), (0.1, 0.2, 0.3), (0.01, 0.02, 0.03))


def test_good_messages_pass():
    assert v.check_odometry(*GOOD_ODOM, P) is None
    assert v.check_reference((0, 0, 1), (0, 0, 0), (0, 0, 0), 0.5, 0.1, P) is None
    assert v.check_thrust(20.0, P) is None
    assert v.check_wrench((0, 0, 20.0), (0.1, -0.1, 0.0), P) is None
    assert v.check_frame("frame_id", "world", "world") is None
    assert v.check_stamp(5, 5) is None and v.check_stamp(6, 5) is None
    assert v.check_stamp(0, None) is None


@pytest.mark.parametrize("index,field,value,match", [
    (0, 1, math.nan, r"position\[1\] is nan \(not finite\)"),
    (0, 2, math.inf, r"position\[2\] is inf"),
    (0, 0, 1000.5, r"\|position\[0\]\| = 1000.5 m exceeds 1000 m"),
    (2, 0, -math.inf, r"linear velocity\[0\] is -inf"),
    (3, 2, 50.01, r"\|angular velocity\[2\]\| = 50.01 rad/s exceeds 50 rad/s"),
    (1, 0, 1.01, r"orientation norm 1.01 is not 1 \(tolerance 0.001\)"),
    (1, 3, math.nan, r"orientation\[3\] is nan"),
])
def test_bad_odometry_is_rejected_naming_the_field(index, field, value, match):
    msg = [list(x) for x in GOOD_ODOM]
    msg[index][field] = value
    reason = v.check_odometry(*msg, P)
    assert reason is not None
    assert __import__("re").search(match, reason), reason


def test_limits_are_parameters():
    loose = v.ValidationParams(max_abs_position_m=5000.0, max_abs_rate_rad_s=100.0)
    msg = ((2000.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0, 0, 0), (60.0, 0, 0))
    assert v.check_odometry(*msg, P) is not None
    assert v.check_odometry(*msg, loose) is None


def test_other_rules():
    assert "thrust -1 N is outside [0, 1000] N" in v.check_thrust(-1.0, P)
    assert "not finite" in v.check_thrust(math.nan, P)
    assert "torque[1]" in v.check_wrench((0, 0, 10.0), (0, 1e3, 0), P)
    assert "force[0] is nan" in v.check_wrench((math.nan, 0, 10.0), (0, 0, 0), P)
    assert v.check_frame("frame_id", "map", "world") == "frame_id is 'map', expected 'world'"
    assert v.check_stamp(4, 5).startswith("stamp went backwards: t=0.000000 s after")
    assert "yaw rate" in v.check_reference((0, 0, 1), (0, 0, 0), (0, 0, 0), 0.0, 99.0, P)
    assert "acceleration[2]" in v.check_reference((0, 0, 1), (0, 0, 0), (0, 0, 1e3), 0, 0, P)
    assert v.check_mass("m", 0.0) and v.check_mass("m", math.inf) and v.check_mass("m", 1.0) is None


@pytest.mark.parametrize("carried,delta,match", [
    (1.0, 0.5, None),
    (1.0, -1.0, None),
    (1.0, -1.5, r"releases 1.5 kg but only 1 kg is carried"),
    (0.0, -5.0, r"releases 5 kg but only 0 kg is carried \(total would be -4.125 kg"),
    (3.0, 1.2, r"total mass would be 5.075 kg, above the maximum take-off mass 5 kg"),
    (1.0, math.nan, r"not finite"),
])
def test_payload_change(carried, delta, match):
    why = v.payload_change_error(carried, delta, 0.875, 5.0)
    if match is None:
        assert why is None
    else:
        assert why is not None and __import__("re").search(match, why), why


def test_rejections_count_per_topic():
    r = v.Rejections()
    r.add("odom", "a")
    r.add("odom", "b")
    r.add("reference", "c")
    assert r.total == 3
    assert r.values() == {"rejected_messages": 3, "rejected/odom": 2, "rejected/reference": 1,
                          "last_rejection": "reference: c"}


# ---------------------------------------------------------------------------- failsafe
FP = fs.FailsafeParams(hold_s=1.0, recover_samples=3)


def test_not_armed_before_the_first_nominal_step():
    s = fs.update(fs.FailsafeState(), 0.0, False, "nothing yet", FP)
    assert s.mode == fs.NOMINAL and not s.armed
    s = fs.update(s, 0.01, True, "", FP)
    assert s.armed and s.mode == fs.NOMINAL


def test_engage_hold_descend_and_recover_only_on_consistent_data():
    s = fs.update(fs.FailsafeState(), 0.0, True, "", FP)
    s = fs.update(s, 1.0, False, "setpoints silent", FP)
    assert (s.mode, s.cause, s.engaged, s.since_s) == (fs.HOLD, "setpoints silent", 1, 1.0)
    s = fs.update(s, 1.5, False, "setpoints silent", FP)
    assert s.mode == fs.HOLD
    s = fs.update(s, 2.0, False, "setpoints silent", FP)
    assert s.mode == fs.DESCEND and s.since_s == 2.0
    # two fresh samples, then a stale one: the count starts again
    for t in (2.1, 2.2):
        s = fs.update(s, t, True, "", FP)
    assert s.mode == fs.DESCEND and s.fresh == 2
    s = fs.update(s, 2.3, False, "stale", FP)
    assert s.fresh == 0
    for t in (2.4, 2.5):
        s = fs.update(s, t, True, "", FP)
    assert s.mode == fs.DESCEND
    s = fs.update(s, 2.6, True, "", FP)
    assert s.mode == fs.NOMINAL and s.engaged == 1
    assert fs.values(s, 3.0)["failsafe"] == "nominal"


def test_failsafe_commands():
    hold = fs.FailsafeState(mode=fs.HOLD, armed=True)
    roll, pitch, yaw, thrust = fs.command(hold, 2.0, 0.7, 0.3, FP, 9.81)
    assert (roll, pitch, yaw) == (0.0, 0.0, 0.7)
    assert thrust == pytest.approx(2.0 * 9.81)  # hover thrust from m_hat
    down = fs.FailsafeState(mode=fs.DESCEND, armed=True)
    # at the descent rate: hover thrust; slower: less thrust; rising fast: floored
    assert fs.command(down, 2.0, 0.0, -FP.descent_rate_m_s, FP)[3] == pytest.approx(2 * 9.81)
    assert fs.command(down, 2.0, 0.0, 0.0, FP)[3] == pytest.approx(
        2.0 * (9.81 - FP.descent_gain_1_s * FP.descent_rate_m_s))
    assert fs.command(down, 2.0, 0.0, 50.0, FP)[3] == pytest.approx(0.5 * 2 * 9.81)
    assert fs.command(down, 2.0, 0.0, None, FP)[3] == pytest.approx(0.95 * 2 * 9.81)
    with pytest.raises(ValueError, match="finite mass > 0"):
        fs.command(hold, math.nan, 0.0, None, FP)
    assert fs.stale(100, None, 1.0) and fs.stale(2_000_000_002, 1, 2.0)
    assert not fs.stale(2_000_000_000, 0, 2.0)


def test_descent_closed_loop_reaches_the_descent_rate():
    """Point mass under the descent law: v_z converges to -descent_rate (ground truth)."""
    s = fs.FailsafeState(mode=fs.DESCEND, armed=True)
    m, g, vz, dt = 2.0, 9.81, 0.0, 0.002
    for _ in range(5000):
        thrust = fs.command(s, m, 0.0, vz, FP, g)[3]
        vz += (thrust / m - g) * dt
    assert vz == pytest.approx(-FP.descent_rate_m_s, abs=1e-6)


# ---------------------------------------------------------------------------- ROS parameters
@pytest.mark.parametrize("name,value,match", [
    ("validation.max_abs_position_m", -1.0,
     r"validation\.max_abs_position_m: -1\.0 is out of range \[1\.0, 10000000\.0\] m"),
    ("failsafe.hold_s", "x", r"failsafe\.hold_s: 'x' is not a number"),
    ("failsafe.recover_samples", 0, r"failsafe\.recover_samples: 0 is out of range"),
])
def test_validation_and_failsafe_limits_are_validated_ros_parameters(name, value, match):
    import rclpy
    from rclpy.parameter import Parameter

    from quad_common.params import ParamError
    from quad_control.nodes.adrc_attitude_node import AdrcAttitudeNode
    from quad_sitl.testing import private_domain_id

    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=private_domain_id())
    try:
        with pytest.raises(ParamError, match=match):
            AdrcAttitudeNode(context=ctx, parameter_overrides=[Parameter(name, value=value)])
        node = AdrcAttitudeNode(context=ctx, parameter_overrides=[
            Parameter("validation.max_abs_rate_rad_s", value=80.0)])
        assert node.guard.limits.max_abs_rate_rad_s == 80.0
        assert node.guard.failsafe == fs.FailsafeParams()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
