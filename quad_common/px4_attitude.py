"""PX4's multicopter attitude and rate control, shared by the PX4-style baseline controller
(``quad_control.core.pid``, the ``pid`` attitude law) and an autopilot's onboard loop
(``quad_sim_node.core.onboard_attitude``, the attitude-level vehicle): one implementation, the
controller and the vehicle never importing each other. The equations are in the docstring of
quad_control.core.pid ("Attitude + rate part"); batched like every law (``quad_common.ops``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from quad_common.ops import ops_for
from quad_common.params import param_values, spec

Vec3 = tuple[float, float, float]


# --------------------------------------------------------------------------- quaternions

def quat_from_euler(eta, xp):
    """ZYX Euler (phi, theta, psi) -> unit quaternion (w, x, y, z), body -> world."""
    cr, sr = xp.cos(0.5 * eta[0]), xp.sin(0.5 * eta[0])
    cp, sp = xp.cos(0.5 * eta[1]), xp.sin(0.5 * eta[1])
    cy, sy = xp.cos(0.5 * eta[2]), xp.sin(0.5 * eta[2])
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def quat_mul(a, b):
    """Hamilton product a b."""
    return (a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
            a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
            a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
            a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0])


def quat_conj(q):
    return (q[0], -q[1], -q[2], -q[3])


def quat_z_axis(q):
    """Third column of R(q): the body z axis in world coordinates."""
    w, x, y, z = q
    return (2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y))


def quat_between(u, v, xp):
    """Shortest rotation taking unit vector u to unit vector v (undefined for v = -u)."""
    c = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
    w = 1.0 + u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
    n = xp.sqrt(w * w + c[0] * c[0] + c[1] * c[1] + c[2] * c[2])
    n = xp.maximum(n, 1e-12)
    return (w / n, c[0] / n, c[1] / n, c[2] / n)


def quat_error_vector(q, qd, xp):
    """e_q = 2 sign(q_e,w) q_e,xyz with q_e = q^-1 qd (body frame, ~ the rotation vector)."""
    qe = quat_mul(quat_conj(q), qd)
    s = xp.where(qe[0] >= 0.0, 2.0, -2.0)
    return (s * qe[1], s * qe[2], s * qe[3])


def _where4(c, a, b, xp):
    return tuple(xp.where(c, ai, bi) for ai, bi in zip(a, b))


def tilt_prioritised_setpoint(q, qd, yaw_weight, xp):
    """PX4's mix of the reduced (tilt only) and the full attitude setpoint (module docstring)."""
    ez, ezd = quat_z_axis(q), quat_z_axis(qd)
    q_red = quat_between(ez, ezd, xp)
    degenerate = (xp.abs(q_red[1]) > 1.0 - 1e-5) | (xp.abs(q_red[2]) > 1.0 - 1e-5)
    qd_red = _where4(degenerate, qd, quat_mul(q_red, q), xp)
    q_mix = quat_mul(quat_conj(qd_red), qd)
    sgn = xp.where(q_mix[0] >= 0.0, 1.0, -1.0)
    half = xp.arctan2(sgn * q_mix[3], sgn * q_mix[0])  # q_mix is a rotation about z
    z = 0.0 * half
    return quat_mul(qd_red, (xp.cos(yaw_weight * half), z, z, xp.sin(yaw_weight * half)))


# --------------------------------------------------------------------------- attitude part

@dataclass(frozen=True)
class PidAttitudeParams:
    """PX4-style attitude P and rate PID (roll, pitch, yaw), rate gains per unit inertia."""

    k_att: Vec3 = spec((6.5, 6.5, 2.8), 0.0, 100.0, "1/s", "attitude P (MC_ROLL_P ...)")
    yaw_weight: float = spec(0.4, 0.0, 1.0, "", "yaw weight of the tilt-first mix "
                             "(MC_YAW_WEIGHT)")
    rate_max_rad_s: Vec3 = spec((3.84, 3.84, 3.49), 0.01, 100.0, "rad/s",
                                "rate setpoint limits (MC_ROLLRATE_MAX 220 deg/s ...)")
    kp_rate: Vec3 = spec((40.0, 40.0, 20.0), 0.0, 1e4, "1/s", "rate P / J")
    ki_rate: Vec3 = spec((400.0, 400.0, 40.0), 0.0, 1e5, "1/s^2", "rate I / J")
    kd_rate: Vec3 = spec((0.0, 0.0, 0.0), 0.0, 10.0, "", "rate D / J (on the measured rate)")
    kff_rate: Vec3 = spec((0.0, 0.0, 0.0), 0.0, 1e3, "1/s", "rate feed-forward / J")
    rate_int_max_rad_s2: Vec3 = spec((60.0, 60.0, 60.0), 0.0, 1e5, "rad/s^2",
                                     "rate integrator limit (MC_RR_INT_LIM ...)")
    rate_d_cutoff_hz: float = spec(30.0, 0.1, 1e4, "Hz", "low-pass of the rate derivative "
                                   "(IMU_DGYRO_CUTOFF)")
    inertia_kg_m2: Vec3 = spec((9.506e-3, 9.506e-3, 1.658e-2), 1e-6, 10.0, "kg m^2",
                               "nominal J (diagonal), the ADRC's")
    torque_max_nm: Vec3 = spec((5.0, 5.0, 5.0), 0.0, 1e3, "N m", "|tau_i| limit (the ADRC's)")


@dataclass(frozen=True)
class PidAttitudeState:
    rate_int: Vec3  #: rate integrator (rad/s^2)
    rate_prev: Vec3  #: last gyro reading (rad/s)
    wdot_f: Vec3  #: low-passed rate derivative (rad/s^2)
    sat_pos: Vec3  #: 1.0 where the last torque was clipped at +max, else 0.0
    sat_neg: Vec3  #: 1.0 where the last torque was clipped at -max


@dataclass(frozen=True)
class PidAttitudeOutput:
    tau_nm: Vec3
    rate_sp_rad_s: Vec3
    saturated: bool


class PidAttitude:
    """Attitude P + rate PID for one loop period (``step`` is pure in the state)."""

    def __init__(self, params: PidAttitudeParams, dt_s: float):
        if dt_s <= 0.0 or not math.isfinite(dt_s):
            raise ValueError("dt_s must be a positive number of seconds")
        self.params = params
        self.dt_s = dt_s
        self.param_values = param_values(params)
        xp = ops_for(*self.param_values)
        self.alpha = 1.0 - xp.exp(-2.0 * math.pi * params.rate_d_cutoff_hz * dt_s)
        # the yaw weight scales the yaw error by w_y: PX4 divides the yaw gain by it, so that
        # k_att[2] is the yaw gain of the linearised loop
        yw = params.yaw_weight
        kz = xp.where(yw > 1e-4, params.k_att[2] / xp.maximum(yw, 1e-4), 0.0)
        self.k_att = (params.k_att[0], params.k_att[1], kz)

    def initial_state(self, eta_rad, omega_b_rad_s) -> PidAttitudeState:
        z = 0.0 * eta_rad[0]
        zero = (z, z, z)
        return PidAttitudeState(zero, tuple(w + z for w in omega_b_rad_s), zero, zero, zero)

    def step(self, state, eta_d_rad, eta_rad, omega_b_rad_s, applied_tau_nm=None):
        """Setpoint eta_d, measured eta (rad) and body rates (rad/s) -> torque (N m)."""
        xp = ops_for(*eta_rad, *eta_d_rad, *omega_b_rad_s, *state.rate_int, *self.param_values)
        return self.step_q(state, quat_from_euler(eta_d_rad, xp), quat_from_euler(eta_rad, xp),
                           omega_b_rad_s, xp)

    def rate_setpoint_q(self, q_d, q, xp=None):
        """Steps 1 of the attitude part: the limited body-rate setpoint (rad/s) for the
        attitude ``q`` and the setpoint ``q_d`` (quaternions, body -> world)."""
        p = self.params
        if xp is None:
            xp = ops_for(*q, *q_d, *self.param_values)
        qd = tilt_prioritised_setpoint(q, q_d, p.yaw_weight, xp)
        eq = quat_error_vector(q, qd, xp)
        return tuple(xp.clip(self.k_att[i] * eq[i], -p.rate_max_rad_s[i], p.rate_max_rad_s[i])
                     for i in range(3))

    def step_q(self, state, q_d, q, omega_b_rad_s, xp=None):
        """:meth:`step` on quaternions (w, x, y, z; body -> world): an autopilot's own loop
        (quad_sim_node.core.onboard_attitude) takes its setpoint so."""
        p, h = self.params, self.dt_s
        if xp is None:
            xp = ops_for(*q, *q_d, *omega_b_rad_s, *state.rate_int, *self.param_values)
        r_all = self.rate_setpoint_q(q_d, q, xp)
        w = omega_b_rad_s
        tau, r_sp, ints, wdf, sp_, sn_ = [], [], [], [], [], []
        sat = False
        i400 = 1.0 / math.radians(400.0)
        for i in range(3):
            rs = r_all[i]
            e = rs - w[i]
            wd = state.wdot_f[i] + self.alpha * ((w[i] - state.rate_prev[i]) / h
                                                 - state.wdot_f[i])
            u = (p.kp_rate[i] * e + state.rate_int[i] - p.kd_rate[i] * wd
                 + p.kff_rate[i] * rs)
            t = p.inertia_kg_m2[i] * u
            tmax = p.torque_max_nm[i]
            tc = xp.clip(t, -tmax, tmax)
            sat = sat | (tc != t)
            # integrator: not further into a saturated torque (the previous step's, as the
            # mixer's flags reach PX4's rate controller one cycle late), reduced for large errors
            ei = xp.where(state.sat_pos[i] > 0.0, xp.minimum(e, 0.0), e)
            ei = xp.where(state.sat_neg[i] > 0.0, xp.maximum(ei, 0.0), ei)
            f = ei * i400
            f = xp.maximum(0.0, 1.0 - f * f)
            lim = p.rate_int_max_rad_s2[i]
            ints.append(xp.clip(state.rate_int[i] + f * p.ki_rate[i] * ei * h, -lim, lim))
            tau.append(tc)
            r_sp.append(rs)
            wdf.append(wd)
            sp_.append(xp.where(t > tmax, 1.0, 0.0))
            sn_.append(xp.where(t < -tmax, 1.0, 0.0))
        out = PidAttitudeOutput(tuple(tau), tuple(r_sp), sat)
        return out, PidAttitudeState(tuple(ints), tuple(w), tuple(wdf), tuple(sp_), tuple(sn_))
