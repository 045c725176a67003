"""Vehicle realism: rotor lag, rotor-speed limits, Dryden gusts, sensor model (seeded)."""

import math

import numpy as np
import pytest

from quad_common.params import ParamError
from quad_sim_node.core import plant, vehicle
from quad_sim_node.core.disturbances import Disturbances, Wind, WindParams
from quad_sim_node.core.sensors import SensorModel, SensorParams
from quad_sitl import scenario

NO_DIST = Disturbances()


def _lag_response(model, tau_m=0.025, dt=1e-3):
    veh = vehicle.VehicleParams(actuator_model=model, motor_time_constant_s=tau_m,
                                rotor_speed_max_rad_s=1327.0)
    s = plant.initial_state(veh, 0.0)
    t_hover = veh.mass_kg * veh.gravity_m_s2
    t_cmd = t_hover + 4.0
    out = []
    for _ in range(200):
        s, app = plant.step(s, t_cmd, (0.0, 0.0, 0.0), dt, veh, NO_DIST)
        out.append(app.thrust_n)
    return np.array(out), t_hover, t_cmd, s, veh


@pytest.mark.parametrize("model", ["ideal", "rotors"])
def test_rotor_lag_step_reaches_63_percent_at_tau(model):
    thrust, t0, t1, _, _ = _lag_response(model)
    # applied thrust of step i is the mean over [i, i+1] ms; index 24 ends at t = 25 ms
    frac = (thrust - t0) / (t1 - t0)
    if model == "ideal":  # the wrench itself is lagged: exactly 1 - exp(-t / tau)
        t_mid = (np.arange(200) + 0.5) * 1e-3
        np.testing.assert_allclose(frac, 1.0 - np.exp(-t_mid / 0.025), atol=2e-4)
    else:  # the speeds are lagged; thrust ~ Omega^2 rises a little faster than 1 - exp
        assert 0.60 < frac[24] < 0.70
    assert frac[0] < 0.05 and frac[-1] > 0.99


def test_rotor_lag_zero_is_the_unlagged_model():
    veh = vehicle.VehicleParams()
    s = plant.initial_state(veh, 1.0)
    assert s.actuator is None
    s2, app = plant.step(s, 20.0, (0.01, 0.0, 0.0), 1e-3, veh, NO_DIST)
    assert app.thrust_n == 20.0 and app.tau_nm == (0.01, 0.0, 0.0)


def test_rotor_speeds_stay_in_limits_and_saturation_is_reported():
    veh = vehicle.VehicleParams(actuator_model="rotors", motor_time_constant_s=0.02,
                                rotor_speed_max_rad_s=1100.0)
    s = plant.initial_state(veh, 2.0)
    sat = []
    for _ in range(300):
        s, app = plant.step(s, 80.0, (0.0, 0.0, 0.6), 1e-3, veh, NO_DIST)
        sat.append(app.saturated)
        assert all(0.0 <= o <= 1100.0 + 1e-9 for o in s.actuator)
    assert all(sat)
    assert app.thrust_n == pytest.approx(veh.max_thrust_n, rel=1e-3)  # all rotors at Omega_max
    assert abs(app.tau_nm[2]) < 1e-6  # no yaw left once every rotor is at the limit


def test_lagged_hover_is_an_equilibrium():
    veh = vehicle.VehicleParams(actuator_model="rotors", motor_time_constant_s=0.025,
                                rotor_speed_max_rad_s=1327.0)
    s = plant.initial_state(veh, 1.0)
    t = (veh.mass_kg + 1.0) * veh.gravity_m_s2
    for _ in range(100):
        s, _ = plant.step(s, t, (0.0, 0.0, 0.0), 1e-3, veh, NO_DIST)
    assert max(abs(v) for v in s.x) < 1e-9


def test_payload_change_moves_cog_and_inertia():
    veh = vehicle.VehicleParams()
    s = plant.initial_state(veh, 0.0)
    s = plant.change_payload(s, veh, 2.0, (0.0, 0.0, -0.1))
    assert s.inertia[0] == pytest.approx(veh.ixx_kg_m2 + 2.0 * 0.01)
    assert s.inertia[2] == pytest.approx(veh.izz_kg_m2)
    s = plant.change_payload(s, veh, -2.0)
    assert s.inertia[0] == pytest.approx(veh.ixx_kg_m2)


def _wind(**kw):
    p = WindParams(**{"sigma_m_s": (1.0, 1.0, 0.5), "length_scale_m": (44.0, 44.0, 6.0),
                      "airspeed_m_s": 4.0, "seed": 3, **kw})
    return p, Wind(p)


def test_dryden_gust_variance_and_correlation_time():
    p, w = _wind()
    t = np.arange(0, 4000.0, 0.01)
    g = np.array([w.gust_m_s(ti) for ti in t])
    np.testing.assert_allclose(g.std(axis=0), p.sigma_m_s, rtol=0.15)
    assert np.all(np.abs(g.mean(axis=0)) < 0.3 * np.array(p.sigma_m_s))
    # autocorrelation at one correlation time L / V is exp(-1)
    for i in range(3):
        lag = int(round(p.length_scale_m[i] / p.airspeed_m_s / 0.01))
        x = g[:, i] - g[:, i].mean()
        r = np.dot(x[:-lag], x[lag:]) / np.dot(x, x)
        assert r == pytest.approx(math.exp(-1.0), abs=0.12)


def test_dryden_spectrum_is_first_order():
    p, w = _wind(length_scale_m=(4.0, 4.0, 4.0), sample_hz=50.0)
    t = np.arange(0, 2000.0, 0.02)
    x = np.array([w.gust_m_s(ti)[0] for ti in t])
    f = np.fft.rfftfreq(len(x), 0.02)
    psd = np.abs(np.fft.rfft(x)) ** 2
    corner = p.airspeed_m_s / p.length_scale_m[0] / (2 * math.pi)  # 0.16 Hz
    low = psd[(f > 0.01) & (f < corner / 4)].mean()
    high = psd[(f > 8 * corner) & (f < 12 * corner)].mean()
    # a first-order spectrum falls by 1 + (f / f_c)^2: ~100x at 10 f_c
    assert 40 < low / high < 250


def test_wind_is_deterministic_for_a_seed_and_order_free():
    _, a = _wind()
    _, b = _wind()
    ts = [0.0, 0.0005, 3.3, 100.0, 7.0]
    first = [a.force_w_n(t) for t in ts]
    assert [b.force_w_n(t) for t in reversed(ts)][::-1] == first
    _, c = _wind(seed=4)
    assert c.force_w_n(3.3) != first[2]


def test_mean_wind_force_is_quadratic_drag():
    p = WindParams(mean_m_s=(3.0, 0.0, 0.0), drag_area_m2=(0.1, 0.1, 0.1))
    f = Wind(p).force_w_n(5.0)
    assert f[0] == pytest.approx(0.5 * 1.225 * 0.1 * 9.0) and f[1] == 0.0


def test_sensor_delay_shifts_by_the_stated_steps():
    sm = SensorModel(SensorParams(delay_s=0.005), physics_hz=1000)
    assert sm.delay_steps == 5
    for k in range(20):
        sm.push((float(k),) + (0.0,) * 11)
        if k >= 5:
            assert sm.measure()[0] == float(k - 5)


def test_sensor_noise_bias_statistics_and_seed():
    p = SensorParams(pos_noise_m=0.01, vel_noise_m_s=0.02, att_noise_rad=0.0035,
                     att_bias_rad=(0.002, 0.0, 0.0), seed=5)
    a, b = SensorModel(p, 1000), SensorModel(p, 1000)
    rows_a, rows_b = [], []
    for _ in range(5000):
        for sm, rows in ((a, rows_a), (b, rows_b)):
            sm.push((0.0,) * 12)
            rows.append(sm.measure())
    ra = np.array(rows_a)
    assert rows_a == rows_b
    np.testing.assert_allclose(ra.std(axis=0)[[0, 3, 6, 9]], [0.01, 0.02, 0.0035, 0.0], atol=1e-3)
    assert ra[:, 6].mean() == pytest.approx(0.002, abs=2e-4)
    c = SensorModel(SensorParams(pos_noise_m=0.01, seed=6), 1000)
    c.push((0.0,) * 12)
    assert c.measure() != rows_a[0]


def test_ideal_sensor_returns_the_state_itself():
    sm = SensorModel(SensorParams(), 1000)
    x = tuple(float(i) for i in range(12))
    sm.push(x)
    assert sm.measure() is x


def test_scenario_sections_validate():
    sc = scenario.load("realistic")
    assert sc.vehicle.motor_time_constant_s == 0.025 and sc.disturbances.wind is not None
    assert sc.sensors.delay_s == 0.005 and sc.payload.initial_kg == 3.0  # base of base merged
    with pytest.raises(ParamError, match="sensors.delay_s"):
        scenario.load("realistic", {"sensors": {"delay_s": -1.0}})
    with pytest.raises(ParamError, match="disturbances.wind.sigma_m_s"):
        scenario.load("realistic", {"disturbances": {"wind": {"sigma_m_s": [1, 2]}}})
    paper = scenario.load("paper")
    assert paper.sensors.ideal and paper.disturbances.wind is None
    assert paper.vehicle.motor_time_constant_s == 0.0
