"""A vehicle's own attitude and rate loop, modelled on PX4's multicopter controller (ROS-free).

Frames: world ENU, body FLU (REP 103); quaternions (w, x, y, z) of the rotation body -> world
(:mod:`quad_common.frames`). This is the *vehicle's* loop (an autopilot's onboard controller
that takes an attitude and a collective thrust, e.g. PX4 offboard ``VehicleAttitudeSetpoint``),
so it lives beside the plant in quad_sim_node, not in quad_control: the controllers never import
it, and it never imports them.

It follows PX4-Autopilot (``src/modules/mc_att_control/AttitudeControl/AttitudeControl.cpp``,
``AttitudeControl::update``, and ``src/lib/rate_control/rate_control.cpp``, ``RateControl::update``
and ``updateIntegral``), per loop period h. Not modelled: the yaw-rate feed-forward, and the
second-order reference model that recent PX4 versions run on the attitude setpoint
(``setRefModelFrequency``; the P law then tracks the model's attitude, here the setpoint
itself). Steps:

1. **Tilt limit** (PX4 applies ``MPC_TILTMAX_AIR`` where the setpoint is made, in the position
   controller; an attitude-level vehicle must apply it itself): if the setpoint's body z axis is
   tilted by more than :math:`\\theta_{max}` from the world z axis, it is brought back to
   :math:`\\theta_{max}` about the same horizontal axis, its heading kept.
2. **Tilt first, yaw weighted** (AttitudeControl::update): with :math:`e_z`, :math:`e_{z,d}` the
   body z axes of q and q_d, :math:`q_{red}` the shortest rotation taking :math:`e_z` to
   :math:`e_{z,d}`, :math:`q_{d,red} = q_{red} q`, :math:`q_{mix} = q_{d,red}^{-1} q_d` (a
   rotation about z by :math:`\\alpha`), the setpoint used is
   :math:`q_{d,red}\\,\\mathrm{rot}_z(w_\\psi \\alpha)` (``MC_YAW_WEIGHT`` :math:`w_\\psi` = 0.4).
3. **Attitude P**: :math:`q_e = q^{-1} q_d`, :math:`e_q = 2\\,\\mathrm{sign}(q_{e,w})\\,
   q_{e,xyz}`, :math:`\\omega_{sp} = K_{att} e_q` with :math:`K_{att}` = (``MC_ROLL_P``,
   ``MC_PITCH_P``, ``MC_YAW_P`` / :math:`w_\\psi`) = (6.5, 6.5, 2.8 / 0.4), each component
   limited to (``MC_ROLLRATE_MAX``, ``MC_PITCHRATE_MAX``, ``MC_YAWRATE_MAX``) = (220, 220,
   200) deg/s.
4. **Rate PID** (RateControl::update): :math:`e_\\omega = \\omega_{sp} - \\omega`,
   :math:`u = K_P e_\\omega + I - K_D \\dot\\omega_f + K_{FF} \\omega_{sp}` with
   :math:`\\dot\\omega_f` the measured rate's derivative through a first-order low-pass
   (PX4: ``IMU_DGYRO_CUTOFF``); the integrator :math:`I \\mathrel{+}= f\\,K_I e_\\omega h`,
   :math:`f = \\max(0, 1 - (e_\\omega / 400°/s)^2)` (PX4's "less integral for large errors"),
   not into a torque that saturated at the previous step, and clipped to ±``int_max``.
   **Units**: PX4's rate controller outputs a normalised torque in [-1, 1]; ours outputs N m:
   :math:`\\tau = J u`, the gains are *per unit inertia* (u in rad/s², :math:`K_P` in 1/s,
   :math:`K_I` in 1/s², the integrator in rad/s²) and J is the vehicle's nominal diagonal
   inertia, so the same gains fit a heavier or lighter airframe. τ is clipped to ±``torque_max``.

The collective thrust passes through, clipped to [0, ``thrust_max_n``].

``step(state, inputs, dt_s, params) -> (outputs, state)`` is pure; :class:`OnboardLoop` holds
one state for a caller (the vehicle node, the in-process runner).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from quad_common.frames import quat_multiply
from quad_common.params import spec

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

DEG = math.pi / 180.0


@dataclass(frozen=True)
class OnboardAttitudeParams:
    """PX4-style attitude P and rate PID (roll, pitch, yaw); rate gains per unit inertia."""

    att_p: Vec3 = spec((6.5, 6.5, 2.8), 0.0, 100.0, "1/s",
                       "attitude P (MC_ROLL_P, MC_PITCH_P, MC_YAW_P)")
    yaw_weight: float = spec(0.4, 0.0, 1.0, "", "yaw weight of the tilt-first mix "
                             "(MC_YAW_WEIGHT)")
    rate_max_rad_s: Vec3 = spec((220.0 * DEG, 220.0 * DEG, 200.0 * DEG), 0.01, 100.0, "rad/s",
                                "body-rate setpoint limits (MC_ROLLRATE_MAX, MC_PITCHRATE_MAX "
                                "220 deg/s, MC_YAWRATE_MAX 200 deg/s)")
    tilt_max_rad: float = spec(45.0 * DEG, 0.0, math.pi, "rad",
                               "largest tilt of the setpoint (MPC_TILTMAX_AIR 45 deg)")
    rate_p_1_s: Vec3 = spec((40.0, 40.0, 20.0), 0.0, 1e4, "1/s", "rate P / J")
    rate_i_1_s2: Vec3 = spec((400.0, 400.0, 40.0), 0.0, 1e5, "1/s^2", "rate I / J")
    rate_d: Vec3 = spec((0.0, 0.0, 0.0), 0.0, 10.0, "", "rate D / J (on the measured rate)")
    rate_ff: Vec3 = spec((0.0, 0.0, 0.0), 0.0, 1e3, "1/s", "rate feed-forward / J")
    rate_int_max_rad_s2: Vec3 = spec((60.0, 60.0, 60.0), 0.0, 1e5, "rad/s^2",
                                     "rate integrator limit (MC_RR_INT_LIM ...) / J")
    rate_d_cutoff_hz: float = spec(30.0, 0.1, 1e4, "Hz", "low-pass of the rate derivative "
                                   "(IMU_DGYRO_CUTOFF)")
    inertia_kg_m2: Vec3 = spec((9.506e-3, 9.506e-3, 1.658e-2), 1e-6, 10.0, "kg m^2",
                               "the vehicle's nominal J (diagonal): tau = J u")
    torque_max_nm: Vec3 = spec((5.0, 5.0, 5.0), 0.0, 1e3, "N m", "|tau_i| limit")
    thrust_max_n: float = spec(100.0, 0.0, 1e5, "N", "collective thrust limit")


@dataclass(frozen=True)
class OnboardAttitudeState:
    rate_int_rad_s2: Vec3 = (0.0, 0.0, 0.0)  #: rate integrator (per unit inertia)
    rate_prev_rad_s: Vec3 | None = None  #: last gyro reading (None before the first step)
    wdot_f_rad_s2: Vec3 = (0.0, 0.0, 0.0)  #: low-passed rate derivative
    sat_sign: Vec3 = (0.0, 0.0, 0.0)  #: +1 / -1 where the last torque was clipped, else 0


@dataclass(frozen=True)
class OnboardAttitudeInputs:
    q_sp_wxyz: Quat  #: attitude setpoint, body -> world
    thrust_sp_n: float  #: collective thrust setpoint along +z body (N)
    q_wxyz: Quat  #: measured attitude, body -> world
    omega_b_rad_s: Vec3  #: measured body rates (FLU)


@dataclass(frozen=True)
class OnboardAttitudeOutputs:
    thrust_n: float
    tau_nm: Vec3  #: body torque (FLU)
    rate_sp_rad_s: Vec3 = field(default=(0.0, 0.0, 0.0))  #: the limited body-rate setpoint
    saturated: bool = False


# --------------------------------------------------------------------------- quaternions

def _conj(q: Quat) -> Quat:
    return (q[0], -q[1], -q[2], -q[3])


def _normalised(q: Quat) -> Quat:
    n = math.sqrt(sum(c * c for c in q))
    if not math.isfinite(n) or n < 1e-9:
        raise ValueError(f"quaternion {tuple(q)!r} is not a rotation")
    return tuple(c / n for c in q)


def z_axis(q: Quat) -> Vec3:
    """The body z axis in world coordinates (third column of R(q))."""
    w, x, y, z = q
    return (2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y))


def _between(u: Vec3, v: Vec3) -> Quat:
    """The shortest rotation taking unit u to unit v (PX4's Quatf(u, v))."""
    c = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
    w = 1.0 + u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
    if w < 1e-9:  # opposite: any axis normal to u
        a = (0.0, -u[2], u[1]) if abs(u[0]) < 0.9 else (-u[2], 0.0, u[0])
        return _normalised((0.0, *a))
    return _normalised((w, *c))


def tilt(q: Quat) -> float:
    """The angle (rad) between the body z axis and the world z axis."""
    return math.acos(max(-1.0, min(1.0, z_axis(q)[2])))


def limit_tilt(q_sp: Quat, tilt_max_rad: float) -> Quat:
    """``q_sp`` with its tilt brought back to ``tilt_max_rad`` about the same horizontal axis
    (the heading of the yaw-only part kept); unchanged when within the limit."""
    ang = tilt(q_sp)
    if ang <= tilt_max_rad:
        return q_sp
    # q_sp = q_tilt * q_yaw with q_yaw about world z; q_tilt about a horizontal axis
    ez = z_axis(q_sp)
    q_tilt = _between((0.0, 0.0, 1.0), ez)
    q_yaw = quat_multiply(_conj(q_tilt), q_sp)
    s = math.hypot(q_tilt[1], q_tilt[2])
    axis = (q_tilt[1] / s, q_tilt[2] / s) if s > 1e-12 else (1.0, 0.0)
    h = 0.5 * tilt_max_rad
    q_lim = (math.cos(h), math.sin(h) * axis[0], math.sin(h) * axis[1], 0.0)
    return _normalised(quat_multiply(q_lim, q_yaw))


def attitude_rate_setpoint(q: Quat, q_sp: Quat, params: OnboardAttitudeParams) -> Vec3:
    """Steps 1-3 of the module docstring: the limited body-rate setpoint (rad/s)."""
    p = params
    qd = limit_tilt(_normalised(q_sp), p.tilt_max_rad)
    q = _normalised(q)
    e_z, e_zd = z_axis(q), z_axis(qd)
    q_red = _between(e_z, e_zd)
    if abs(q_red[1]) > 1.0 - 1e-5 or abs(q_red[2]) > 1.0 - 1e-5:
        qd_red = qd  # 180 deg of tilt: the full setpoint (PX4's special case)
    else:
        qd_red = quat_multiply(q_red, q)
    q_mix = quat_multiply(_conj(qd_red), qd)
    if q_mix[0] < 0.0:  # canonicalise
        q_mix = tuple(-c for c in q_mix)
    w = max(-1.0, min(1.0, q_mix[0]))
    zc = max(-1.0, min(1.0, q_mix[3]))
    yw = p.yaw_weight
    qd = quat_multiply(qd_red, (math.cos(yw * math.acos(w)), 0.0, 0.0,
                                math.sin(yw * math.asin(zc))))
    qe = quat_multiply(_conj(q), qd)
    s = 2.0 if qe[0] >= 0.0 else -2.0
    eq = (s * qe[1], s * qe[2], s * qe[3])
    # PX4 setProportionalGain: the yaw gain divided by the yaw weight
    k = (p.att_p[0], p.att_p[1], p.att_p[2] / yw if yw > 1e-4 else 0.0)
    return tuple(max(-m, min(m, ki * e)) for ki, e, m in zip(k, eq, p.rate_max_rad_s))


def initial_state() -> OnboardAttitudeState:
    return OnboardAttitudeState()


def step(state: OnboardAttitudeState, inputs: OnboardAttitudeInputs, dt_s: float,
         params: OnboardAttitudeParams) -> tuple[OnboardAttitudeOutputs, OnboardAttitudeState]:
    """One loop period h = ``dt_s``: attitude P -> limited rate setpoint -> rate PID -> J u."""
    if not (dt_s > 0.0 and math.isfinite(dt_s)):
        raise ValueError(f"dt_s {dt_s!r}: must be a positive number of seconds")
    p = params
    rs = attitude_rate_setpoint(inputs.q_wxyz, inputs.q_sp_wxyz, p)
    w = inputs.omega_b_rad_s
    prev = state.rate_prev_rad_s if state.rate_prev_rad_s is not None else w
    alpha = 1.0 - math.exp(-2.0 * math.pi * p.rate_d_cutoff_hz * dt_s)
    i400 = 1.0 / (400.0 * DEG)
    tau, ints, wdf, sat_sign = [], [], [], []
    for i in range(3):
        e = rs[i] - w[i]
        wd = state.wdot_f_rad_s2[i] + alpha * ((w[i] - prev[i]) / dt_s - state.wdot_f_rad_s2[i])
        u = p.rate_p_1_s[i] * e + state.rate_int_rad_s2[i] - p.rate_d[i] * wd \
            + p.rate_ff[i] * rs[i]
        t = p.inertia_kg_m2[i] * u
        tmax = p.torque_max_nm[i]
        tc = max(-tmax, min(tmax, t))
        # integrator: not further into the torque that saturated last step; less for big errors
        sg = state.sat_sign[i]
        ei = min(e, 0.0) if sg > 0.0 else (max(e, 0.0) if sg < 0.0 else e)
        f = max(0.0, 1.0 - (ei * i400) ** 2)
        lim = p.rate_int_max_rad_s2[i]
        i_new = state.rate_int_rad_s2[i] + f * p.rate_i_1_s2[i] * ei * dt_s
        ints.append(max(-lim, min(lim, i_new)))
        tau.append(tc)
        wdf.append(wd)
        sat_sign.append(1.0 if t > tmax else (-1.0 if t < -tmax else 0.0))
    thrust = max(0.0, min(p.thrust_max_n, inputs.thrust_sp_n))
    out = OnboardAttitudeOutputs(thrust, tuple(tau), tuple(rs),
                                 any(s != 0.0 for s in sat_sign) or thrust != inputs.thrust_sp_n)
    return out, OnboardAttitudeState(tuple(ints), tuple(w), tuple(wdf), tuple(sat_sign))


class OnboardLoop:
    """One onboard loop with its state, stepped at its period ``dt_s``."""

    def __init__(self, params: OnboardAttitudeParams, dt_s: float):
        if not (dt_s > 0.0 and math.isfinite(dt_s)):
            raise ValueError(f"dt_s {dt_s!r}: must be a positive number of seconds")
        self.params = params
        self.dt_s = dt_s
        self.state = initial_state()
        self.last: OnboardAttitudeOutputs | None = None

    def step(self, q_sp_wxyz: Quat, thrust_sp_n: float, q_wxyz: Quat,
             omega_b_rad_s: Vec3) -> OnboardAttitudeOutputs:
        out, self.state = step(self.state, OnboardAttitudeInputs(
            tuple(q_sp_wxyz), thrust_sp_n, tuple(q_wxyz), tuple(omega_b_rad_s)), self.dt_s,
            self.params)
        self.last = out
        return out


def for_vehicle(vehicle, **overrides) -> OnboardAttitudeParams:
    """The default params with the inertia of ``vehicle`` (a VehicleParams: the empty
    airframe's J, what an autopilot is tuned for) and a thrust limit of 4 rotors at full speed
    when it has rotors, then ``overrides``."""
    kw = {"inertia_kg_m2": (float(vehicle.ixx_kg_m2), float(vehicle.iyy_kg_m2),
                            float(vehicle.izz_kg_m2))}
    b = getattr(vehicle, "thrust_coeff_n_s2", None)
    wmax = getattr(vehicle, "rotor_speed_max_rad_s", None)
    if b is not None and wmax is not None:
        kw["thrust_max_n"] = float(4.0 * b * wmax * wmax)
    kw.update(overrides)
    return OnboardAttitudeParams(**kw)
