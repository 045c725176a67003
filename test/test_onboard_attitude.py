"""The vehicle's onboard attitude + rate loop (quad_sim_node.core.onboard_attitude): the
direction and settling of an attitude step on a rigid body, the rate and tilt limits, zero error
gives zero torque."""

import math

import pytest

from quad_common.frames import euler_from_quaternion, quat_multiply, quaternion_from_euler
from quad_sim_node.core import onboard_attitude as oa

H_S = 0.002  # the paper scenario's inner period (500 Hz)
J = (9.506e-3, 9.506e-3, 1.658e-2)


def _fly(q_sp, seconds, params=None, q0=(1.0, 0.0, 0.0, 0.0)):
    """A free rigid body (diagonal J) under the loop: q' = q (0, w) / 2, J w' = tau - w x J w.
    Returns the attitudes and the rate setpoints, one per period."""
    p = params or oa.OnboardAttitudeParams()
    loop = oa.OnboardLoop(p, H_S)
    q, w = q0, (0.0, 0.0, 0.0)
    qs, rates = [], []
    n_sub = 10
    for _ in range(int(round(seconds / H_S))):
        out = loop.step(q_sp, 10.0, q, w)
        tau = out.tau_nm
        for _ in range(n_sub):  # semi-implicit Euler, 0.2 ms
            dt = H_S / n_sub
            jw = tuple(J[i] * w[i] for i in range(3))
            cross = (w[1] * jw[2] - w[2] * jw[1], w[2] * jw[0] - w[0] * jw[2],
                     w[0] * jw[1] - w[1] * jw[0])
            w = tuple(w[i] + dt * (tau[i] - cross[i]) / J[i] for i in range(3))
            dq = quat_multiply(q, (0.0, *w))
            q = tuple(q[i] + 0.5 * dt * dq[i] for i in range(4))
            n = math.sqrt(sum(c * c for c in q))
            q = tuple(c / n for c in q)
        qs.append(q)
        rates.append(out.rate_sp_rad_s)
    return qs, rates


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_attitude_step_turns_the_right_way_and_settles(axis, sign):
    eta_d = [0.0, 0.0, 0.0]
    eta_d[axis] = sign * math.radians(20.0)
    qs, _ = _fly(quaternion_from_euler(*eta_d), 3.0)
    eta = [euler_from_quaternion(*q) for q in qs]
    # the first 50 ms move toward the setpoint, the others stay put
    early = eta[25]
    assert sign * early[axis] > math.radians(0.5), early
    for j in range(3):
        if j != axis:
            assert abs(early[j]) < math.radians(0.5), (j, early)
    # settled: within 0.2 deg over the last second, overshoot below 25 %
    for e in eta[-500:]:
        assert abs(e[axis] - eta_d[axis]) < math.radians(0.2), e
    assert max(sign * e[axis] for e in eta) < 1.25 * math.radians(20.0)


def test_rate_setpoint_limit_holds():
    p = oa.OnboardAttitudeParams()
    # 170 deg in roll, pitch and yaw at once: the P term asks far beyond the limits
    for eta_d in ((3.0, 0.0, 0.0), (0.0, 1.5, 0.0), (0.0, 0.0, 3.0), (-3.0, -1.5, -3.0)):
        rs = oa.attitude_rate_setpoint((1.0, 0.0, 0.0, 0.0), quaternion_from_euler(*eta_d), p)
        for i in range(3):
            assert abs(rs[i]) <= p.rate_max_rad_s[i] + 1e-12
    rs = oa.attitude_rate_setpoint((1.0, 0.0, 0.0, 0.0), quaternion_from_euler(0.0, 0.0, 3.0), p)
    assert rs[2] == pytest.approx(math.radians(200.0))
    # and through a flight: a 90 deg yaw step never asks more than 200 deg/s
    _, rates = _fly(quaternion_from_euler(0.0, 0.0, math.radians(90.0)), 1.0)
    assert max(abs(r[2]) for r in rates) == pytest.approx(math.radians(200.0))


def test_small_error_rate_setpoint_is_the_p_gain_times_the_error():
    p = oa.OnboardAttitudeParams()
    e = math.radians(1.0)
    rs = oa.attitude_rate_setpoint((1.0, 0.0, 0.0, 0.0), quaternion_from_euler(e, 0.0, 0.0), p)
    assert rs[0] == pytest.approx(6.5 * e, rel=1e-4)
    rs = oa.attitude_rate_setpoint((1.0, 0.0, 0.0, 0.0), quaternion_from_euler(0.0, 0.0, e), p)
    # the yaw weight mixes w e in, the gain is MC_YAW_P / w: the linear gain is MC_YAW_P
    assert rs[2] == pytest.approx(2.8 * e, rel=1e-3)


def test_zero_error_gives_zero_torque():
    p = oa.OnboardAttitudeParams()
    q = quaternion_from_euler(0.1, -0.2, 0.7)
    st = oa.initial_state()
    for _ in range(10):
        out, st = oa.step(st, oa.OnboardAttitudeInputs(q, 12.0, q, (0.0, 0.0, 0.0)), H_S, p)
        assert out.tau_nm == pytest.approx((0.0, 0.0, 0.0), abs=1e-15)
        assert out.thrust_n == 12.0
    assert st.rate_int == pytest.approx((0.0, 0.0, 0.0), abs=1e-15)


def test_torque_is_inertia_times_the_rate_law():
    p = oa.OnboardAttitudeParams(rate_i_1_s2=(0.0, 0.0, 0.0), inertia_kg_m2=(0.02, 0.03, 0.04))
    q = (1.0, 0.0, 0.0, 0.0)
    out, _ = oa.step(oa.initial_state(), oa.OnboardAttitudeInputs(q, 5.0, q, (0.1, -0.2, 0.3)),
                     H_S, p)
    for i, (w, kp) in enumerate(zip((0.1, -0.2, 0.3), p.rate_p_1_s)):
        assert out.tau_nm[i] == pytest.approx(p.inertia_kg_m2[i] * kp * (-w))


def test_tilt_limit():
    p = oa.OnboardAttitudeParams()
    q = oa.limit_tilt(quaternion_from_euler(math.radians(60.0), 0.0, 0.5), p.tilt_max_rad)
    assert oa.tilt(q) == pytest.approx(math.radians(45.0))
    roll, pitch, yaw = euler_from_quaternion(*q)
    assert roll == pytest.approx(math.radians(45.0), abs=1e-9)
    assert yaw == pytest.approx(0.5, abs=1e-9)
    q_ok = quaternion_from_euler(0.3, 0.2, 0.1)
    assert oa.limit_tilt(q_ok, p.tilt_max_rad) == q_ok


def test_bad_inputs_are_refused_with_a_reason():
    p = oa.OnboardAttitudeParams()
    q = (1.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="dt_s"):
        oa.step(oa.initial_state(), oa.OnboardAttitudeInputs(q, 1.0, q, (0, 0, 0)), 0.0, p)
    with pytest.raises(ValueError, match="not a rotation"):
        oa.step(oa.initial_state(), oa.OnboardAttitudeInputs((0, 0, 0, 0), 1.0, q, (0, 0, 0)),
                H_S, p)


def test_paper_scenario_through_the_vehicle_loop_in_process():
    """ASMC outer loop + the vehicle's onboard loop (no ADRC) on the paper scenario, its
    disturbances and its three payload events brought forward into 40 s (the full 120 s takes
    ~90 s; measured there: see docs/interfaces.md, "Attitude-level vehicles"). The acceptance
    figure of issue 13: X, Y, Z <= 2 cm after 15 s."""
    from quad_sitl import metrics, scenario, sim

    sc = scenario.load("paper", overrides={"payload": {"events": [
        {"t_s": 18.0, "delta_kg": -1.5}, {"t_s": 25.0, "delta_kg": 1.0},
        {"t_s": 32.0, "delta_kg": -2.5}]}})
    tr = sim.run(sc, duration_s=40.0, attitude_loop="vehicle")
    r = metrics.compute(tr.data, [e.t_s for e in sc.events])
    ss = r["steady_state"]["max_abs_error_m"]
    print("in-process, vehicle loop: max steady-state error (mm)",
          {a: round(v * 1e3, 2) for a, v in ss.items()})
    for a in "xyz":
        assert ss[a] <= 0.02, (a, ss)
    assert tr["mass_kg"][-1] == pytest.approx(0.875)  # every event flown
    assert r["steady_state"]["window"]["samples"] >= 900  # 15-18, 23-25, 30-32, 37-40 s


def test_vehicle_loop_refuses_a_batch_and_an_unknown_loop():
    from quad_sitl import scenario, sim

    sc = scenario.load("paper")
    with pytest.raises(ValueError, match="attitude_loop"):
        sim.run(sc, duration_s=0.1, attitude_loop="nope")
    with pytest.raises(ValueError, match="batch"):
        sim.run(sc, duration_s=0.1, attitude_loop="vehicle", batch=2)


def test_tilt_limit_of_an_upside_down_setpoint():
    """180 deg of tilt: the shortest rotation e3 -> e_z is not defined; the limit still gives a
    setpoint at the limit (about x), never a refusal mid-flight."""
    p = oa.OnboardAttitudeParams()
    q = oa.limit_tilt(quaternion_from_euler(math.pi, 0.0, 0.3), p.tilt_max_rad)
    assert oa.tilt(q) == pytest.approx(p.tilt_max_rad)
