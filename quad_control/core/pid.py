"""Baseline: cascaded PID in the style of PX4's multicopter controller.

Implemented from the structure of PX4's ``mc_pos_control`` (PositionControl), ``mc_att_control``
(AttitudeControl, after Brescianini, Hehn & D'Andrea 2013; the P law acts on the setpoint itself,
without the reference model that recent PX4 main puts in front of it) and ``mc_rate_control``
(lib/rate_control), re-derived for this stack: world ENU (z up), body FLU, forces in N, gains in
acceleration units (PX4's ``*_ACC`` gains; the rate gains per unit inertia, the nominal inertia
J of the empty vehicle scaling them to torque, as the ADRC's b_0 does).

**Position part** (a ``PositionLaw``), per step of period h:

1. position P: :math:`v_{sp} = v_d + K_p (x_d - x)`; the horizontal part limited to
   ``vel_max_xy_m_s`` keeping the P part first (the feed-forward is shortened first), the
   vertical part to [-``vel_max_down_m_s``, ``vel_max_up_m_s``];
2. velocity PID: :math:`a_{sp} = \\ddot x_d + K_v (v_{sp} - v) + a_I - K_d \\dot v_f`, with
   :math:`\\dot v_f` the measured velocity differenced and low-passed (first order,
   ``vel_d_cutoff_hz``; the seam gives no accelerometer: every position law sees the same data);
3. thrust vector: direction :math:`b_3 = (a_{sp,x}, a_{sp,y}, g)/\\|\\cdot\\|` (gravity only, as
   PX4) limited to ``max_tilt_rad`` from e3, vertical thrust
   :math:`T_z = (a_{sp,z} + g)\\,\\hat T_h / g` with :math:`\\hat T_h` the hover-thrust estimate,
   :math:`T = b_3 T_z / b_{3z}`; then :math:`T_z` is clipped to [``min_thrust_n``,
   ``max_thrust_n``] and the horizontal part to :math:`\\sqrt{T_{max}^2 - T_z^2}` (altitude first);
4. anti-windup: vertical, the velocity error is not integrated while :math:`T_z` is at a bound and
   the error pushes further; horizontal, tracking anti-windup (Rundqwist 1990) with gain
   :math:`2/K_{v,x}` on the acceleration the limits took away,
   :math:`e_{v,xy} \\leftarrow e_{v,xy} - \\frac{2}{K_{v,x}}(T^{u}_{xy} - T_{xy})\\,g/\\hat T_h`,
   :math:`T^{u}_{xy} = T^{u}_z a_{sp,xy}/g` the thrust before the tilt and thrust limits.
   (PX4 compares :math:`a_{sp,xy}` with :math:`T_{xy} g/\\hat T_h`, which also differ, by the
   factor :math:`(a_{sp,z} + g)/g`, whenever :math:`a_{sp,z} \\ne 0`: with the hover thrust off,
   its anti-windup then acts without a limit and leaves a steady-state position error; here
   it acts only while a limit does.) Then :math:`a_I \\mathrel{+}= h K_i e_v`,
   :math:`|a_{I,z}| \\le g`;
5. hover-thrust estimate (PX4's mc_hover_thrust_estimator, a zero-order EKF): the model
   :math:`a_z = g\\,T_z / T_h - g` with the measured :math:`a_z` (the same filtered velocity
   difference) and :math:`T_z` of the previous step through the same low-pass (so that the two are
   synchronous); process noise ``hte_process_noise_n`` N/sqrt(s), measurement noise
   ``hte_acc_noise_m_s2``; :math:`\\hat T_h` starts at m g (``mass_kg``, the ASMC's initial mass)
   and stays in [``hte_min_n``, ``hte_max_n``]. When it changes, the vertical integrator is
   shifted so that the thrust is unchanged (PX4's updateHoverThrust):
   :math:`a_I' = a_I + (a_{sp,z} + g)\\hat T_h / \\hat T_h' - g - a_{sp,z}`.

The desired attitude: :math:`b_3 = T/\\|T\\|`, :math:`b_1 \\propto y_C \\times b_3` with
:math:`y_C = (-\\sin\\psi_d, \\cos\\psi_d, 0)`, :math:`b_2 = b_3 \\times b_1` (PX4's
bodyzToAttitude), sent as ZYX Euler angles; the thrust is :math:`\\|T\\|`.

**Attitude + rate part** (an ``AttitudeLaw``; the code is quad_common.px4_attitude, shared
with the attitude-level vehicle's onboard loop), at the inner-loop period h:

1. attitude P on quaternions: the reduced attitude :math:`q_{d,red} = q(e_z \\to e_{z,d})\\, q`
   (tilt first), mixed with the full setpoint by the yaw weight w_y:
   :math:`q_d' = q_{d,red}\\, (\\cos(w_y \\alpha), 0, 0, \\sin(w_y \\alpha))`, α the half angle of
   :math:`q_{d,red}^{-1} q_d`; error :math:`q_e = q^{-1} q_d'`,
   :math:`e_q = 2\\,\\mathrm{sign}(q_{e,w})\\, q_{e,xyz}`, :math:`\\omega_{sp} = K_{att} e_q`
   clipped to ``rate_max_rad_s`` (no yaw-rate feed-forward: the seam does not carry it); the
   yaw gain is divided by w_y (as PX4 does), so that K_att,z is the linearised yaw gain;
2. rate PID:
   :math:`\\tau = J\\,(K_P e_\\omega + \\omega_I - K_D \\dot\\omega_f + K_{FF}\\omega_{sp})`,
   :math:`e_\\omega = \\omega_{sp} - \\omega`, :math:`\\dot\\omega_f` the gyro differenced and
   low-passed (``rate_d_cutoff_hz``; first order here, PX4 a second-order one), clipped to
   ``torque_max_nm`` (the ADRC's);
3. integrator (PX4): not integrated further in the direction of a saturated torque,
   gain reduced as :math:`\\max(0, 1 - (e_\\omega/400^\\circ/s)^2)`, kept within
   ``rate_int_max_rad_s2``.

Linearised about hover (small angles, attitude loop ideal for the position loop, K_d = 0), each
position axis has the characteristic polynomial
:math:`s^3 + K_v s^2 + (K_v K_p + K_i) s + K_i K_p` and each attitude axis
:math:`s^3 + K_P s^2 + (K_P K_{att} + K_I) s + K_I K_{att}` (times the D-filter pole when K_D > 0);
test/test_baselines.py compares these roots with the eigenvalues of the implemented loop.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from quad_common.ops import ops_for
from quad_common.params import param_values, spec
from quad_common.px4_attitude import (  # noqa: F401 - the attitude part is shared
    PidAttitude,
    PidAttitudeOutput,
    PidAttitudeParams,
    PidAttitudeState,
    quat_between,
    quat_conj,
    quat_error_vector,
    quat_from_euler,
    quat_mul,
    quat_z_axis,
    tilt_prioritised_setpoint,
)

Vec3 = tuple[float, float, float]


# --------------------------------------------------------------------------- position part

@dataclass(frozen=True)
class PidPositionParams:
    """PX4-style position/velocity gains (x, y, z) and the ASMC's limits and initial mass."""

    kp_pos: Vec3 = spec((0.95, 0.95, 1.0), 0.0, 100.0, "1/s", "position P (MPC_XY_P, MPC_Z_P)")
    kp_vel: Vec3 = spec((1.8, 1.8, 4.0), 1e-3, 1000.0, "1/s",
                        "velocity P (MPC_XY_VEL_P_ACC, MPC_Z_VEL_P_ACC)")
    ki_vel: Vec3 = spec((0.4, 0.4, 2.0), 0.0, 1000.0, "1/s^2", "velocity I (MPC_*_VEL_I_ACC)")
    kd_vel: Vec3 = spec((0.2, 0.2, 0.0), 0.0, 100.0, "", "velocity D (MPC_*_VEL_D_ACC)")
    vel_d_cutoff_hz: float = spec(5.0, 0.1, 1000.0, "Hz", "low-pass of the velocity "
                                  "derivative (MPC_VELD_LP)")
    vel_max_xy_m_s: float = spec(12.0, 0.01, 100.0, "m/s", "horizontal velocity setpoint limit")
    vel_max_up_m_s: float = spec(3.0, 0.01, 100.0, "m/s", "climb rate limit")
    vel_max_down_m_s: float = spec(1.5, 0.01, 100.0, "m/s", "descent rate limit")
    mass_kg: float = spec(3.875, 0.01, 1000.0, "kg",
                          "m, the known mass (the ASMC's initial_mass_kg): T_h starts at m g")
    gravity_m_s2: float = spec(9.81, 0.0, 30.0, "m/s^2", "g")
    max_tilt_rad: float = spec(0.6, 0.01, 1.5, "rad", "largest tilt of the thrust")
    min_thrust_n: float = spec(0.5, 1e-3, 1e3, "N", "floor of the vertical thrust")
    max_thrust_n: float = spec(1000.0, 1e-3, 1e5, "N", "largest collective thrust")
    hover_estimate: bool = spec(True, doc="estimate the hover thrust online (PX4's HTE)")
    hte_process_noise_n: float = spec(0.3, 0.0, 100.0, "N/sqrt(s)",
                                      "hover-thrust random walk (PX4: HTE_HT_NOISE, normalised)")
    hte_acc_noise_m_s2: float = spec(0.5, 1e-3, 100.0, "m/s^2",
                                     "noise of the measured vertical acceleration")
    hte_min_n: float = spec(8.58375, 0.0, 1e5, "N", "lower bound of T_h (the ASMC's m_min g)")
    hte_max_n: float = spec(49.05, 0.0, 1e5, "N", "upper bound of T_h (the ASMC's m_max g)")

    def __post_init__(self):
        if not np.all((0.0 <= np.asarray(self.hte_min_n))
                      & (np.asarray(self.hte_min_n) <= self.hte_max_n)):
            raise ValueError("hover-thrust bounds: need 0 <= hte_min_n <= hte_max_n")


@dataclass(frozen=True)
class PidPositionState:
    vel_int: Vec3  #: a_I, velocity integrator (m/s^2)
    vel_prev: Vec3  #: last measured velocity (m/s)
    vdot_f: Vec3  #: low-passed velocity derivative (m/s^2)
    started: float  #: 0 before the first step (no derivative yet), then 1
    hover_n: float  #: T_h estimate (N)
    hover_var: float  #: its variance (N^2)
    tz_prev: float  #: vertical thrust of the last step (N)
    tz_f: float  #: tz_prev through the derivative's low-pass (N)


@dataclass(frozen=True)
class PidPositionOutput:
    thrust_n: float
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    thrust_w_n: Vec3  #: thrust vector after limiting (N, world)
    vel_sp_m_s: Vec3
    error_m: Vec3  #: x - x_d
    saturated: bool


def _constrain_xy(v0, v1, vmax, xp):
    """|v0 + s v1| <= vmax, the largest s in [0, 1]; v0 (the P part) shortened only if needed."""
    sx, sy = v0[0] + v1[0], v0[1] + v1[1]
    n_sum = xp.hypot(sx, sy)
    n0 = xp.hypot(v0[0], v0[1])
    # |v0 + s v1|^2 = vmax^2: a s^2 + 2 b s + c = 0, a > 0, c < 0 (when |v0| < vmax)
    a = v1[0] * v1[0] + v1[1] * v1[1]
    b = v0[0] * v1[0] + v0[1] * v1[1]
    c = n0 * n0 - vmax * vmax
    a_safe = xp.maximum(a, 1e-300)
    s = (-b + xp.sqrt(xp.maximum(b * b - a * c, 0.0))) / a_safe
    k0 = xp.where(n0 > 0.0, vmax / xp.maximum(n0, 1e-300), 0.0)
    ox = xp.where(n_sum <= vmax, sx, xp.where(n0 >= vmax, v0[0] * k0, v0[0] + s * v1[0]))
    oy = xp.where(n_sum <= vmax, sy, xp.where(n0 >= vmax, v0[1] * k0, v0[1] + s * v1[1]))
    return ox, oy


def attitude_from_thrust(t, psi_d, xp):
    """(phi, theta, psi) of PX4's bodyzToAttitude: b3 = t/|t|, b1 ~ y_C x b3, b2 = b3 x b1."""
    n = xp.sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2])
    b3 = (t[0] / n, t[1] / n, t[2] / n)
    yc = (-xp.sin(psi_d), xp.cos(psi_d), 0.0 * psi_d)
    b1 = (yc[1] * b3[2] - yc[2] * b3[1], yc[2] * b3[0] - yc[0] * b3[2],
          yc[0] * b3[1] - yc[1] * b3[0])
    m = xp.sqrt(b1[0] * b1[0] + b1[1] * b1[1] + b1[2] * b1[2])
    b1 = (b1[0] / m, b1[1] / m, b1[2] / m)
    b2 = (b3[1] * b1[2] - b3[2] * b1[1], b3[2] * b1[0] - b3[0] * b1[2],
          b3[0] * b1[1] - b3[1] * b1[0])
    # R = [b1 b2 b3]; ZYX extraction
    phi = xp.arctan2(b2[2], b3[2])
    theta = xp.arctan2(-b1[2], xp.hypot(b2[2], b3[2]))
    psi = xp.arctan2(b1[1], b1[0])
    return n, phi, theta, psi


def position_initial_state(params: PidPositionParams) -> PidPositionState:
    t_h = params.mass_kg * params.gravity_m_s2
    xp = ops_for(t_h, *param_values(params))
    t_h = xp.clip(t_h, params.hte_min_n, params.hte_max_n)
    z = 0.0 * t_h
    return PidPositionState((z, z, z), (z, z, z), (z, z, z), z, t_h, 0.01 * t_h * t_h + z,
                            t_h, t_h)


def feedforward_mass_change(state: PidPositionState, delta_kg, params) -> PidPositionState:
    """A known payload change (kg): T_h steps by delta g, within [hte_min_n, hte_max_n]."""
    xp = ops_for(state.hover_n, delta_kg, *param_values(params))
    t_h = xp.clip(state.hover_n + delta_kg * params.gravity_m_s2, params.hte_min_n,
                  params.hte_max_n)
    return dataclasses.replace(state, hover_n=t_h)


def position_step(state: PidPositionState, ref, pos_w_m: Vec3, vel_w_m_s: Vec3, dt_s: float,
                  params: PidPositionParams):
    """One outer-loop step -> (PidPositionOutput, next state)."""
    p = params
    xp = ops_for(*pos_w_m, *vel_w_m_s, *state.vel_int, state.hover_n, *param_values(p))
    g = p.gravity_m_s2
    t_h = state.hover_n
    err = tuple(pos_w_m[i] - ref.pos_m[i] for i in range(3))
    # 1. position P with velocity limits
    v0 = tuple(-p.kp_pos[i] * err[i] for i in range(3))
    vx, vy = _constrain_xy(v0, ref.vel_m_s, p.vel_max_xy_m_s, xp)
    vz = xp.clip(v0[2] + ref.vel_m_s[2], -p.vel_max_down_m_s, p.vel_max_up_m_s)
    v_sp = (vx, vy, vz)
    ev = [v_sp[i] - vel_w_m_s[i] for i in range(3)]
    # 2. velocity PID (derivative: velocity differenced, first-order low-pass)
    alpha = 1.0 - xp.exp(-2.0 * math.pi * p.vel_d_cutoff_hz * dt_s)
    vdot = tuple(state.started * (vel_w_m_s[i] - state.vel_prev[i]) / dt_s for i in range(3))
    vdot_f = tuple(state.vdot_f[i] + alpha * (vdot[i] - state.vdot_f[i]) for i in range(3))
    a_sp = [ref.acc_m_s2[i] + p.kp_vel[i] * ev[i] + state.vel_int[i] - p.kd_vel[i] * vdot_f[i]
            for i in range(3)]
    # 3. thrust vector: direction from (a_x, a_y, g), tilt-limited; T_z from the hover thrust
    bx, by, bz = a_sp[0], a_sp[1], g + 0.0 * a_sp[2]
    h = xp.hypot(bx, by)
    h_max = bz * xp.tan(p.max_tilt_rad)
    k = xp.where(h > h_max, h_max / xp.maximum(h, 1e-300), 1.0)
    bx, by = bx * k, by * k
    tz_raw = (a_sp[2] + g) * t_h / g
    t_max = p.max_thrust_n
    tz = xp.clip(tz_raw, p.min_thrust_n, t_max)
    # horizontal: the tilt-limited direction scaled with the clipped T_z, then the thrust bound
    txy_max = xp.sqrt(xp.maximum(t_max * t_max - tz * tz, 0.0))
    tx_d, ty_d = tz * bx / bz, tz * by / bz
    hn = xp.hypot(tx_d, ty_d)
    kk = xp.where(hn > txy_max, txy_max / xp.maximum(hn, 1e-300), 1.0)
    tx, ty = tx_d * kk, ty_d * kk
    saturated = (tz != tz_raw) | (k < 1.0) | (kk < 1.0)
    # 4. anti-windup
    stop_z = ((tz_raw <= p.min_thrust_n) & (ev[2] <= 0.0)) | ((tz_raw >= t_max) & (ev[2] >= 0.0))
    ev[2] = xp.where(stop_z, 0.0, ev[2])
    # horizontal tracking anti-windup on the acceleration the limits took away
    arw = 2.0 / p.kp_vel[0]
    k_acc = g / t_h
    ev[0] = ev[0] - arw * (tz_raw * a_sp[0] / g - tx) * k_acc
    ev[1] = ev[1] - arw * (tz_raw * a_sp[1] / g - ty) * k_acc
    vint = [state.vel_int[i] + p.ki_vel[i] * ev[i] * dt_s for i in range(3)]
    vint[2] = xp.clip(vint[2], -g, g)
    # 5. hover-thrust estimate (zero-order EKF), measured a_z against the synchronous T_z
    tz_f = state.tz_f + alpha * (state.tz_prev - state.tz_f)
    on = 1.0 if p.hover_estimate else 0.0
    on = on * state.started
    var = state.hover_var + on * p.hte_process_noise_n ** 2 * dt_s
    pred = g * tz_f / t_h - g
    hh = -g * tz_f / (t_h * t_h)
    s_inn = hh * hh * var + p.hte_acc_noise_m_s2 ** 2
    gain = on * var * hh / s_inn
    t_h_new = xp.clip(t_h + gain * (vdot_f[2] - pred), p.hte_min_n, p.hte_max_n)
    var_new = (1.0 - gain * hh) * var
    # bumpless: the integrator takes what the new T_h would change in the thrust
    vint[2] = vint[2] + (a_sp[2] + g) * t_h / t_h_new - g - a_sp[2]
    thrust, phi, theta, psi = attitude_from_thrust((tx, ty, tz), ref.yaw_rad, xp)
    one = 1.0 + 0.0 * state.started
    out = PidPositionOutput(thrust, phi, theta, psi, (tx, ty, tz), v_sp, err, saturated)
    return out, PidPositionState(tuple(vint), tuple(vel_w_m_s), vdot_f, one, t_h_new, var_new,
                                 tz, tz_f)
