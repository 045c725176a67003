"""Baseline: geometric tracking control on SE(3) with integral terms (Lee, Leok, McClamroch 2010).

Frames: world ENU (e3 up), body FLU; R = Rz(psi) Ry(theta) Rx(phi) maps body to world (the
plant's ZYX Euler angles). Lee et al. write the law with e3 pointing down; here e3 points up, so
gravity enters with the opposite sign and the law reads the same otherwise.

**Position part** (a ``PositionLaw``). Errors :math:`e_x = x - x_d`, :math:`e_v = v - v_d` and
the integral of Goodarzi, Lee & Lee (2015) / the MRS SE(3) controller,
:math:`\\dot e_i = e_v + c_1 e_x`, kept within :math:`|k_i e_i| \\le` ``integral_max_m_s2``
per axis. The desired force, with the gains scaled by the known mass m (so that they read as
accelerations per metre etc., the same for every vehicle):

.. math::

    F_d = m\\,(-k_x e_x - k_v e_v - k_i e_i + g e_3 + \\ddot x_d),\\qquad
    b_{3d} = F_d / \\|F_d\\|,\\quad
    b_{2d} = \\frac{b_{3d} \\times b_{1c}}{\\|b_{3d} \\times b_{1c}\\|},\\quad
    b_{1d} = b_{2d} \\times b_{3d},

with :math:`b_{1c} = (\\cos\\psi_d, \\sin\\psi_d, 0)`, :math:`R_d = [b_{1d}\\ b_{2d}\\ b_{3d}]`.
Lee's thrust is :math:`f = F_d \\cdot R e_3`; the seam gives the position law no attitude (the
same as the ASMC, whose :math:`T_d = U_{1z}/(c_\\phi c_\\theta)` is :math:`\\|U_1\\|`), so
:math:`f = F_d \\cdot R_d e_3 = \\|F_d\\|`: the two agree once the attitude loop has converged.
:math:`R_d` goes to the attitude loop as ZYX Euler angles (phi_d, theta_d, psi_d) extracted from
:math:`R_d` (psi of :math:`R_d` equals psi_d when :math:`b_{3d}` is vertical, and differs from it
by the tilt's projection otherwise, as Lee's construction of :math:`b_{1d}` implies).

Linearised per axis about hover (:math:`e_i` and :math:`e_x` of one axis, the attitude ideal):
:math:`s^3 + k_v s^2 + (k_x + k_i) s + k_i c_1`; the defaults put its roots at -2 (x, y, three
times) and -4 (z, three times).

Limits (the ASMC's, so that every position law has the same actuator envelope): the vertical
component of :math:`F_d` is floored at ``min_thrust_n`` and capped at ``max_thrust_n``, the
horizontal one limited to the tilt ``max_tilt_rad`` and to what the thrust bound leaves; while
limited the step is marked saturated and the integral is frozen (conditional integration).

**Attitude part** (an ``AttitudeLaw``). With the desired angular velocity not carried by the
seam (:math:`\\Omega_d = \\dot\\Omega_d = 0`),

.. math::

    e_R = \\tfrac12 (R_d^T R - R^T R_d)^\\vee,\\qquad e_\\Omega = \\Omega,\\qquad
    \\dot e_I = e_\\Omega + c_2 e_R,

    M = J\\,(-k_R e_R - k_\\Omega e_\\Omega - k_I e_I) + \\Omega \\times J \\Omega,

gains again per unit inertia (J the nominal diagonal inertia of the empty vehicle, as the ADRC's
b_0), so that the closed loop reads :math:`\\dot\\Omega = -k_R e_R - k_\\Omega e_\\Omega - k_I e_I`
(Lee's law for unit inertia). Linearised per axis (:math:`e_R \\approx` the angle error):
:math:`s^3 + k_\\Omega s^2 + (k_R + k_I) s + k_I c_2`; the defaults put its roots at
(-18, -18, -6) for roll and pitch and (-10, -10, -4) for yaw (ADRC's bandwidths 18 and 10 rad/s).
The attitude error function :math:`\\Psi = \\tfrac12
\\mathrm{tr}(I - R_d^T R)` decreases exponentially for :math:`\\Psi(0) < 2` (every rotation
error below 180 deg) and a bounded initial rate (Lee et al. 2010, Prop. 1):
:math:`\\|e_\\Omega(0)\\|^2 < 2 k_R (2 - \\Psi(0))` here. The integral (Goodarzi et al.)
is kept within ``integral_max_rad_s2`` per axis and frozen while the torque is clipped to
``torque_max_nm``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from quad_common.frames import rotation_matrix
from quad_common.ops import ops_for
from quad_common.params import param_values, spec

Vec3 = tuple[float, float, float]


# --------------------------------------------------------------------------- rotation helpers

def euler_from_rot(r, xp):
    """ZYX Euler angles (phi, theta, psi) of a rotation matrix (rows), theta in [-pi/2, pi/2]."""
    phi = xp.arctan2(r[2][1], r[2][2])
    theta = xp.arctan2(-r[2][0], xp.hypot(r[2][1], r[2][2]))
    psi = xp.arctan2(r[1][0], r[0][0])
    return phi, theta, psi


def _col(r, j):
    return (r[0][j], r[1][j], r[2][j])


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def attitude_errors(r_d, r):
    """(e_R, Psi): e_R = 1/2 vee(R_d^T R - R^T R_d), Psi = 1/2 tr(I - R_d^T R)."""
    # (R_d^T R)_ij = col_i(R_d) . col_j(R)
    m = [[_dot(_col(r_d, i), _col(r, j)) for j in range(3)] for i in range(3)]
    e_r = (0.5 * (m[2][1] - m[1][2]), 0.5 * (m[0][2] - m[2][0]), 0.5 * (m[1][0] - m[0][1]))
    psi = 0.5 * (3.0 - m[0][0] - m[1][1] - m[2][2])
    return e_r, psi


# --------------------------------------------------------------------------- position part

@dataclass(frozen=True)
class Se3PositionParams:
    """Position gains (per unit mass, x, y, z) and the ASMC's limits and initial mass."""

    kx: Vec3 = spec((8.0, 8.0, 32.0), 0.0, 1e4, "1/s^2", "k_x, position gain / m")
    kv: Vec3 = spec((6.0, 6.0, 12.0), 0.0, 1e3, "1/s", "k_v, velocity gain / m")
    ki: Vec3 = spec((4.0, 4.0, 16.0), 0.0, 1e4, "1/s^2", "k_i, integral gain / m")
    c1: Vec3 = spec((2.0, 2.0, 4.0), 0.0, 100.0, "1/s", "c_1 in e_i' = e_v + c_1 e_x")
    integral_max_m_s2: Vec3 = spec((3.0, 3.0, 9.81), 0.0, 100.0, "m/s^2",
                                   "bound on each component of k_i e_i")
    mass_kg: float = spec(3.875, 0.01, 1000.0, "kg",
                          "m, the known mass (the ASMC's initial_mass_kg)")
    gravity_m_s2: float = spec(9.81, 0.0, 30.0, "m/s^2", "g")
    max_tilt_rad: float = spec(0.6, 0.01, 1.5, "rad", "largest tilt of F_d from vertical")
    min_thrust_n: float = spec(0.5, 1e-3, 1e3, "N", "floor of F_dz")
    max_thrust_n: float = spec(1000.0, 1e-3, 1e5, "N", "largest collective thrust |F_d|")


@dataclass(frozen=True)
class Se3PositionState:
    """The integral e_i (m, world) and the mass the law uses (``mass_kg``; changed only by a
    payload feed-forward, when the scenario gives it to every law)."""

    e_i: Vec3
    mass_kg: float


@dataclass(frozen=True)
class Se3PositionOutput:
    thrust_n: float  #: f = |F_d|
    roll_rad: float  #: phi_d of R_d
    pitch_rad: float  #: theta_d of R_d
    yaw_rad: float  #: psi of R_d
    force_n: Vec3  #: F_d after limiting (N, world)
    error_m: Vec3  #: e_x
    integral_term_n: Vec3  #: m k_i e_i (N, world): the force the integral supplies
    saturated: bool


def limit_force(f, t_min, t_max, max_tilt, xp):
    """The ASMC's limiting of a world force: (fx, fy, fz, saturated); see asmc's docstring."""
    fz = xp.minimum(xp.maximum(f[2], t_min), t_max)
    h = xp.hypot(f[0], f[1])
    h_max = xp.minimum(fz * xp.tan(max_tilt), xp.sqrt(xp.maximum(t_max * t_max - fz * fz, 0.0)))
    scale = xp.where(h > h_max, h_max / xp.maximum(h, 1e-12), 1.0)
    return f[0] * scale, f[1] * scale, fz, (fz != f[2]) | (scale < 1.0)


def desired_rotation(b3, psi_d, xp):
    """Lee's R_d from the thrust direction b3 (unit) and the heading psi_d, as rows."""
    b1c = (xp.cos(psi_d), xp.sin(psi_d), 0.0 * psi_d)
    c = _cross(b3, b1c)
    n = xp.sqrt(_dot(c, c))
    b2 = tuple(ci / n for ci in c)  # |b3 x b1c| > 0: b3 is within max_tilt (< 90 deg) of e3
    b1 = _cross(b2, b3)
    return tuple((b1[i], b2[i], b3[i]) for i in range(3))


def position_initial_state(params: Se3PositionParams) -> Se3PositionState:
    z = 0.0 * params.mass_kg
    return Se3PositionState((z, z, z), params.mass_kg)


def feedforward_mass_change(state: Se3PositionState, delta_kg, params) -> Se3PositionState:
    """A known payload change (kg) added to the mass the law uses (kept >= 0.01 kg)."""
    xp = ops_for(state.mass_kg, delta_kg)
    return dataclasses.replace(state, mass_kg=xp.maximum(state.mass_kg + delta_kg, 0.01))


def position_step(state: Se3PositionState, ref, pos_w_m: Vec3, vel_w_m_s: Vec3, dt_s: float,
                  params: Se3PositionParams):
    """One outer-loop step -> (Se3PositionOutput, next state)."""
    xp = ops_for(*pos_w_m, *vel_w_m_s, *state.e_i, state.mass_kg, *param_values(params))
    m, g = state.mass_kg, params.gravity_m_s2
    ex = tuple(pos_w_m[i] - ref.pos_m[i] for i in range(3))
    ev = tuple(vel_w_m_s[i] - ref.vel_m_s[i] for i in range(3))
    imax = params.integral_max_m_s2
    ai = tuple(xp.clip(params.ki[i] * state.e_i[i], -imax[i], imax[i]) for i in range(3))
    a = [-params.kx[i] * ex[i] - params.kv[i] * ev[i] - ai[i] + ref.acc_m_s2[i] for i in range(3)]
    a[2] = a[2] + g
    fx, fy, fz, saturated = limit_force(tuple(m * ai_ for ai_ in a), params.min_thrust_n,
                                        params.max_thrust_n, params.max_tilt_rad, xp)
    f = xp.sqrt(fx * fx + fy * fy + fz * fz)
    b3 = (fx / f, fy / f, fz / f)
    r_d = desired_rotation(b3, ref.yaw_rad, xp)
    phi, theta, psi = euler_from_rot(r_d, xp)
    # integral e_i' = e_v + c1 e_x, frozen while saturated, kept where |k_i e_i| <= bound
    run = xp.where(saturated, 0.0, 1.0)
    e_i = []
    for i in range(3):
        k = params.ki[i]
        lim = xp.where(k > 0.0, imax[i] / xp.maximum(k, 1e-300), 0.0)
        e_i.append(xp.clip(state.e_i[i] + run * dt_s * (ev[i] + params.c1[i] * ex[i]), -lim, lim))
    out = Se3PositionOutput(f, phi, theta, psi, (fx, fy, fz), ex,
                            tuple(m * v for v in ai), saturated)
    return out, Se3PositionState(tuple(e_i), state.mass_kg)


# --------------------------------------------------------------------------- attitude part

@dataclass(frozen=True)
class Se3AttitudeParams:
    """Attitude gains per unit inertia (roll, pitch, yaw) and the ADRC's torque limit."""

    k_r: Vec3 = spec((324.0, 324.0, 100.0), 0.0, 1e6, "1/s^2", "k_R, attitude gain / J")
    k_omega: Vec3 = spec((42.0, 42.0, 24.0), 0.0, 1e4, "1/s", "k_Omega, rate gain / J")
    k_i: Vec3 = spec((216.0, 216.0, 80.0), 0.0, 1e6, "1/s^2", "k_I, integral gain / J")
    c2: Vec3 = spec((9.0, 9.0, 5.0), 0.0, 100.0, "1/s", "c_2 in e_I' = e_Omega + c_2 e_R")
    integral_max_rad_s2: Vec3 = spec((60.0, 60.0, 60.0), 0.0, 1e4, "rad/s^2",
                                     "bound on each component of k_I e_I")
    inertia_kg_m2: Vec3 = spec((9.506e-3, 9.506e-3, 1.658e-2), 1e-6, 10.0, "kg m^2",
                               "nominal J (diagonal), the ADRC's")
    torque_max_nm: Vec3 = spec((5.0, 5.0, 5.0), 0.0, 1e3, "N m", "|M_i| limit (the ADRC's)")


@dataclass(frozen=True)
class Se3AttitudeState:
    e_i: Vec3  #: integral of e_Omega + c2 e_R (rad)


@dataclass(frozen=True)
class Se3AttitudeOutput:
    tau_nm: Vec3
    e_r: Vec3  #: attitude error vector e_R
    psi: float  #: attitude error function Psi (0 .. 2)
    saturated: bool


class Se3Attitude:
    """Lee's attitude controller for one loop period (``step`` is pure in the state)."""

    def __init__(self, params: Se3AttitudeParams, dt_s: float):
        if dt_s <= 0.0 or not math.isfinite(dt_s):
            raise ValueError("dt_s must be a positive number of seconds")
        self.params = params
        self.dt_s = dt_s
        self.param_values = param_values(params)

    def initial_state(self, eta_rad, omega_b_rad_s=None) -> Se3AttitudeState:
        z = 0.0 * eta_rad[0]
        return Se3AttitudeState((z, z, z))

    def step(self, state, eta_d_rad, eta_rad, omega_b_rad_s, applied_tau_nm=None):
        """Setpoint eta_d, measured eta (rad) and body rates (rad/s) -> torque (N m)."""
        p = self.params
        xp = ops_for(*eta_rad, *eta_d_rad, *omega_b_rad_s, *state.e_i, *self.param_values)
        r_d = rotation_matrix(eta_d_rad, xp)
        r = rotation_matrix(eta_rad, xp)
        e_r, psi = attitude_errors(r_d, r)
        w = omega_b_rad_s
        j = p.inertia_kg_m2
        jw = (j[0] * w[0], j[1] * w[1], j[2] * w[2])
        gyro = _cross(w, jw)
        imax = p.integral_max_rad_s2
        tau, sat, e_i = [], False, []
        for i in range(3):
            ai = xp.clip(p.k_i[i] * state.e_i[i], -imax[i], imax[i])
            t = j[i] * (-p.k_r[i] * e_r[i] - p.k_omega[i] * w[i] - ai) + gyro[i]
            tc = xp.clip(t, -p.torque_max_nm[i], p.torque_max_nm[i])
            s_i = tc != t
            sat = sat | s_i
            tau.append(tc)
        run = xp.where(sat, 0.0, 1.0)
        for i in range(3):
            k = p.k_i[i]
            lim = xp.where(k > 0.0, imax[i] / xp.maximum(k, 1e-300), 0.0)
            e_i.append(xp.clip(state.e_i[i] + run * self.dt_s * (w[i] + p.c2[i] * e_r[i]),
                               -lim, lim))
        out = Se3AttitudeOutput(tuple(tau), e_r, psi, sat)
        return out, Se3AttitudeState(tuple(e_i))
