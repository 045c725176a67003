"""The simulated vehicle: state, payload changes and one fixed-step physics update.

``step(state, thrust_n, tau_nm, dt_s, vehicle, disturbances) -> (state, applied)`` advances the
vehicle by one RK4 step with the wrench held (zero-order hold) and returns the wrench actually
applied (equal to the command for the ideal actuator model, saturated by the rotors otherwise).
Frames and state layout are those of :mod:`quad_sim_node.core.dynamics`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from quad_common.ops import ops_for
from quad_sim_node.core import dynamics
from quad_sim_node.core.disturbances import Disturbances
from quad_sim_node.core.vehicle import VehicleParams, allocate, mix, rotor_speed_net, unmix

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class PlantState:
    """Everything the plant integrates or carries between steps."""

    t_s: float
    x: tuple  #: 12-component state, see dynamics
    payload_kg: float  #: m_p, mass carried besides the empty vehicle
    payload_offset_b_m: Vec3  #: r_p, where the payload sits in the body frame
    inertia: tuple  #: total inertia about the vehicle centre (Ixx, Iyy, Izz, Ixy, Ixz, Iyz)
    inertia_inv: tuple
    #: actuator state with rotor lag (vehicle.motor_time_constant_s > 0), else None:
    #: the four rotor speeds Omega_i (rad/s) for 'rotors', the wrench (T, tau_x, tau_y, tau_z)
    #: for 'ideal'
    actuator: tuple | None = None

    def mass_kg(self, vehicle: VehicleParams):
        return vehicle.mass_kg + self.payload_kg

    @property
    def pos_w_m(self) -> Vec3:
        return self.x[0:3]

    @property
    def vel_w_m_s(self) -> Vec3:
        return self.x[3:6]

    @property
    def eta_rad(self) -> Vec3:
        return self.x[6:9]

    @property
    def omega_b_rad_s(self) -> Vec3:
        return self.x[9:12]


@dataclass(frozen=True)
class AppliedWrench:
    thrust_n: float
    tau_nm: Vec3
    saturated: bool


def _inertia(vehicle: VehicleParams, payload_kg, offset):
    """Vehicle inertia plus the payload as a point mass: I0 + m_p (|r|^2 E - r r^T)."""
    rx, ry, rz = offset
    m = payload_kg
    return (
        vehicle.ixx_kg_m2 + m * (ry * ry + rz * rz),
        vehicle.iyy_kg_m2 + m * (rx * rx + rz * rz),
        vehicle.izz_kg_m2 + m * (rx * rx + ry * ry),
        -m * rx * ry,
        -m * rx * rz,
        -m * ry * rz,
    )


def initial_state(vehicle: VehicleParams, payload_kg=0.0, payload_offset_b_m=(0.0, 0.0, 0.0),
                  x0=None, t_s: float = 0.0) -> PlantState:
    """Vehicle at rest at the origin (or at ``x0``) carrying ``payload_kg``."""
    x = tuple(x0) if x0 is not None else (0.0,) * 12
    i6 = _inertia(vehicle, payload_kg, payload_offset_b_m)
    return PlantState(t_s, x, payload_kg, tuple(payload_offset_b_m), i6,
                      dynamics.inertia_inverse(i6), hover_actuator(vehicle, payload_kg))


def hover_actuator(vehicle: VehicleParams, payload_kg):
    """Lagged actuator state at hover (the rotors spun up before t = 0), or None without lag."""
    tm = vehicle.motor_time_constant_s
    if ops_for(tm) is not np and tm <= 0.0:  # an (N,) array of time constants is all > 0
        return None
    thrust = (vehicle.mass_kg + payload_kg) * vehicle.gravity_m_s2
    z = 0.0 * thrust
    if vehicle.actuator_model == "ideal":
        return (thrust, z, z, z)
    xp = ops_for(thrust)
    w = xp.clip(thrust / (4.0 * vehicle.thrust_coeff_n_s2), vehicle.rotor_speed_min_rad_s**2,
                vehicle.rotor_speed_max_rad_s**2)
    o = xp.sqrt(w)
    return (o, o, o, o)


def change_payload(state: PlantState, vehicle: VehicleParams, delta_kg,
                   offset_b_m: Vec3 | None = None) -> PlantState:
    """Pick up (delta > 0) or release (delta < 0) payload; optionally move it to a new offset."""
    m = state.payload_kg + delta_kg
    off = tuple(offset_b_m) if offset_b_m is not None else state.payload_offset_b_m
    i6 = _inertia(vehicle, m, off)
    return replace(state, payload_kg=m, payload_offset_b_m=off, inertia=i6,
                   inertia_inv=dynamics.inertia_inverse(i6))


def apply_actuators(thrust_n, tau_nm, vehicle: VehicleParams):
    """(applied wrench, rotor speeds squared) for the vehicle's actuator model."""
    if vehicle.actuator_model == "ideal":
        w = unmix(thrust_n, tau_nm, vehicle)
        return AppliedWrench(thrust_n, tuple(tau_nm), False), w
    w = allocate(thrust_n, tau_nm, vehicle)
    t_app, tau_app = mix(w, vehicle)
    xp = ops_for(thrust_n, *tau_nm)
    err = xp.abs(t_app - thrust_n) + sum(xp.abs(a - c) for a, c in zip(tau_app, tau_nm))
    return AppliedWrench(t_app, tau_app, err > 1e-9 * (1.0 + xp.abs(thrust_n))), w


def _lagged_step(state: PlantState, thrust_n, tau_nm, dt_s, vehicle, disturbances):
    """RK4 step with first-order actuator lag, integrated exactly under the held command.

    Each actuator state a (Omega_i, or the wrench for the 'ideal' model) follows
    tau_m a' = c - a toward its target c (the commanded rotor speeds after the mixer's clipping,
    or the commanded wrench), so a(s) = c + (a0 - c) exp(-s / tau_m). The wrench (and the
    gyroscopic momentum) are evaluated at the three RK4 stages t, t + h/2, t + h; the applied
    wrench returned is their Simpson average, the mean wrench that acted over the step.
    """
    tm = vehicle.motor_time_constant_s
    a0 = state.actuator
    xp = ops_for(thrust_n, *tau_nm, *a0)
    if vehicle.actuator_model == "ideal":
        target = (thrust_n, *tau_nm)
        saturated = False
    else:
        cmd_app, w_cmd = apply_actuators(thrust_n, tau_nm, vehicle)
        target = tuple(xp.sqrt(xp.maximum(wi, 0.0)) for wi in w_cmd)
        saturated = cmd_app.saturated

    xk = ops_for(tm)  # math.exp for one time constant, numpy for an (N,) array of them

    def at(s):
        k = xk.exp(-s / tm)
        return tuple(c + (a - c) * k for a, c in zip(a0, target))

    stages = (a0, at(0.5 * dt_s), at(dt_s))
    wrenches, moms = [], []
    for a in stages:
        if vehicle.actuator_model == "ideal":
            wrenches.append((a[0], (a[1], a[2], a[3])))
            moms.append(vehicle.rotor_inertia_kg_m2 * rotor_speed_net(unmix(a[0], a[1:], vehicle)))
        else:
            w = tuple(o * o for o in a)
            wrenches.append(mix(w, vehicle))
            moms.append(vehicle.rotor_inertia_kg_m2 * (a[0] - a[1] + a[2] - a[3]))
    t0 = state.t_s
    m = state.mass_kg(vehicle)
    arm = payload_arm(state, vehicle)
    tail = (m, state.inertia, state.inertia_inv)

    def args(i, t):
        return (wrenches[i][0], wrenches[i][1], *disturbances.at(t)) + tail + (
            moms[i], arm, vehicle.gravity_m_s2)

    x = dynamics.rk4_step(dynamics.rhs, state.x, dt_s, args(0, t0), args(1, t0 + 0.5 * dt_s),
                          args(2, t0 + dt_s))
    (t_a, q_a), (t_m, q_m), (t_b, q_b) = wrenches
    mean_t = (t_a + 4.0 * t_m + t_b) / 6.0
    mean_q = tuple((a + 4.0 * b + c) / 6.0 for a, b, c in zip(q_a, q_m, q_b))
    return _advanced(state, t0 + dt_s, x, stages[2]), AppliedWrench(mean_t, mean_q, saturated)


def _advanced(state: PlantState, t_s, x, actuator) -> PlantState:
    """``state`` at ``t_s`` with ``x`` and ``actuator``: dataclasses.replace without its cost
    (~4 us a call, once a physics step)."""
    return PlantState(t_s, x, state.payload_kg, state.payload_offset_b_m, state.inertia,
                      state.inertia_inv, actuator)


def payload_arm(state: PlantState, vehicle: VehicleParams):
    """m_p g r_p, the payload weight's lever (N m) in the body frame, or None for a payload at
    the centre (the dynamics then skip its moment). An (N,) array of offsets always gives the
    arm (a zero arm adds an exact zero moment)."""
    off = state.payload_offset_b_m
    if ops_for(*off) is np or off[0] != 0.0 or off[1] != 0.0 or off[2] != 0.0:
        k = state.payload_kg * vehicle.gravity_m_s2
        return (k * off[0], k * off[1], k * off[2])
    return None


def step(state: PlantState, thrust_n, tau_nm, dt_s: float, vehicle: VehicleParams,
         disturbances: Disturbances) -> tuple[PlantState, AppliedWrench]:
    """Advance the plant by ``dt_s`` (RK4) with the wrench (T [N], tau [N m]) held constant.

    With rotor lag (``vehicle.motor_time_constant_s > 0``) the command is the held input and
    the actuators follow it (:func:`_lagged_step`).
    """
    if state.actuator is not None:
        return _lagged_step(state, thrust_n, tau_nm, dt_s, vehicle, disturbances)
    applied, w = apply_actuators(thrust_n, tau_nm, vehicle)
    t0 = state.t_s
    m = state.mass_kg(vehicle)
    h = vehicle.rotor_inertia_kg_m2 * rotor_speed_net(w)
    common = (m, state.inertia, state.inertia_inv, h, payload_arm(state, vehicle),
              vehicle.gravity_m_s2)

    def args(t):
        return (applied.thrust_n, applied.tau_nm, *disturbances.at(t)) + common

    a0 = args(t0)
    am = args(t0 + 0.5 * dt_s)
    a1 = args(t0 + dt_s)
    x = dynamics.rk4_step(dynamics.rhs, state.x, dt_s, a0, am, a1)
    return _advanced(state, t0 + dt_s, x, None), applied
