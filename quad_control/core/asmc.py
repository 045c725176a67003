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

After a thrust dip (off by default, ``tilt_margin_rad`` 0): for ``tilt_margin_s`` after U_1z was
last below half the hover thrust, U_1's horizontal part is its equilibrium (zero tracking error,
m_hat xi_d'' - Delta_hat) plus a deviation of at most ``tilt_margin_rad`` of tilt that moves at
most ``tilt_rate_rad_s`` (and keeps that rate after the window until it meets the law's), with
Delta_hat_x, Delta_hat_y held while it is limited: a release's drift is taken back without
swinging the attitude past the new equilibrium (docs/mass_estimation.md).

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
ESTIMATORS = ("paper", "composite", "reid")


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
    thrust_floor_frac: float = spec(0.0, 0.0, 1.0, "", "U_1z is at least this fraction of the "
                                    "hover thrust m_hat g - Delta_hat_z (0: only min_thrust_n)")
    tilt_floor_frac: float = spec(0.0, 0.0, 1.0, "", "the tilt of the attitude setpoint is "
                                  "that of U_1 with U_1z >= this fraction of the hover thrust "
                                  "m_hat g - Delta_hat_z (0: the paper's extraction)")
    tilt_margin_rad: float = spec(0.0, 0.0, 1.5, "rad", "for tilt_margin_s after a thrust dip "
                                  "(U_1z below half the hover thrust), U_1's horizontal part "
                                  "is its equilibrium m_hat xi_d'' - Delta_hat plus at most this "
                                  "tilt (tan, of the hover thrust) (0: off)")
    tilt_rate_rad_s: float = spec(0.0, 0.0, 100.0, "rad/s", "with tilt_margin_rad: that "
                                  "deviation (tan, per world axis) moves at most this fast, "
                                  "also after the window until it has caught up (0: no limit)")
    tilt_margin_s: float = spec(1.0, 0.0, 60.0, "s", "tilt_margin_rad: how long after U_1z was "
                                "last below half the hover thrust")
    # mass estimators beyond the paper's law (docs/mass_estimation.md); "paper" is the law above
    estimator: str = spec("paper", unit="", doc="mass estimator: paper (sliding-variable "
                          "gradient), composite (+ prediction error, Slotine-Li), reid (event-"
                          "triggered least squares re-identification)",
                          choices=ESTIMATORS)
    odom_delay_s: float = spec(0.0, 0.0, 1.0, "s", "transport delay of the odometry, as the "
                               "estimator models it (at most one outer period)")
    thrust_lag_s: float = spec(0.0, 0.0, 1.0, "s", "first-order lag of the applied thrust behind "
                               "the command, as the estimator models it (0: none)")
    composite_gain: float = spec(0.0, 0.0, 100.0, "s", "composite: weight of the prediction "
                                 "error (per unit mass, m/s^2) beside s in both adaptive laws")
    reid_threshold_m_s2: float = spec(1.5, 1e-3, 1e3, "m/s^2", "reid: |filtered unexplained "
                                      "vertical acceleration| above this opens a window")
    reid_detect_filter_s: float = spec(0.03, 0.0, 10.0, "s", "reid: time constant of the "
                                       "residual filter of the detector")
    reid_window_s: float = spec(1.0, 0.0, 60.0, "s", "reid: length of the re-identification "
                                "window after the residual last exceeded the threshold")
    reid_mass_sd_kg: float = spec(2.0, 1e-6, 1e3, "kg", "reid: standard deviation of the mass "
                                  "step assumed at a reset (covariance resetting)")
    reid_force_sd_n: float = spec(0.5, 1e-6, 1e3, "N", "reid: standard deviation of the force "
                                  "step assumed at a reset (the wind is smooth: small)")
    reid_noise_sd_m_s2: float = spec(1.0, 1e-6, 1e3, "m/s^2", "reid: noise of one measured "
                                     "acceleration sample (weights the data against the prior)")
    reid_forget_s: float = spec(0.0, 0.0, 1e3, "s", "reid: forgetting time constant inside a "
                                "window (0: none, plain least squares)")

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
    # the estimators beyond the paper's (docs/mass_estimation.md); unused by "paper"
    primed: float = 0.0  #: 1 once vel_prev_z / u_prev_z hold the previous step's values
    vel_prev_z: float = 0.0  #: measured vertical velocity at the previous step (m/s)
    u_prev_z: float = 0.0  #: U_1z commanded at the previous step (N)
    u_app_z: float = 0.0  #: modelled applied U_1z at this step's start (thrust_lag_s) (N)
    u_mean_prev: float = 0.0  #: modelled mean applied U_1z over the step before the last (N)
    resid_f: float = 0.0  #: filtered unexplained vertical acceleration (m/s^2)
    window_s: float = 0.0  #: reid: time left of the re-identification window (s)
    p11: float = 0.0  #: reid: covariance of (1/m, F_z/m), entries 11, 12, 22
    p12: float = 0.0
    p22: float = 0.0
    # tilt_margin_rad / tilt_rate_rad_s: the horizontal command's deviation from its equilibrium
    primed_q: float = 0.0  #: 1 once q_prev_x, q_prev_y hold the previous step's deviation
    q_prev_x: float = 0.0  #: the previous step's deviation (tan of the hover thrust), x and y
    q_prev_y: float = 0.0
    q_rate_on: float = 0.0  #: 1 while the deviation was limited at the previous step
    margin_s: float = 0.0  #: time left of the tilt_margin_rad limit after a thrust dip (s)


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
    est = params.estimator
    margin_on = _any(params.tilt_margin_rad > 0.0)
    # the hover thrust before this step's estimate (what the tilt margin's dip is judged by)
    hover0 = state.mass_hat_kg * g - state.delta_hat_n[2] if margin_on else None
    if est != "paper":
        # measurement update from this step's velocity and the previous step's thrust, before
        # the law uses m_hat (docs/mass_estimation.md)
        state, hold_z = _estimate(state, vel_w_m_s[2], dt_s, params, xp)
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
    hover = m_hat * g - dh[2]  # the vertical thrust the estimates say hovering takes
    uz_min = xp.maximum(params.min_thrust_n, params.thrust_floor_frac * hover)
    uz = xp.minimum(xp.maximum(u[2], uz_min), t_max)
    h = xp.hypot(u[0], u[1])
    h_max = xp.minimum(uz * xp.tan(params.max_tilt_rad),
                       xp.sqrt(xp.maximum(t_max * t_max - uz * uz, 0.0)))
    scale = xp.where(h > h_max, h_max / xp.maximum(h, 1e-12), 1.0)
    saturated = (uz != u[2]) | (scale < 1.0)
    ux, uy = u[0] * scale, u[1] * scale

    # after a thrust dip (a release: U_1z below half the hover thrust the estimates gave at the
    # step's start), for tilt_margin_s: the horizontal command is its equilibrium (zero tracking
    # error, m_hat xi_d'' - Delta_hat; followed at once) plus a deviation, in tilt (tan) of the
    # hover thrust, of at most tilt_margin_rad that moves at most tilt_rate_rad_s: the drift of
    # the dip is taken back without swinging the attitude past the new equilibrium.
    # Delta_hat_x, Delta_hat_y hold while the deviation is limited (no windup). The deviation is
    # that of the command as tilt-limited above: in the dip's first steps (U_1z small) it points
    # back towards no tilt, and the rate limit carries that
    if margin_on:
        ux, uy, lim, margin = _tilt_margin(state, params, ref, u[2], uz, ux, uy, hover, hover0,
                                           m_hat, dh, dt_s, xp)
    else:  # off (the default): nothing of it is computed, the state's fields stay as they are
        lim, margin = False, {}

    # thrust dips (a release): the tilt is taken with U_1z at least tilt_floor_frac times the
    # hover thrust the estimates ask for (m_hat g - Delta_hat_z), so the attitude setpoint does
    # not swing while the thrust is small; the horizontal force is then short of U_1's (scaled
    # by uz / uz_dir) and Delta_hat_x, Delta_hat_y hold. Not marked saturated: a hover thrust
    # taken from a wrong Delta_hat_z must not hold the z integrator that corrects it
    uz_dir = xp.maximum(uz, params.tilt_floor_frac * hover)
    short = uz / uz_dir
    ux, uy = ux * short, uy * short
    hold_xy = (short < 1.0) | lim

    psi = ref.yaw_rad
    sp, cp = xp.sin(psi), xp.cos(psi)
    theta = xp.arctan((ux * cp + uy * sp) / uz)
    phi = xp.arctan(xp.cos(theta) * (ux * sp - uy * cp) / uz)
    thrust = uz / (xp.cos(phi) * xp.cos(theta))

    # adaptive laws, forward Euler, frozen while saturated; projection = clip
    run = xp.where(saturated, 0.0, 1.0)
    run_z = run
    if est != "paper":
        run_z = run * (1.0 - hold_z)  # reid: the window's least squares owns m_hat, Delta_hat_z
    dmax = params.delta_max_n
    run_xy = run * xp.where(hold_xy, 0.0, 1.0)
    dh_next = tuple(xp.clip(dh[i] + (run_z if i == 2 else run_xy) * dt_s * g1[i] * s[i], -dmax,
                            dmax) for i in range(3))
    sub = s[0] * ubar[0] + s[1] * ubar[1] + s[2] * ubar[2]
    # faster adaptation after a detected event: |s_z| above the threshold (re)starts a window in
    # which gamma_2 is multiplied by event_gamma2_boost (1 = off, the paper's law)
    boost = params.event_gamma2_boost
    trig = (xp.abs(s[2]) > params.event_threshold_m_s) & (boost > 1.0)
    left = xp.where(trig, params.event_window_s, xp.maximum(state.boost_s - dt_s, 0.0))
    g2 = params.gamma2 * xp.where(left > 0.0, boost, 1.0)
    m_next = xp.clip(m_hat - run_z * dt_s * g2 * sub, params.mass_min_kg, params.mass_max_kg)
    out = AsmcOutput(thrust, phi, theta, psi, (ux, uy, uz), s, e, saturated)
    if est == "paper":
        return out, replace(state, mass_hat_kg=m_next, delta_hat_n=dh_next, boost_s=left,
                            **margin)
    return out, replace(state, mass_hat_kg=m_next, delta_hat_n=dh_next, boost_s=left,
                        **margin,
                        primed=1.0 + 0.0 * m_next, vel_prev_z=vel_w_m_s[2] + 0.0 * m_next,
                        u_prev_z=uz)


def _any(x) -> bool:
    """Whether a condition holds anywhere (a bool, or an (N,) array of a batch)."""
    return x if isinstance(x, bool) else bool(np.any(x))


def _tilt_margin(state, params, ref, u1z, uz, ux0, uy0, hover, hover0, m_hat, dh, dt_s, xp):
    """The horizontal command after a thrust dip (``tilt_margin_rad`` > 0; module docstring),
    from the tilt-limited one ``ux0, uy0``: ``(ux, uy, limited, state fields)``."""
    marg = params.tilt_margin_rad
    dip = (marg > 0.0) & (u1z < 0.5 * hover0)
    m_left = xp.where(dip, params.tilt_margin_s, xp.maximum(state.margin_s - dt_s, 0.0))
    on_m = m_left > 0.0
    hh = xp.maximum(hover, params.min_thrust_n)
    eqx = m_hat * ref.acc_m_s2[0] - dh[0]
    eqy = m_hat * ref.acc_m_s2[1] - dh[1]
    dqx, dqy = (ux0 - eqx) / hh, (uy0 - eqy) / hh
    dq = xp.hypot(dqx, dqy)
    dq_max = xp.tan(marg)
    f = xp.where(on_m & (dq > dq_max), dq_max / xp.maximum(dq, 1e-12), 1.0)
    qx, qy = dqx * f, dqy * f
    # the rate limit lasts beyond the window until the deviation has caught up (q_rate_on):
    # the end of the window is not a step of the setpoint
    rl = ((on_m | (state.q_rate_on > 0.0)) & (params.tilt_rate_rad_s > 0.0)
          & (state.primed_q > 0.0))
    step_max = params.tilt_rate_rad_s * dt_s
    qxr = xp.clip(qx, state.q_prev_x - step_max, state.q_prev_x + step_max)
    qyr = xp.clip(qy, state.q_prev_y - step_max, state.q_prev_y + step_max)
    qx = xp.where(rl, qxr, qx)
    qy = xp.where(rl, qyr, qy)
    lim = (on_m | rl) & ((qx != dqx) | (qy != dqy))
    q_next = (qx, qy)
    # the limited command's tilt, taken on U_1z floored by tilt_floor_frac, within max_tilt_rad
    ux, uy = eqx + qx * hh, eqy + qy * hh
    hl = xp.hypot(ux, uy)
    hl_max = xp.maximum(uz, params.tilt_floor_frac * hover) * xp.tan(params.max_tilt_rad)
    sl = xp.where(hl > hl_max, hl_max / xp.maximum(hl, 1e-12), 1.0)
    ux = xp.where(lim, ux * sl, ux0)
    uy = xp.where(lim, uy * sl, uy0)

    rate = params.tilt_rate_rad_s > 0.0  # the deviation is kept only when it is rate-limited
    fields = {"margin_s": m_left,
              "primed_q": xp.where(rate, 1.0, state.primed_q),
              "q_prev_x": xp.where(rate, q_next[0], state.q_prev_x),
              "q_prev_y": xp.where(rate, q_next[1], state.q_prev_y),
              "q_rate_on": xp.where(rate & lim, 1.0, 0.0)}
    return ux, uy, lim, fields


def _applied_thrust(state: AsmcState, dt_s, params: AsmcParams, xp):
    """(mean, end) of the modelled applied U_1z over the last step: the command held (zero-order
    hold) through a first-order lag of ``thrust_lag_s`` (none: the command itself)."""
    u, u0 = state.u_prev_z, state.u_app_z
    tau = params.thrust_lag_s
    e = xp.exp(-dt_s / xp.maximum(tau, 1e-9))  # tau = 0: e = 0, mean = end = the command
    return u + (u0 - u) * (tau / dt_s) * (1.0 - e), u + (u0 - u) * e


def _estimate(state: AsmcState, vel_z, dt_s, params: AsmcParams, xp):
    """The measurement update of the composite / reid estimators; (state, hold_z).

    Vertical model over the last step (world z up): m a = U_1z - m g + F_z, a = the measured
    velocity difference / dt, U_1z the applied thrust's vertical component (the previous
    command, through the modelled lag), i.e. y = a + g = U_1z / m + F_z / m. ``hold_z`` is 1 where
    the paper's integrators of m_hat and Delta_hat_z are to be held this step (inside a reid
    window), else 0.
    """
    g = params.gravity_m_s2
    on = state.primed  # 0 at the first step: no previous velocity yet
    u_now, u_end = _applied_thrust(state, dt_s, params, xp)
    # a delayed velocity difference spans the last odom_delay_s of the step before as well
    w = xp.minimum(params.odom_delay_s / dt_s, 1.0)
    u_mean = w * state.u_mean_prev + (1.0 - w) * u_now
    y = (vel_z - state.vel_prev_z) / dt_s + g
    m = state.mass_hat_kg
    dz = state.delta_hat_n[2]
    mmin, mmax = params.mass_min_kg, params.mass_max_kg
    if params.estimator == "composite":
        # Slotine-Li composite term with the tracking law's own gains (gamma_2, Gamma_1z): the
        # prediction error of the applied force eps = m_hat y - Delta_hat_z - U_1z (N), per unit
        # of m_hat and weighted by composite_gain (s), is added to the sliding variable
        eps = on * (m * y - dz - u_mean) / m
        kc = dt_s * params.composite_gain
        m_new = xp.clip(m - kc * params.gamma2 * y * eps, mmin, mmax)
        dz_new = xp.clip(dz + kc * params.gamma1[2] * eps, -params.delta_max_n,
                         params.delta_max_n)
        st = replace(state, mass_hat_kg=m_new,
                     delta_hat_n=(state.delta_hat_n[0], state.delta_hat_n[1], dz_new),
                     u_app_z=u_end, u_mean_prev=u_now)
        return st, 0.0 * m
    # reid: theta = (1/m, F_z/m), prior from (m_hat, Delta_hat_z)
    th1, th2 = 1.0 / m, dz / m
    r = on * (y - th1 * u_mean - th2)  # unexplained vertical acceleration (m/s^2)
    bd = dt_s / (params.reid_detect_filter_s + dt_s)
    rf = state.resid_f + bd * (r - state.resid_f)
    trig = xp.abs(rf) > params.reid_threshold_m_s2
    fresh = trig & (state.window_s <= 0.0)  # a new window: covariance reset from the prior
    sm2 = (params.reid_mass_sd_kg / (m * m)) ** 2  # var(1/m) = sd_m^2 / m^4 (delta method)
    q11 = sm2
    q12 = dz * sm2
    q22 = (params.reid_force_sd_n / m) ** 2 + dz * dz * sm2
    p11 = xp.where(fresh, q11, state.p11)
    p12 = xp.where(fresh, q12, state.p12)
    p22 = xp.where(fresh, q22, state.p22)
    left = xp.where(trig, params.reid_window_s, xp.maximum(state.window_s - dt_s, 0.0))
    win = xp.where(left > 0.0, on, 0.0)
    # one RLS step with regressor h = (U_1z, 1), noise variance R, forgetting lam inside windows
    h1 = u_mean
    ph1 = p11 * h1 + p12
    ph2 = p12 * h1 + p22
    den = h1 * ph1 + ph2 + params.reid_noise_sd_m_s2 ** 2
    k1, k2 = win * ph1 / den, win * ph2 / den
    tf = params.reid_forget_s
    lam = xp.where(tf > 0.0, xp.exp(-dt_s / xp.maximum(tf, 1e-9)), 1.0)
    fl = win / lam + (1.0 - win)
    p11n = (p11 - k1 * ph1) * fl
    p12n = (p12 - k1 * ph2) * fl
    p22n = (p22 - k2 * ph2) * fl
    # projection onto the mass bounds: theta_1 clipped, theta_2 its conditional mean given the
    # clipped theta_1 (so a step beyond the bounds does not leak into the force estimate)
    th1u = th1 + k1 * r
    th1 = xp.clip(th1u, 1.0 / mmax, 1.0 / mmin)
    th2 = th2 + k2 * r + (p12n / xp.maximum(p11n, 1e-300)) * (th1 - th1u)
    m_new = xp.clip(1.0 / th1, mmin, mmax)
    dz_new = xp.clip(th2 / th1, -params.delta_max_n, params.delta_max_n)
    st = replace(state, mass_hat_kg=m_new,
                 delta_hat_n=(state.delta_hat_n[0], state.delta_hat_n[1], dz_new),
                 u_app_z=u_end, u_mean_prev=u_now, resid_f=rf, window_s=left * on,
                 p11=p11n, p12=p12n, p22=p22n)
    return st, win


def feedforward_mass_change(state: AsmcState, delta_kg, params: AsmcParams) -> AsmcState:
    """Step m_hat by a known payload change (kg), kept within the projection bounds."""
    xp = ops_for(state.mass_hat_kg, delta_kg)
    m = xp.clip(state.mass_hat_kg + delta_kg, params.mass_min_kg, params.mass_max_kg)
    return replace(state, mass_hat_kg=m)
