"""Trajectories (C^2, the paper's helix from 15 s), scenarios (validation), metrics, CLI errors."""

import math
import subprocess
import sys

import numpy as np
import pytest

from quad_common.params import ParamError
from quad_control.core import trajectory
from quad_sitl import metrics, scenario

TRAJS = [
    trajectory.Helix(),
    trajectory.FigureEight(),
    trajectory.Hover(),
    trajectory.Waypoints(points=((2.0, (1.0, 0.0, 2.0), 0.0), (8.0, (1.0, 1.0, 3.0), 0.5))),
]


def _sampled(tr, t):
    r = [tr.sample(float(x)) for x in t]
    return (np.array([q.pos_m for q in r]), np.array([q.vel_m_s for q in r]),
            np.array([q.acc_m_s2 for q in r]))


@pytest.mark.parametrize("tr", TRAJS, ids=lambda t: type(t).__name__)
def test_reference_starts_at_rest_and_is_c2(tr):
    p, v, a = _sampled(tr, [0.0])
    np.testing.assert_allclose(p[0], (0, 0, 0), atol=1e-12)
    np.testing.assert_allclose(v[0], (0, 0, 0), atol=1e-12)
    h = 1e-4
    t = np.arange(0.0, 30.0, 0.05)
    p, v, a = _sampled(tr, t)
    p2, v2, a2 = _sampled(tr, t + h)
    # velocity and acceleration are the derivatives (so position is C^1 and velocity C^1) ...
    np.testing.assert_allclose((p2 - p) / h, v, atol=2e-3)
    np.testing.assert_allclose((v2 - v) / h, a, atol=2e-2)
    # ... and acceleration is continuous: no jumps between neighbouring samples
    ta = np.arange(0.0, 30.0, 1e-3)
    _, _, aa = _sampled(tr, ta)
    assert np.max(np.abs(np.diff(aa, axis=0))) < 1e-2


def test_helix_equals_the_paper_formula_from_15_s():
    tr = trajectory.Helix()
    for t in np.linspace(15.0, 120.0, 50):
        r = tr.sample(float(t))
        assert r.pos_m == pytest.approx((2 * math.sin(0.2 * t), 2 * math.cos(0.2 * t),
                                         2 + 0.05 * t), abs=1e-12)
        assert r.yaw_rad == 0.0
    before = tr.sample(14.999)
    assert before.pos_m == pytest.approx(tr.sample(15.0).pos_m, abs=1e-3)


def test_paper_scenarios_load():
    sc = scenario.load("paper")
    assert sc.vehicle.mass_kg == 0.875 and sc.payload.initial_kg == 3.0
    assert [(e.t_s, e.delta_kg) for e in sc.events] == [(30.0, -1.5), (55.0, 1.0), (80.0, -2.5)]
    assert sc.total_mass_at(81.0) == pytest.approx(0.875)
    pr = scenario.load("paper_printed_gains")
    assert pr.asmc.lambda_ == (0.1, 0.2, 2.3) and pr.asmc.k == (6.3, 6.1, 3.9)
    assert pr.asmc.gamma1 == (0.7, 0.7, 0.4) and pr.asmc.gamma2 == 0.1
    assert (pr.asmc.mass_min_kg, pr.asmc.mass_max_kg) == (0.875, 5.0)
    assert all(50 <= w <= 70 for w in pr.adrc.omega_o_rad_s)
    assert all(15 <= w <= 20 for w in pr.adrc.omega_c_rad_s[:2])


@pytest.mark.parametrize("override,match", [
    ({"asmc": {"gamma2": -1.0}}, r"asmc\.gamma2: -1\.0 is out of range \[0\.0, 1000\.0\]"),
    ({"asmc": {"lambda_": [1, 2]}}, r"asmc\.lambda_: .* must be a list of 3 numbers"),
    ({"asmc": {"gain": 1}}, r"asmc\.gain: unknown key"),
    ({"adrc": {"omega_o_rad_s": [60, 60, "x"]}}, r"adrc\.omega_o_rad_s\[2\]: 'x' is not a number"),
    ({"rates": {"inner_hz": 300}}, r"physics_hz \(1000\) must be a multiple of inner_hz"),
    ({"vehicle": {"actuator_model": "jet"}}, r"vehicle\.actuator_model: 'jet' is not one of"),
    ({"trajectory": {"type": "spiral"}}, r"trajectory\.type: 'spiral' is not one of"),
    ({"payload": {"events": [{"t_s": 30, "delta_kg": -4.0}]}},
     r"payload\.events\[0\]: releases 4 kg at t=30 s but only 3 kg is carried"),
    ({"payload": {"initial_kg": 5.0}}, r"exceeds vehicle\.max_takeoff_mass_kg 5 kg"),
    ({"wind": 3}, r"wind: unknown key"),
])
def test_bad_scenario_values_raise_the_documented_error(override, match):
    with pytest.raises(ParamError, match=match):
        scenario.load("paper", overrides=override)


def test_cli_bad_scenario_is_one_line_and_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("base: %s\nasmc: {k: [1, 2, -3]}\n" % scenario.resolve("paper"))
    r = subprocess.run([sys.executable, "-m", "quad_sitl", "sim", str(bad), "--quiet"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        "quad-sitl: error: asmc.k[2]: -3 is out of range [0.0, 1000.0] 1/s"]
    bad.write_text("asmc: [unclosed\n")
    r = subprocess.run([sys.executable, "-m", "quad_sitl", "sim", str(bad), "--quiet"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "not valid YAML" in r.stderr and len(r.stderr.splitlines()) == 1


def test_metrics_windows_and_settling_on_synthetic_signals():
    t = np.arange(0.0, 60.0, 0.01)
    zero = np.zeros_like(t)
    m = np.where(t < 30.0, 3.0, 2.0)
    mh = np.where(t < 30.0, 3.0, np.where(t < 32.0, 3.0, 2.0))  # settles 2 s after the event
    ex = np.where((t >= 30.0) & (t < 35.0), 0.5, 0.01)  # a transient inside the excluded window
    data = {"t_s": t, "x_m": ex, "x_ref_m": zero, "y_m": zero, "y_ref_m": zero, "z_m": zero,
            "z_ref_m": zero, "roll_rad": np.full_like(t, math.radians(0.2)), "roll_ref_rad": zero,
            "pitch_rad": zero, "pitch_ref_rad": zero, "yaw_rad": np.full_like(t, math.pi - 1e-3),
            "yaw_ref_rad": np.full_like(t, -math.pi + 1e-3), "mass_kg": m, "mass_est_kg": mh,
            "thrust_n": zero, "tau_x_nm": zero, "tau_y_nm": zero, "tau_z_nm": zero}
    r = metrics.compute(data, [30.0])
    ss = r["steady_state"]
    assert ss["max_abs_error_m"]["x"] == pytest.approx(0.01)
    assert ss["max_attitude_error_deg"] == pytest.approx(0.2)  # yaw error wraps to 0.11 deg
    ev = r["mass_events"][0]
    assert ev["settle_s"] == pytest.approx(2.0, abs=0.011)
    assert ev["transient_max_abs_error_m"]["x"] == pytest.approx(0.5)
