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

Steps 2-4 are not written again here: they are :class:`quad_common.px4_attitude.PidAttitude`
(the PX4-style baseline's attitude law, the same code) on quaternions; this module adds the
tilt limit, the thrust limit and the parameter names of a vehicle.

``step(state, inputs, dt_s, params) -> (outputs, state)`` is pure; :class:`OnboardLoop` holds
one state for a caller (the vehicle node, the in-process runner).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

from quad_common import px4_attitude as px4
from quad_common.frames import quat_multiply
from quad_common.ops import ops_for
from quad_common.params import spec

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

DEG = math.pi / 180.0
_SCALAR = ops_for(0.0)  # this loop flies one vehicle: plain floats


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


# --------------------------------------------------------------------------- tilt limit

def _normalised(q: Quat) -> Quat:
    n = math.sqrt(sum(c * c for c in q))
    if not math.isfinite(n) or n < 1e-9:
        raise ValueError(f"quaternion {tuple(q)!r} is not a rotation")
    return tuple(c / n for c in q)


def z_axis(q: Quat) -> Vec3:
    """The body z axis in world coordinates (third column of R(q))."""
    return px4.quat_z_axis(q)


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
    q_tilt = (0.0, 1.0, 0.0, 0.0) if ez[2] < -1.0 + 1e-9 else \
        px4.quat_between((0.0, 0.0, 1.0), ez, _SCALAR)  # upside down: about x
    q_yaw = quat_multiply(px4.quat_conj(q_tilt), q_sp)
    s = math.hypot(q_tilt[1], q_tilt[2])
    axis = (q_tilt[1] / s, q_tilt[2] / s) if s > 1e-12 else (1.0, 0.0)
    h = 0.5 * tilt_max_rad
    q_lim = (math.cos(h), math.sin(h) * axis[0], math.sin(h) * axis[1], 0.0)
    return _normalised(quat_multiply(q_lim, q_yaw))


# --------------------------------------------------------------------------- the loop

@functools.lru_cache(maxsize=32)
def _law(params: OnboardAttitudeParams, dt_s: float) -> px4.PidAttitude:
    """Steps 2-4 are PX4's attitude and rate control, the one implementation of them
    (quad_common.px4_attitude, also the ``pid`` baseline's attitude law)."""
    p = params
    return px4.PidAttitude(px4.PidAttitudeParams(
        k_att=p.att_p, yaw_weight=p.yaw_weight, rate_max_rad_s=p.rate_max_rad_s,
        kp_rate=p.rate_p_1_s, ki_rate=p.rate_i_1_s2, kd_rate=p.rate_d, kff_rate=p.rate_ff,
        rate_int_max_rad_s2=p.rate_int_max_rad_s2, rate_d_cutoff_hz=p.rate_d_cutoff_hz,
        inertia_kg_m2=p.inertia_kg_m2, torque_max_nm=p.torque_max_nm), dt_s)


def attitude_rate_setpoint(q: Quat, q_sp: Quat, params: OnboardAttitudeParams) -> Vec3:
    """Steps 1-3 of the module docstring: the limited body-rate setpoint (rad/s)."""
    qd = limit_tilt(_normalised(q_sp), params.tilt_max_rad)
    return _law(params, 1.0).rate_setpoint_q(qd, _normalised(q), _SCALAR)


#: the state of the loop: PX4's rate integrator, the last gyro reading, the filtered rate
#: derivative and the saturation flags (quad_common.px4_attitude.PidAttitudeState); None before
#: the first step
OnboardAttitudeState = px4.PidAttitudeState


def initial_state() -> OnboardAttitudeState | None:
    return None


def step(state: OnboardAttitudeState | None, inputs: OnboardAttitudeInputs, dt_s: float,
         params: OnboardAttitudeParams) -> tuple[OnboardAttitudeOutputs, OnboardAttitudeState]:
    """One loop period h = ``dt_s``: tilt limit -> attitude P -> limited rate setpoint -> rate
    PID -> J u (steps 1-4)."""
    if not (dt_s > 0.0 and math.isfinite(dt_s)):
        raise ValueError(f"dt_s {dt_s!r}: must be a positive number of seconds")
    return _step(_law(params, float(dt_s)), state, inputs, params)


def _step(law: px4.PidAttitude, state, inputs: OnboardAttitudeInputs,
          params: OnboardAttitudeParams):
    """:func:`step` with the law for its period already made (:class:`OnboardLoop` keeps it:
    no lookup per control step)."""
    w = tuple(float(v) for v in inputs.omega_b_rad_s)
    if state is None:  # the first step: no derivative yet (the last reading is this one)
        state = law.initial_state((0.0, 0.0, 0.0), w)
    qd = limit_tilt(_normalised(inputs.q_sp_wxyz), params.tilt_max_rad)
    out, state = law.step_q(state, qd, _normalised(inputs.q_wxyz), w, _SCALAR)
    thrust = max(0.0, min(params.thrust_max_n, inputs.thrust_sp_n))
    return OnboardAttitudeOutputs(thrust, tuple(out.tau_nm), tuple(out.rate_sp_rad_s),
                                  bool(out.saturated) or thrust != inputs.thrust_sp_n), state


class OnboardLoop:
    """One onboard loop with its state, stepped at its period ``dt_s``."""

    def __init__(self, params: OnboardAttitudeParams, dt_s: float):
        if not (dt_s > 0.0 and math.isfinite(dt_s)):
            raise ValueError(f"dt_s {dt_s!r}: must be a positive number of seconds")
        self.params = params
        self.dt_s = dt_s
        self._law = _law(params, float(dt_s))
        self.state = initial_state()
        self.last: OnboardAttitudeOutputs | None = None

    def step(self, q_sp_wxyz: Quat, thrust_sp_n: float, q_wxyz: Quat,
             omega_b_rad_s: Vec3) -> OnboardAttitudeOutputs:
        out, self.state = _step(self._law, self.state, OnboardAttitudeInputs(
            tuple(q_sp_wxyz), thrust_sp_n, tuple(q_wxyz), tuple(omega_b_rad_s)), self.params)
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
