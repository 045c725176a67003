"""Outer loop: adaptive sliding-mode position control with online mass estimation (ASMC).

Frames: world ENU (e3 up). Inputs are world-frame position/velocity and the reference
(xi_d, xi_d_dot, xi_d_ddot, psi_d). Output: desired collective thrust T_d (N, along body z) and
desired roll/pitch (phi_d, theta_d) (rad) for the inner loop.

The paper's law, per axis (Lambda, K, Gamma_1 diagonal):

.. math::

    e = \\xi - \\xi_d,\\quad s = \\dot e + \\Lambda e,\\quad
    \\bar U_1 = g e_3 + \\ddot\\xi_d - \\Lambda \\dot e - K s,\\quad
    U_1 = \\hat m \\bar U_1 - \\hat\\Delta_1,

    \\dot{\\hat\\Delta}_1 = \\Gamma_1 s,\\qquad
    \\dot{\\hat m} = \\mathrm{Proj}_{[m_{min}, m_{max}]}(-\\gamma_2 s^T \\bar U_1),

    \\theta_d = \\arctan\\frac{U_{1x} c_\\psi + U_{1y} s_\\psi}{U_{1z}},\\quad
    \\phi_d = \\arctan\\Big(c_{\\theta_d}
             \\frac{U_{1x} s_\\psi - U_{1y} c_\\psi}{U_{1z}}\\Big),\\quad
    T_d = \\frac{U_{1z}}{c_{\\phi_d} c_{\\theta_d}}.

Discretisation: the adaptive laws are integrated by forward Euler at the outer-loop period and
the mass estimate is then clipped to [m_min, m_max]; clipping after an Euler step is exactly the
projection of that step onto the interval, so m_hat never leaves its bounds.

U_1z <= 0 (the paper does not treat it: the extraction divides by U_1z and the vehicle cannot pull
down): the vertical component is floored at ``min_thrust_n`` (a small positive thrust) and the
horizontal component is then limited so that the tilt stays within ``max_tilt_rad``. The thrust
is limited to ``max_thrust_n`` (|U_1| = T_d): the vertical component first, then what is left
of the thrust bounds the horizontal one (altitude has priority over the horizontal). Whenever
U_1 is modified this way the step is marked saturated and the adaptive integrators (Delta_1_hat,
m_hat) are frozen for that step (conditional integration), so they do not wind up on a force the
vehicle is not producing.

Faster adaptation after an event (off by default): when |s_z| exceeds ``event_threshold_m_s``
the mass adaptation gain is multiplied by ``event_gamma2_boost`` for ``event_window_s`` after the
last such step (a payload step shows first as a vertical sliding-variable excursion).

An optional feed-forward of a known payload change (a cargo drone commands its own gripper):
``feedforward_mass_change(state, delta_kg, params)`` steps m_hat by delta at the event.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from quad_common.ops import ops_for
from quad_common.params import spec

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class AsmcParams:
    """ASMC gains and limits. Diagonal matrices as 3-tuples (x, y, z)."""

    lambda_: Vec3 = spec((0.1, 0.2, 2.3), 1e-3, 100.0, "1/s", "Lambda, sliding-surface slope")
    k: Vec3 = spec((6.3, 6.1, 3.9), 0.0, 1000.0, "1/s", "K, reaching gain")
    gamma1: Vec3 = spec((0.7, 0.7, 0.4), 0.0, 1e4, "N/m", "Gamma_1, Delta_1 adaptation gain")
    gamma2: float = spec(0.1, 0.0, 1e3, "kg s/m^2", "gamma_2, mass adaptation gain")
    mass_min_kg: float = spec(0.875, 0.01, 1000.0, "kg", "m_min, projection lower bound")
    mass_max_kg: float = spec(5.0, 0.01, 1000.0, "kg", "m_max, projection upper bound")
    gravity_m_s2: float = spec(9.81, 0.0, 30.0, "m/s^2", "g")
    max_tilt_rad: float = spec(0.6, 0.01, 1.5, "rad", "largest tilt of U_1 from vertical")
    min_thrust_n: float = spec(0.5, 1e-3, 1e3, "N", "floor of U_1z (keeps the extraction defined)")
    max_thrust_n: float = spec(1000.0, 1e-3, 1e5, "N",
                               "largest collective thrust |U_1| (the rotors' limit)")
    delta_max_n: float = spec(20.0, 0.0, 1e4, "N", "bound on each component of Delta_1_hat")
    initial_mass_kg: float = spec(3.875, 0.01, 1000.0, "kg", "m_hat at start (clipped to bounds)")
    event_gamma2_boost: float = spec(1.0, 1.0, 1e3, "",
                                     "gamma_2 multiplier after a detected payload event (1: off)")
    event_threshold_m_s: float = spec(0.1, 1e-3, 100.0, "m/s",
                                      "|s_z| above this marks a payload event")
    event_window_s: float = spec(2.0, 0.0, 60.0, "s", "how long the boost lasts after |s_z| "
                                 "last exceeded the threshold")

    def __post_init__(self):
        if not np.all((0.0 < np.asarray(self.mass_min_kg))
                      & (np.asarray(self.mass_min_kg) <= self.mass_max_kg)):
            raise ValueError("mass bounds: need 0 < mass_min_kg <= mass_max_kg")


@dataclass(frozen=True)
class AsmcState:
    """Adaptive estimates: m_hat (kg) and Delta_1_hat (N, world)."""

    mass_hat_kg: float
    delta_hat_n: Vec3 = (0.0, 0.0, 0.0)
    boost_s: float = 0.0  #: time left of the faster mass adaptation after a detected event (s)


@dataclass(frozen=True)
class AsmcOutput:
    thrust_n: float  #: T_d
    roll_rad: float  #: phi_d
    pitch_rad: float  #: theta_d
    yaw_rad: float  #: psi_d (passed through)
    u1_n: Vec3  #: U_1 after limiting (N, world)
    s: Vec3  #: sliding variable (m/s)
    error_m: Vec3  #: e = xi - xi_d (m)
    saturated: bool


def initial_state(params: AsmcParams) -> AsmcState:
    """m_hat = initial_mass_kg projected onto [m_min, m_max]; Delta_1_hat = 0."""
    xp = ops_for(params.initial_mass_kg, params.mass_min_kg, params.mass_max_kg)
    m = xp.clip(params.initial_mass_kg, params.mass_min_kg, params.mass_max_kg)
    z = 0.0 * m
    return AsmcState(m, (z, z, z))


def step(state: AsmcState, ref, pos_w_m: Vec3, vel_w_m_s: Vec3, dt_s: float,
         params: AsmcParams) -> tuple[AsmcOutput, AsmcState]:
    """One outer-loop step.

    ``ref`` has ``pos_m``, ``vel_m_s``, ``acc_m_s2`` (3 each) and ``yaw_rad``.
    """
    xp = ops_for(*pos_w_m, *vel_w_m_s, state.mass_hat_kg, *params.lambda_, *params.k)
    lam, kk, g1 = params.lambda_, params.k, params.gamma1
    g = params.gravity_m_s2
    e = tuple(pos_w_m[i] - ref.pos_m[i] for i in range(3))
    ed = tuple(vel_w_m_s[i] - ref.vel_m_s[i] for i in range(3))
    s = tuple(ed[i] + lam[i] * e[i] for i in range(3))
    ubar = [ref.acc_m_s2[i] - lam[i] * ed[i] - kk[i] * s[i] for i in range(3)]
    ubar[2] = ubar[2] + g
    m_hat = state.mass_hat_kg
    dh = state.delta_hat_n
    u = [m_hat * ubar[i] - dh[i] for i in range(3)]

    # U_1z <= 0 and tilt limiting (see module docstring)
    t_max = params.max_thrust_n
    uz = xp.minimum(xp.maximum(u[2], params.min_thrust_n), t_max)
    h = xp.hypot(u[0], u[1])
    h_max = xp.minimum(uz * xp.tan(params.max_tilt_rad),
                       xp.sqrt(xp.maximum(t_max * t_max - uz * uz, 0.0)))
    scale = xp.where(h > h_max, h_max / xp.maximum(h, 1e-12), 1.0)
    saturated = (uz != u[2]) | (scale < 1.0)
    ux, uy = u[0] * scale, u[1] * scale

    psi = ref.yaw_rad
    sp, cp = xp.sin(psi), xp.cos(psi)
    theta = xp.arctan((ux * cp + uy * sp) / uz)
    phi = xp.arctan(xp.cos(theta) * (ux * sp - uy * cp) / uz)
    thrust = uz / (xp.cos(phi) * xp.cos(theta))

    # adaptive laws, forward Euler, frozen while saturated; projection = clip
    run = xp.where(saturated, 0.0, 1.0)
    dmax = params.delta_max_n
    dh_next = tuple(xp.clip(dh[i] + run * dt_s * g1[i] * s[i], -dmax, dmax) for i in range(3))
    sub = s[0] * ubar[0] + s[1] * ubar[1] + s[2] * ubar[2]
    # faster adaptation after a detected event: |s_z| above the threshold (re)starts a window in
    # which gamma_2 is multiplied by event_gamma2_boost (1 = off, the paper's law)
    boost = params.event_gamma2_boost
    trig = (xp.abs(s[2]) > params.event_threshold_m_s) & (boost > 1.0)
    left = xp.where(trig, params.event_window_s, xp.maximum(state.boost_s - dt_s, 0.0))
    g2 = params.gamma2 * xp.where(left > 0.0, boost, 1.0)
    m_next = xp.clip(m_hat - run * dt_s * g2 * sub, params.mass_min_kg, params.mass_max_kg)
    out = AsmcOutput(thrust, phi, theta, psi, (ux, uy, uz), s, e, saturated)
    return out, AsmcState(m_next, dh_next, left)


def feedforward_mass_change(state: AsmcState, delta_kg, params: AsmcParams) -> AsmcState:
    """Step m_hat by a known payload change (kg), kept within the projection bounds."""
    xp = ops_for(state.mass_hat_kg, delta_kg)
    m = xp.clip(state.mass_hat_kg + delta_kg, params.mass_min_kg, params.mass_max_kg)
    return replace(state, mass_hat_kg=m)
