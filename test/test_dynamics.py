"""Plant ground truth: rotations, Euler kinematics, mixer, hover equilibrium."""

import math

import numpy as np
import pytest

from quad_sim_node.core import dynamics, plant, vehicle
from quad_sim_node.core.disturbances import (
    Disturbances,
    Term,
    Wind,
    WindParams,
    paper_disturbances,
)

VEH = vehicle.VehicleParams()
NO_DIST = Disturbances()
rng = np.random.default_rng(7)
ANGLES = [tuple(rng.uniform([-1.2, -1.2, -3.1], [1.2, 1.2, 3.1])) for _ in range(20)]


def rx(a):
    return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])


def ry(a):
    return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])


def rz(a):
    return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])


@pytest.mark.parametrize("eta", ANGLES)
def test_rotation_is_zyx_product_and_orthonormal(eta):
    R = np.array(dynamics.rotation_matrix(eta))
    np.testing.assert_allclose(R, rz(eta[2]) @ ry(eta[1]) @ rx(eta[0]), atol=1e-14)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)


def euler_from_R(R):
    return np.array([math.atan2(R[2, 1], R[2, 2]), -math.asin(R[2, 0]),
                     math.atan2(R[1, 0], R[0, 0])])


@pytest.mark.parametrize("eta", ANGLES[:10])
def test_euler_rates_match_finite_difference_of_attitude(eta):
    omega = rng.uniform(-2, 2, 3)
    R = np.array(dynamics.rotation_matrix(eta))
    h = 1e-6
    wx = np.array([[0, -omega[2], omega[1]], [omega[2], 0, -omega[0]], [-omega[1], omega[0], 0]])
    # R(t+h) = R expm(h [w]x), second order is enough at h = 1e-6
    R2 = R @ (np.eye(3) + h * wx + 0.5 * h * h * wx @ wx)
    fd = (euler_from_R(R2) - np.array(eta)) / h
    fd[2] = (fd[2] + math.pi / h) % (2 * math.pi / h) - math.pi / h
    W = np.array(dynamics.euler_rate_matrix(eta))
    np.testing.assert_allclose(W @ omega, fd, rtol=1e-4, atol=1e-4)


def test_mixer_round_trip():
    for _ in range(50):
        w = tuple(rng.uniform(0, 1000.0**2, 4))
        T, tau = vehicle.mix(w, VEH)
        np.testing.assert_allclose(vehicle.unmix(T, tau, VEH), w, rtol=1e-12)
    # the paper's signs: rotor 4 (left) up -> +roll, rotor 3 (back) up -> +pitch, 2+4 -> +yaw
    T, tau = vehicle.mix((0, 0, 0, 1e5), VEH)
    assert tau[0] > 0 and tau[1] == 0
    T, tau = vehicle.mix((0, 0, 1e5, 0), VEH)
    assert tau[1] > 0 and tau[2] < 0


def test_rotor_allocation_sacrifices_yaw_first():
    veh = vehicle.VehicleParams(actuator_model="rotors")
    m = 3.0
    T = m * veh.gravity_m_s2
    w = vehicle.allocate(T, (0.0, 0.0, 0.5), veh)
    Ta, taua = vehicle.mix(w, veh)
    assert Ta == pytest.approx(T)
    assert abs(taua[2]) < 0.5  # 0.5 N m of yaw is beyond four rotors of this vehicle at 3 kg
    wt = T / (4 * veh.thrust_coeff_n_s2)
    c = min(veh.rotor_speed_max_rad_s**2 - wt, wt)  # largest yaw split the rotors allow
    assert taua[2] == pytest.approx(4 * veh.drag_coeff_nm_s2 * c, rel=1e-9)
    assert all(0.0 <= wi <= veh.rotor_speed_max_rad_s**2 for wi in w)
    # within authority: produced exactly
    w = vehicle.allocate(T, (0.1, -0.1, 0.2), veh)
    Ta, taua = vehicle.mix(w, veh)
    np.testing.assert_allclose((Ta, *taua), (T, 0.1, -0.1, 0.2), rtol=1e-9)


@pytest.mark.parametrize("payload", [0.0, 1.0, 3.0])
def test_hover_equilibrium(payload):
    s = plant.initial_state(VEH, payload, x0=(0, 0, 2.0) + (0.0,) * 9)
    T = (VEH.mass_kg + payload) * VEH.gravity_m_s2
    for _ in range(2000):
        s, applied = plant.step(s, T, (0.0, 0.0, 0.0), 1e-3, VEH, NO_DIST)
    np.testing.assert_allclose(s.x, (0, 0, 2.0) + (0.0,) * 9, atol=1e-12)


def test_free_fall_and_constant_force_are_exact():
    s = plant.initial_state(VEH, 0.0)
    dist = Disturbances(force_terms=(Term(bias=(0.875, 0.0, 0.0)),))
    for _ in range(1000):
        s, _ = plant.step(s, 0.0, (0.0, 0.0, 0.0), 1e-3, VEH, dist)
    assert s.x[2] == pytest.approx(-0.5 * 9.81, rel=1e-9)
    assert s.x[0] == pytest.approx(0.5 * 1.0, rel=1e-9)  # 0.875 N on 0.875 kg for 1 s


def test_constant_torque_spins_up_as_inertia_predicts():
    s = plant.initial_state(VEH, 0.0, x0=(0, 0, 2.0) + (0.0,) * 9)
    T = VEH.mass_kg * VEH.gravity_m_s2
    for _ in range(100):
        s, _ = plant.step(s, T, (0.0, 0.0, 0.01), 1e-3, VEH, NO_DIST)
    assert s.x[11] == pytest.approx(0.01 * 0.1 / VEH.izz_kg_m2, rel=1e-9)
    assert s.x[8] == pytest.approx(0.5 * 0.01 / VEH.izz_kg_m2 * 0.01, rel=1e-9)


def test_paper_disturbances():
    d = paper_disturbances()
    t = 7.0
    assert d.force_w_n(t) == pytest.approx((math.sin(0.7),) * 3)
    assert d.torque_b_nm(t) == pytest.approx((0.3 * math.sin(0.7), 0.3 * math.sin(0.7),
                                              0.5 * math.sin(0.7)))


def test_disturbances_at_answers_each_time_whatever_the_order():
    """``at`` keeps its last answer for the next step's start: asked again, or at other times in
    any order, it gives what force_w_n and torque_b_nm give, with a gusty wind too."""
    def make():
        return Disturbances(paper_disturbances().force_terms, paper_disturbances().torque_terms,
                            Wind(WindParams(mean_m_s=(2.0, 0.0, 0.0), sigma_m_s=(1.0, 1.0, 0.5),
                                            seed=3)))
    d, ref = make(), make()
    for t in (0.0, 0.0005, 0.001, 0.001, 0.0015, 7.25, 0.002, 7.25, 7.2505, 0.002):
        assert d.at(t) == (ref.force_w_n(t), ref.torque_b_nm(t)), t
    assert d.at(np.float64(0.5)) == (ref.force_w_n(0.5), ref.torque_b_nm(0.5))  # not kept
    assert d.at(0.002) == (ref.force_w_n(0.002), ref.torque_b_nm(0.002))


def test_offset_payload_adds_inertia_and_gravity_moment():
    s = plant.initial_state(VEH, 1.0, payload_offset_b_m=(0.1, 0.0, 0.0),
                            x0=(0, 0, 2.0) + (0.0,) * 9)
    assert s.inertia[1] == pytest.approx(VEH.iyy_kg_m2 + 1.0 * 0.01)
    T = 1.875 * 9.81
    s2, _ = plant.step(s, T, (0.0, 0.0, 0.0), 1e-3, VEH, NO_DIST)
    # weight ahead of the centre pitches the nose down: r x F = (0.1,0,0) x (0,0,-9.81) -> +y
    assert s2.x[10] > 0.0
