"""Controller protection: thrust and tilt limits, anti-windup, ADRC torque limits, ESO fed the
applied torque."""

import math

import pytest

from quad_control.core import adrc, asmc
from quad_control.core.trajectory import Reference
from quad_sitl import scenario, sim

REF = Reference((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)


def test_thrust_limit_caps_u1_and_keeps_altitude_first():
    p = asmc.AsmcParams(max_thrust_n=30.0)
    st = asmc.AsmcState(3.0, (0.0, 0.0, 0.0))
    # far below and to the side: U_1 asks for much more than 30 N
    out, st2 = asmc.step(st, REF, (-3.0, 0.0, -5.0), (0.0, 0.0, 0.0), 0.01, p)
    assert out.saturated
    assert out.thrust_n == pytest.approx(30.0)
    assert math.hypot(*out.u1_n) == pytest.approx(30.0)
    assert out.u1_n[2] == pytest.approx(30.0)  # vertical first: nothing left for the horizontal
    assert st2 == st  # Delta_1_hat and m_hat frozen while saturated


def test_tilt_limit_and_integrators_run_when_not_saturated():
    p = asmc.AsmcParams(max_tilt_rad=0.2)
    st = asmc.AsmcState(2.0, (0.0, 0.0, 0.0))
    out, st2 = asmc.step(st, REF, (-5.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.01, p)
    tilt = math.atan2(math.hypot(out.u1_n[0], out.u1_n[1]), out.u1_n[2])
    assert out.saturated and tilt == pytest.approx(0.2)
    assert st2 == st
    out, st3 = asmc.step(st, REF, (-0.01, 0.0, 0.0), (0.0, 0.0, 0.0), 0.01, p)
    assert not out.saturated and st3 != st


def test_adrc_torque_limit_and_eso_uses_applied_torque():
    p = adrc.AdrcParams(torque_max_nm=(0.1, 0.1, 0.1))
    ctl = adrc.Adrc(p, 0.002)
    s0 = adrc.initial_state((0.0, 0.0, 0.0))
    out, s1 = ctl.step(s0, (0.5, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert out.saturated and out.tau_nm[0] == pytest.approx(0.1)
    # the next prediction integrates the torque it is told acted, not the one commanded
    _, a = ctl.step(s1, (0.5, 0.0, 0.0), (0.0, 0.0, 0.0))
    _, b = ctl.step(s1, (0.5, 0.0, 0.0), (0.0, 0.0, 0.0), applied_tau_nm=(0.0, 0.0, 0.0))
    assert a.z2[0] != b.z2[0]
    _, c = ctl.step(s1, (0.5, 0.0, 0.0), (0.0, 0.0, 0.0), applied_tau_nm=s1.tau_prev_nm)
    assert c == a


def test_lagged_rotors_need_the_applied_torque_in_the_eso():
    """The paper's gains with a 25 ms rotor lag: unstable within seconds when the ESO integrates
    the commanded torque, stable when it is fed the applied (lagged) one."""
    over = {"vehicle": {"motor_time_constant_s": 0.025}, "duration_s": 20.0}
    bad = sim.run(scenario.load("paper", over))
    good = sim.run(scenario.load("paper", {**over, "adrc": {"use_applied_torque": True}}))
    err = lambda tr: max(abs(tr["x_m"] - tr["x_ref_m"]).max(),  # noqa: E731
                         abs(tr["y_m"] - tr["y_ref_m"]).max())
    assert err(bad) > 1.0
    assert err(good) < 0.01


def test_applied_torque_feed_changes_nothing_on_ideal_actuators():
    over = {"duration_s": 3.0}
    a = sim.run(scenario.load("paper", over))
    b = sim.run(scenario.load("paper", {**over, "adrc": {"use_applied_torque": True}}))
    for c in ("x_m", "roll_rad", "tau_x_nm"):
        assert (a[c] == b[c]).all()


def test_event_boost_speeds_mass_adaptation_only_after_a_large_s_z():
    base = asmc.AsmcParams(gamma2=0.5)
    fast = asmc.AsmcParams(gamma2=0.5, event_gamma2_boost=10.0, event_threshold_m_s=0.2,
                           event_window_s=1.0)
    st = asmc.AsmcState(2.0, (0.0, 0.0, 0.0))
    below = (0.0, 0.0, -0.3)  # s_z = 0.9 m/s: an event
    _, a = asmc.step(st, REF, below, (0.0, 0.0, 0.0), 0.01, base)
    _, b = asmc.step(st, REF, below, (0.0, 0.0, 0.0), 0.01, fast)
    assert b.boost_s == 1.0 and a.boost_s == 0.0
    assert (b.mass_hat_kg - 2.0) == pytest.approx(10.0 * (a.mass_hat_kg - 2.0))
    # a small error: no trigger, the window runs down and the paper's law is back
    _, c = asmc.step(asmc.AsmcState(2.0, (0.0, 0.0, 0.0), 0.005), REF, (0.0, 0.0, -0.001),
                     (0.0, 0.0, 0.0), 0.01, fast)
    _, d = asmc.step(st, REF, (0.0, 0.0, -0.001), (0.0, 0.0, 0.0), 0.01, base)
    assert c.boost_s == 0.0 and c.mass_hat_kg == d.mass_hat_kg
