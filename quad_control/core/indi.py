"""Baseline: incremental nonlinear dynamic inversion (INDI) of the attitude (Smeur, Chu & de Croon
2016, "Adaptive incremental nonlinear dynamic inversion for attitude control of micro air
vehicles", JGCD 39(3)).

The rotational dynamics :math:`J\\dot\\Omega = \\tau + \\tau_d(\\Omega, \\eta, t)` (everything
but the control torque in :math:`\\tau_d`: gyroscopic terms, external torques, model error) are
inverted incrementally about the current state: with :math:`\\dot\\Omega_0` and
:math:`\\tau_0` the angular acceleration and the torque of the moment just past,

.. math::

    \\tau = \\tau_0 + J\\,(\\nu - \\dot\\Omega_0),

which needs no model of :math:`\\tau_d` (it is in :math:`\\dot\\Omega_0`), only the control
effectiveness J (the nominal diagonal inertia of the empty vehicle, the ADRC's).
:math:`\\dot\\Omega_0` is not measured: as on a real vehicle it is the gyro signal passed through a
second-order low-pass :math:`H(s) = \\omega_f^2/(s^2 + 2\\zeta\\omega_f s + \\omega_f^2)` and
differenced, and the torque signal goes through the *same* filter so that both are equally late
(Smeur et al., Sec. III; their Bebop: :math:`\\omega_f = 50` rad/s, :math:`\\zeta = 0.55`).
H runs as a biquad at the loop period h, discretised by the bilinear transform pre-warped at
:math:`\\omega_f`. At step k the gyro difference :math:`(\\Omega_k - \\Omega_{k-1})/h` is the mean
angular acceleration over the last period, the one produced by the torque :math:`u_{k-1}` that
acted over it; so

.. math::

    \\dot\\Omega_{f,k} = \\frac{H\\{\\Omega\\}_k - H\\{\\Omega\\}_{k-1}}{h},\\qquad
    u_{f,k} = H\\{u_{k-1}\\}_k,\\qquad \\tau_k = u_{f,k} + J\\,(\\nu_k - \\dot\\Omega_{f,k}).

The torque signal :math:`u_{k-1}` is the applied torque the vehicle reports (``wrench_applied``)
if ``use_applied_torque``, else the controller's own last command passed through a first-order
actuator model with time constant ``actuator_time_constant_s`` (0: the command acts at once),
averaged over the period as the gyro difference averages the acceleration.

With J exact, :math:`J\\dot\\Omega_f = u_f + H\\{\\tau_d\\}`, hence
:math:`\\tau = J\\nu - H\\{\\tau_d\\}` and
:math:`\\dot\\Omega = \\nu + (1 - H)\\{\\tau_d\\}/J`: a disturbance torque is cancelled
as fast as the filter's step response rises (the residual is
:math:`\\tau_d (1 - S_H(t))`), which is
what test/test_baselines.py checks.

Virtual control (the attitude loop around the inverted dynamics): the quaternion error
:math:`e_q = 2\\,\\mathrm{sign}(q_{e,w})\\, q_{e,xyz}`, :math:`q_e = q^{-1} q_d`, and

.. math::

    \\nu = k_\\eta\\, e_q - k_\\Omega\\, \\Omega
    \\qquad (\\Omega_d = 0: \\text{the seam does not carry it}),

with :math:`k_\\eta = \\omega_c^2, k_\\Omega = 2\\omega_c` per axis by default (both poles of
:math:`\\ddot e + k_\\Omega \\dot e + k_\\eta e` at :math:`-\\omega_c`, the ADRC's bandwidths).
The torque is clipped to ``torque_max_nm`` (the ADRC's); the clipped torque is what the
actuator model (or the vehicle's report) sees, so the increment never accumulates torque that
was not applied.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quad_common.ops import ops_for
from quad_common.params import param_values, spec
from quad_control.core.pid import quat_error_vector, quat_from_euler

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class IndiParams:
    """Virtual-control gains, the filter, the control effectiveness and the torque limit."""

    k_eta: Vec3 = spec((324.0, 324.0, 100.0), 0.0, 1e6, "1/s^2", "k_eta, attitude gain")
    k_omega: Vec3 = spec((36.0, 36.0, 20.0), 0.0, 1e4, "1/s", "k_Omega, rate gain")
    filter_omega_rad_s: float = spec(50.0, 1.0, 1e4, "rad/s",
                                     "omega_f of the second-order low-pass H")
    filter_zeta: float = spec(0.55, 0.05, 5.0, "", "zeta of H")
    inertia_kg_m2: Vec3 = spec((9.506e-3, 9.506e-3, 1.658e-2), 1e-6, 10.0, "kg m^2",
                               "control effectiveness J (diagonal), the ADRC's nominal inertia")
    torque_max_nm: Vec3 = spec((5.0, 5.0, 5.0), 0.0, 1e3, "N m", "|tau_i| limit (the ADRC's)")
    actuator_time_constant_s: float = spec(0.0, 0.0, 1.0, "s", "first-order actuator model "
                                           "for the torque signal (0: none)")
    use_applied_torque: bool = spec(False, doc="filter the torque the vehicle reports as "
                                    "applied (wrench_applied), not the modelled command")


@dataclass(frozen=True)
class IndiState:
    rate_f: Vec3  #: H{Omega}, filtered rate (rad/s)
    rate_s: tuple  #: biquad states (s1, s2) per axis of the rate filter
    tau_s: tuple  #: biquad states (s1, s2) per axis of the torque filter
    act_nm: Vec3  #: modelled actuator torque at the end of the last period (N m)
    act_mean_nm: Vec3  #: its mean over the last period: the torque signal when none is reported


@dataclass(frozen=True)
class IndiOutput:
    tau_nm: Vec3
    omega_dot_f_rad_s2: Vec3  #: the angular-acceleration estimate
    nu_rad_s2: Vec3  #: virtual control
    saturated: bool


def biquad_lowpass(omega_f, zeta, h):
    """(b0, b1, b2, a1, a2) of H by the bilinear transform pre-warped at omega_f (a0 = 1)."""
    xp = ops_for(omega_f, zeta)
    w0 = omega_f * h
    alpha = xp.sin(w0) * zeta  # sin(w0) / (2 Q), Q = 1 / (2 zeta)
    c = xp.cos(w0)
    a0 = 1.0 + alpha
    b0 = 0.5 * (1.0 - c) / a0
    return (b0, 2.0 * b0, b0, -2.0 * c / a0, (1.0 - alpha) / a0)


def _biquad(coef, x, s):
    """One sample through the transposed direct form II: (y, (s1, s2))."""
    b0, b1, b2, a1, a2 = coef
    y = b0 * x + s[0]
    return y, (b1 * x - a1 * y + s[1], b2 * x - a2 * y)


def _biquad_rest(coef, x0):
    """Biquad states at rest on the input x0 (output x0: H has unit DC gain)."""
    b0, b1, b2, a1, a2 = coef
    return (x0 * (1.0 - b0), x0 * (b2 - a2))


class Indi:
    """INDI attitude control for one loop period (``step`` is pure in the state)."""

    def __init__(self, params: IndiParams, dt_s: float):
        if dt_s <= 0.0 or not math.isfinite(dt_s):
            raise ValueError("dt_s must be a positive number of seconds")
        if np.any(np.asarray(params.filter_omega_rad_s) * dt_s >= math.pi):
            raise ValueError(f"filter_omega_rad_s {params.filter_omega_rad_s} is at or above "
                             f"the Nyquist rate pi / dt = {math.pi / dt_s:.0f} rad/s")
        self.params = params
        self.dt_s = dt_s
        self.coef = biquad_lowpass(params.filter_omega_rad_s, params.filter_zeta, dt_s)
        tm = params.actuator_time_constant_s
        self.param_values = param_values(params)
        xp = ops_for(*self.param_values)
        # a' = (c - a) / tm under a held command c: a(h) = c + (a0 - c) e, e = exp(-h / tm); its
        # mean over the period is c + (a0 - c) m, m = tm (1 - e) / h (tm = 0: e = m = 0)
        tms = xp.maximum(tm, 1e-12)
        e = xp.where(tm <= 0.0, 0.0, xp.exp(-dt_s / tms))
        self.act_keep = e
        self.act_mean_keep = xp.where(tm <= 0.0, 0.0, tms * (1.0 - e) / dt_s)

    def initial_state(self, eta_rad, omega_b_rad_s) -> IndiState:
        """Filters at rest on the current rates and zero torque."""
        z = 0.0 * eta_rad[0]
        w = tuple(wi + z for wi in omega_b_rad_s)
        rest = tuple(_biquad_rest(self.coef, wi) for wi in w)
        zs = tuple((z, z) for _ in range(3))
        return IndiState(w, rest, zs, (z, z, z), (z, z, z))

    def step(self, state, eta_d_rad, eta_rad, omega_b_rad_s, applied_tau_nm=None):
        """Setpoint eta_d, measured eta (rad) and gyro (rad/s) -> torque (N m).

        ``applied_tau_nm``: the mean torque applied over the last period if the vehicle reports
        it (used when ``use_applied_torque``); else the modelled actuator torque.
        """
        p, h = self.params, self.dt_s
        xp = ops_for(*eta_rad, *eta_d_rad, *omega_b_rad_s, *state.rate_f, *self.param_values)
        use_applied = p.use_applied_torque and applied_tau_nm is not None
        u_prev = applied_tau_nm if use_applied else state.act_mean_nm
        eq = quat_error_vector(quat_from_euler(eta_rad, xp), quat_from_euler(eta_d_rad, xp), xp)
        w = omega_b_rad_s
        tau, rf, rs, ts, wdf, nus = [], [], [], [], [], []
        sat = False
        for i in range(3):
            yr, sr = _biquad(self.coef, w[i], state.rate_s[i])
            wd = (yr - state.rate_f[i]) / h
            yt, st = _biquad(self.coef, u_prev[i], state.tau_s[i])
            nu = p.k_eta[i] * eq[i] - p.k_omega[i] * w[i]
            t = yt + p.inertia_kg_m2[i] * (nu - wd)
            tmax = p.torque_max_nm[i]
            tc = xp.clip(t, -tmax, tmax)
            sat = sat | (tc != t)
            tau.append(tc)
            rf.append(yr)
            rs.append(sr)
            ts.append(st)
            wdf.append(wd)
            nus.append(nu)
        e, m = self.act_keep, self.act_mean_keep
        act = tuple(tau[i] + (state.act_nm[i] - tau[i]) * e for i in range(3))
        mean = tuple(tau[i] + (state.act_nm[i] - tau[i]) * m for i in range(3))
        out = IndiOutput(tuple(tau), tuple(wdf), tuple(nus), sat)
        return out, IndiState(tuple(rf), tuple(rs), tuple(ts), act, mean)
