"""Controller ground truth: ESO eigenvalues and convergence, projection, ASMC error decay, TD."""

import math

import numpy as np
import pytest

from quad_common.ops import SCALAR
from quad_control.core import adrc, asmc
from quad_control.core.trajectory import Reference


@pytest.mark.parametrize("omega_o", [20.0, 60.0, 300.0, 2000.0])
@pytest.mark.parametrize("h", [0.002, 0.01])
def test_eso_error_dynamics_have_all_eigenvalues_at_exp_minus_omega_h(omega_o, h):
    l1, l2, l3 = adrc.eso_gains(omega_o, h)
    Phi = np.array([[1, h, h * h / 2], [0, 1, h], [0, 0, 1]])
    L = np.array([[l1], [l2], [l3]])
    C = np.array([[1.0, 0.0, 0.0]])
    A = (np.eye(3) - L @ C) @ Phi
    beta = math.exp(-omega_o * h)
    # characteristic polynomial equals (z - beta)^3
    np.testing.assert_allclose(np.poly(A), np.poly([beta] * 3), atol=1e-9)
    assert max(abs(np.linalg.eigvals(A))) < 1.0


def _eso_run(omega_o, d, h=0.002, n=2000, b0=100.0):
    """Double integrator eta'' = b0 u + d with u = 0, integrated exactly; ESO alone."""
    p = adrc.AdrcParams(omega_o_rad_s=(omega_o,) * 3, inertia_kg_m2=(1 / b0,) * 3,
                        torque_max_nm=(0.0,) * 3)
    ctl = adrc.Adrc(p, h)
    st = adrc.initial_state((0.0, 0.0, 0.0))
    z3 = []
    for k in range(n):
        t = k * h
        eta = 0.5 * d * t * t
        _, st = ctl.step(st, (0.0, 0.0, 0.0), (eta, eta, 0.0))
        z3.append(st.z3[0])
    return np.array(z3)


@pytest.mark.parametrize("omega_o", [30.0, 60.0])
def test_eso_converges_to_a_constant_disturbance_in_the_time_its_bandwidth_predicts(omega_o):
    d, h = 5.0, 0.002
    z3 = _eso_run(omega_o, d, h)
    t = np.arange(z3.size) * h
    # continuous (s + w)^3 observer: z3/d = 1 - exp(-wt)(1 + wt + (wt)^2/2); 1 % at wt ~ 8.4
    within = np.abs(z3 - d) <= 0.01 * d
    last_out = t[np.nonzero(~within)[0][-1]]
    assert 6.0 / omega_o < last_out + h < 10.0 / omega_o, last_out
    assert abs(z3[-1] - d) < 1e-6 * d


def test_adrc_rejects_constant_torque_disturbance_on_a_double_integrator():
    h, J = 0.002, 9.506e-3
    p = adrc.AdrcParams()
    ctl = adrc.Adrc(p, h)
    st = adrc.initial_state((0.0, 0.0, 0.0))
    eta = np.zeros(3)
    rate = np.zeros(3)
    tau_d = np.array([0.3, -0.3, 0.5])
    inertia = np.array([J, J, 1.658e-2])
    target = (0.1, -0.05, 0.2)
    for _ in range(3000):
        out, st = ctl.step(st, target, tuple(eta))
        acc = (np.array(out.tau_nm) + tau_d) / inertia
        eta = eta + h * rate + 0.5 * h * h * acc
        rate = rate + h * acc
    np.testing.assert_allclose(eta, target, atol=1e-6)
    np.testing.assert_allclose(np.array(st.z3) * inertia, tau_d, rtol=1e-4)


def test_tracking_differentiator_recovers_a_ramp_rate():
    h = 0.002
    ctl = adrc.Adrc(adrc.AdrcParams(), h)
    st = adrc.initial_state((0.0, 0.0, 0.0))
    for k in range(2000):
        ref = 0.3 * k * h
        _, st = ctl.step(st, (ref, ref, ref), (0.0, 0.0, 0.0))
    np.testing.assert_allclose(st.td2, (0.3, 0.3, 0.3), rtol=1e-6)


def test_projection_keeps_mass_estimate_in_bounds():
    p = asmc.AsmcParams(gamma2=50.0, mass_min_kg=1.0, mass_max_kg=2.0, initial_mass_kg=1.5)
    st = asmc.initial_state(p)
    ref = Reference((0, 0, 0), (0, 0, 0), (0, 0, 0))
    seen = []
    for z in (-1.0, 1.0):  # below the reference: s_z < 0 pushes m_hat up; above: down
        for _ in range(500):
            _, st = asmc.step(st, ref, (0, 0, z), (0, 0, 0), 0.01, p)
            seen.append(st.mass_hat_kg)
        assert st.mass_hat_kg == (2.0 if z < 0 else 1.0)
    assert min(seen) >= 1.0 and max(seen) <= 2.0
    assert asmc.initial_state(asmc.AsmcParams(initial_mass_kg=9.0)).mass_hat_kg == 5.0


@pytest.mark.parametrize("lam,k", [(1.0, 3.0), (2.0, 5.0), (0.5, 4.0)])
def test_asmc_error_decays_as_lambda_predicts_with_exact_mass(lam, k):
    """Point mass m xi'' = U1 - m g e3 driven by the ASMC with m_hat = m and no adaptation:
    s' = -K s and e' = s - Lambda e, so
    e(t) = e0 exp(-lam t) + s0 (exp(-lam t) - exp(-k t)) / (k - lam).
    """
    m, dt = 2.0, 1e-4
    p = asmc.AsmcParams(lambda_=(lam,) * 3, k=(k,) * 3, gamma1=(0.0,) * 3, gamma2=0.0,
                        initial_mass_kg=m, max_tilt_rad=1.5)
    st = asmc.initial_state(p)
    ref = Reference((0, 0, 2.0), (0, 0, 0), (0, 0, 0))
    pos = np.array([0.3, -0.2, 2.1])
    vel = np.array([0.0, 0.1, 0.0])
    e0 = pos - ref.pos_m
    s0 = vel + lam * e0
    g = np.array([0, 0, 9.81])
    for _ in range(int(2.0 / dt)):
        out, st = asmc.step(st, ref, tuple(pos), tuple(vel), dt, p)
        acc = np.array(out.u1_n) / m - g
        pos = pos + dt * vel + 0.5 * dt * dt * acc
        vel = vel + dt * acc
    t = 2.0
    expect = e0 * math.exp(-lam * t) + s0 * (math.exp(-lam * t) - math.exp(-k * t)) / (k - lam)
    np.testing.assert_allclose(pos - ref.pos_m, expect, atol=2e-4)


def test_asmc_extraction_reproduces_u1_and_handles_downward_force():
    p = asmc.AsmcParams(initial_mass_kg=2.0)
    st = asmc.initial_state(p)
    ref = Reference((0.5, -0.3, 2.0), (0, 0, 0), (0.2, 0.1, 0.0), yaw_rad=0.7)
    out, _ = asmc.step(st, ref, (0.4, -0.2, 2.05), (0, 0, 0), 0.01, p)
    from quad_sim_node.core.dynamics import rotation_matrix

    R = np.array(rotation_matrix((out.roll_rad, out.pitch_rad, out.yaw_rad)))
    np.testing.assert_allclose(out.thrust_n * R[:, 2], out.u1_n, rtol=1e-12)
    assert not out.saturated
    # far above the reference and falling too slowly: U1z would be negative
    out, st2 = asmc.step(st, Reference((0, 0, 0), (0, 0, 0), (0, 0, 0)), (0, 0, 10.0),
                         (0, 0, 5.0), 0.01, p)
    assert out.saturated and out.u1_n[2] == p.min_thrust_n and out.thrust_n > 0
    assert st2 == st  # integrators frozen while saturated


def test_feedforward_steps_mass_estimate_within_bounds():
    p = asmc.AsmcParams(initial_mass_kg=3.875)
    st = asmc.feedforward_mass_change(asmc.initial_state(p), -3.5, p)
    assert st.mass_hat_kg == p.mass_min_kg


@pytest.mark.parametrize("td_reference, td_feedforward", [(False, True), (True, True),
                                                          (True, False)])
def test_adrc_control_law_on_the_raw_setpoint_or_on_the_td_profile(td_reference, td_feedforward):
    """One step from a known state, by hand: u0 = kp (e) + kd (x2 - z2) [+ fhan], where e is
    eta_d - z1 on the raw setpoint, or x1 - z1 on the TD's profile (td_reference), and the TD's
    acceleration fhan is added only with td_reference and td_feedforward."""
    h = 0.002
    p = adrc.AdrcParams(td_reference=td_reference, td_feedforward=td_feedforward)
    ctl = adrc.Adrc(p, h)
    st = adrc.AdrcState(z1=(0.01, 0.0, 0.0), z2=(0.2, 0.0, 0.0), z3=(1.5, 0.0, 0.0),
                        td1=(0.02, 0.0, 0.0), td2=(0.3, 0.0, 0.0), tau_prev_nm=(0.0, 0.0, 0.0))
    eta_d, eta = (0.1, 0.0, 0.0), (0.01 + h * 0.2 + 0.5 * h * h * 1.5, 0.0, 0.0)
    out, new = ctl.step(st, eta_d, eta)
    # the measurement equals the ESO's prediction: no innovation, z = the prediction
    z1, z2, z3 = eta[0], 0.2 + h * 1.5, 1.5
    fh = adrc.fhan(0.02 - 0.1, 0.3, p.td_r_rad_s2[0], p.td_h0_s, SCALAR)
    x1, x2 = 0.02 + h * 0.3, 0.3 + h * fh
    w = p.omega_c_rad_s[0]
    e = (x1 if td_reference else eta_d[0]) - z1
    u0 = w * w * e + 2.0 * w * (x2 - z2) + (fh if td_reference and td_feedforward else 0.0)
    assert new.td1[0] == pytest.approx(x1, rel=1e-12) and new.z3[0] == pytest.approx(z3)
    assert out.tau_nm[0] == pytest.approx((u0 - z3) * p.inertia_kg_m2[0], rel=1e-12)


@pytest.mark.parametrize("td_feedforward", [True, False])
def test_td_reference_follows_a_setpoint_step_with_less_overshoot_than_the_raw_setpoint(
        td_feedforward):
    """A 0.2 rad step on the nominal double integrator: P on the raw setpoint overshoots; on the
    TD's profile it overshoots less (measured: 51 mrad raw, 1.0 with the TD's acceleration fed
    forward, 26 without)."""
    h, J = 0.002, 9.506e-3

    def peak(**kw):
        ctl = adrc.Adrc(adrc.AdrcParams(**kw), h)
        st = adrc.initial_state((0.0, 0.0, 0.0))
        eta, rate, top = 0.0, 0.0, 0.0
        for _ in range(1500):
            out, st = ctl.step(st, (0.2, 0.0, 0.0), (eta, 0.0, 0.0))
            acc = out.tau_nm[0] / J
            eta, rate = eta + h * rate + 0.5 * h * h * acc, rate + h * acc
            top = max(top, eta)
        assert eta == pytest.approx(0.2, abs=1e-4)
        return top - 0.2

    raw = peak()
    td = peak(td_reference=True, td_feedforward=td_feedforward)
    assert raw > 0.01 and td < 0.7 * raw, (raw, td)
