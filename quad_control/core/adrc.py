"""Inner loop: active disturbance rejection control (ADRC) of roll, pitch and yaw.

Per Euler channel i (the paper's model): :math:`\\ddot\\eta_i = f_i + b_{0i}\\tau_i + d_i`, where
everything but :math:`b_{0i}\\tau_i` is lumped into the total disturbance :math:`x_{3i}`.
b_0i = 1 / I_ii of the nominal (empty) vehicle.

Extended state observer (third order, linear, bandwidth-parameterised). The continuous observer
of the paper has the characteristic polynomial :math:`(s+\\omega_o)^3`, i.e.
:math:`\\beta_1 = 3\\omega_o, \\beta_2 = 3\\omega_o^2, \\beta_3 = \\omega_o^3`. It runs here as a
*discrete current estimator* (Miklosovic, Radke & Gao, 2006): the triple-integrator model is
discretised exactly for a zero-order-held torque over the loop period h,

.. math::

    \\bar z_k = \\Phi \\hat z_{k-1} + \\Gamma \\tau_{k-1},\\quad
    \\Phi = \\begin{bmatrix}1&h&h^2/2\\\\0&1&h\\\\0&0&1\\end{bmatrix},\\quad
    \\Gamma = b_0 \\begin{bmatrix}h^2/2\\\\h\\\\0\\end{bmatrix},\\qquad
    \\hat z_k = \\bar z_k + L (\\eta_k - \\bar z_{1,k}),

with :math:`L = (1-\\beta^3,\\ \\tfrac{3}{2h}(1-\\beta)^2(1+\\beta),\\
\\tfrac{1}{h^2}(1-\\beta)^3)`,
which places all three eigenvalues of the error dynamics :math:`(I - L C)\\Phi` at
:math:`\\beta = e^{-\\omega_o h}` — the image of the continuous poles :math:`s = -\\omega_o` under
:math:`z = e^{sh}`. The observer is therefore stable for every h and every :math:`\\omega_o > 0`
(|beta| < 1), unlike a forward-Euler discretisation of the continuous ESO, which loses stability
once :math:`\\omega_o h` is large; and it uses the newest measurement (no extra sample of delay).

Tracking differentiator: Han's discrete time-optimal TD (``fhan``, Han 2009) gives a smooth
:math:`\\dot\\eta_{d,i}` from the outer loop's zero-order-held :math:`\\eta_{d,i}`;
r (rad/s^2) bounds
its acceleration, h0 (s) is its filtering horizon.

Control law (the paper's):

.. math::

    u_{0i} = k_{pi}(\\eta_{d,i} - \\hat z_{1i}) + k_{di}(\\dot\\eta_{d,i} - \\hat z_{2i}),\\qquad
    \\tau_i = (u_{0i} - \\hat z_{3i}) / b_{0i},

with :math:`k_p = \\omega_c^2, k_d = 2\\omega_c` (both closed-loop poles at :math:`-\\omega_c`).
The torque is clipped to ``torque_max_nm`` and the ESO is told the torque that was applied (the
clipped one, or a measured one passed in), so the observer never integrates torque that did not act.
Yaw angles are wrapped: innovations and errors use the shortest angle difference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from quad_common.ops import ops_for, wrap_angle
from quad_common.params import spec

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class AdrcParams:
    """Per-channel (roll, pitch, yaw) bandwidths and limits."""

    omega_o_rad_s: Vec3 = spec((60.0, 60.0, 40.0), 0.1, 1e4, "rad/s", "ESO bandwidth omega_o")
    omega_c_rad_s: Vec3 = spec((18.0, 18.0, 10.0), 0.1, 1e3, "rad/s", "controller bandwidth")
    inertia_kg_m2: Vec3 = spec((9.506e-3, 9.506e-3, 1.658e-2), 1e-6, 10.0, "kg m^2",
                               "nominal I_ii; b_0 = 1 / I_ii")
    td_r_rad_s2: Vec3 = spec((400.0, 400.0, 200.0), 1e-3, 1e6, "rad/s^2", "TD speed factor r")
    td_h0_s: float = spec(0.01, 1e-5, 1.0, "s", "TD filter horizon h0")
    torque_max_nm: Vec3 = spec((5.0, 5.0, 5.0), 0.0, 1e3, "N m", "|tau_i| limit")
    td_reference: bool = spec(False, doc="track the tracking differentiator's profile (P on "
                              "x1, D on x2, its acceleration fed forward) instead of P on the raw "
                              "setpoint: a setpoint step is followed without overshoot")
    td_feedforward: bool = spec(True, doc="with td_reference: feed the TD's acceleration "
                                "forward (false: P on x1, D on x2 only, for a noisy setpoint "
                                "whose differentiated profile would put chatter on the torques)")
    use_applied_torque: bool = spec(False, doc="feed the ESO the torque the vehicle reports "
                                    "as applied (wrench_applied), not the one commanded")

    @property
    def b0(self) -> Vec3:
        return tuple(1.0 / i for i in self.inertia_kg_m2)


@dataclass(frozen=True)
class AdrcState:
    """ESO estimates z = (z1, z2, z3) per channel, TD states, and the last applied torque."""

    z1: Vec3  #: angle estimate (rad)
    z2: Vec3  #: rate estimate (rad/s)
    z3: Vec3  #: total disturbance estimate (rad/s^2)
    td1: Vec3  #: TD tracked eta_d (rad)
    td2: Vec3  #: TD eta_d_dot (rad/s)
    tau_prev_nm: Vec3


@dataclass(frozen=True)
class AdrcOutput:
    tau_nm: Vec3
    eta_d_dot_rad_s: Vec3
    disturbance_rad_s2: Vec3  #: z3
    saturated: bool


def initial_state(eta_rad: Vec3, eta_d_rad: Vec3 | None = None) -> AdrcState:
    zero = (0.0 * eta_rad[0],) * 3
    eta_d = eta_rad if eta_d_rad is None else eta_d_rad
    return AdrcState(tuple(eta_rad), zero, zero, tuple(eta_d), zero, zero)


def eso_gains(omega_o, h):
    """Current-estimator gains L placing the observer eigenvalues at exp(-omega_o h)."""
    xp = ops_for(omega_o)
    beta = xp.exp(-omega_o * h)
    c = 1.0 - beta
    return (1.0 - beta**3, 1.5 * c * c * (1.0 + beta) / h, c**3 / (h * h))


def fhan(x1, x2, r, h0, xp):
    """Han's time-optimal synthesis function (x1: position error, x2: rate)."""
    d = r * h0 * h0
    a0 = h0 * x2
    y = x1 + a0
    a1 = xp.sqrt(d * (d + 8.0 * xp.abs(y)))
    a2 = a0 + xp.sign(y) * (a1 - d) * 0.5
    sy = (xp.sign(y + d) - xp.sign(y - d)) * 0.5
    a = (a0 + y - a2) * sy + a2
    sa = (xp.sign(a + d) - xp.sign(a - d)) * 0.5
    return -r * (a / d - xp.sign(a)) * sa - r * xp.sign(a)


class Adrc:
    """ADRC for one loop period. Gains are derived once here; ``step`` is pure in the state."""

    def __init__(self, params: AdrcParams, dt_s: float):
        if dt_s <= 0.0 or not math.isfinite(dt_s):
            raise ValueError("dt_s must be a positive number of seconds")
        self.params = params
        self.dt_s = dt_s
        h = dt_s
        self.L = tuple(eso_gains(w, h) for w in params.omega_o_rad_s)
        self.kp = tuple(w * w for w in params.omega_c_rad_s)
        self.kd = tuple(2.0 * w for w in params.omega_c_rad_s)
        self.b0 = params.b0

    def step(self, state: AdrcState, eta_d_rad: Vec3, eta_rad: Vec3,
             applied_tau_nm: Vec3 | None = None) -> tuple[AdrcOutput, AdrcState]:
        """One inner-loop step: measurement eta (rad) and setpoint eta_d (rad) -> tau (N m).

        ``applied_tau_nm`` is the torque that acted during the previous period if the vehicle
        reports it; otherwise the torque this controller commanded (after clipping) is used.
        """
        p, h = self.params, self.dt_s
        xp = ops_for(*eta_rad, *eta_d_rad, *state.z1)
        u_prev = state.tau_prev_nm if applied_tau_nm is None else applied_tau_nm
        z1n, z2n, z3n, t1n, t2n, taun = [], [], [], [], [], []
        sat = False
        for i in range(3):
            b0 = self.b0[i]
            l1, l2, l3 = self.L[i]
            z1, z2, z3 = state.z1[i], state.z2[i], state.z3[i]
            # predict with the torque applied over the last period (exact ZOH model)
            bu = b0 * u_prev[i]
            zb1 = z1 + h * z2 + 0.5 * h * h * (z3 + bu)
            zb2 = z2 + h * (z3 + bu)
            zb3 = z3
            # correct with the newest measurement
            innov = eta_rad[i] - zb1
            if i == 2:
                innov = wrap_angle(innov, xp)
            z1, z2, z3 = zb1 + l1 * innov, zb2 + l2 * innov, zb3 + l3 * innov
            # tracking differentiator on eta_d
            ref = eta_d_rad[i]
            d1 = state.td1[i] - ref
            if i == 2:
                d1 = wrap_angle(d1, xp)
            x1 = state.td1[i] + h * state.td2[i]
            fh = fhan(d1, state.td2[i], p.td_r_rad_s2[i], p.td_h0_s, xp)
            x2 = state.td2[i] + h * fh
            # PD on the estimates, disturbance cancellation
            # (td_reference: on the TD's profile x1, x2 with its acceleration fed forward unless
            # td_feedforward is off; else P on the raw setpoint, D on x2)
            err = (x1 if p.td_reference else ref) - z1
            if i == 2:
                err = wrap_angle(err, xp)
            u0 = self.kp[i] * err + self.kd[i] * (x2 - z2)
            if p.td_reference and p.td_feedforward:
                u0 = u0 + fh
            tau = (u0 - z3) / b0
            tmax = p.torque_max_nm[i]
            tau_c = xp.clip(tau, -tmax, tmax)
            sat = sat | (tau_c != tau)
            z1n.append(z1)
            z2n.append(z2)
            z3n.append(z3)
            t1n.append(x1)
            t2n.append(x2)
            taun.append(tau_c)
        tau_t = tuple(taun)
        out = AdrcOutput(tau_t, tuple(t2n), tuple(z3n), sat)
        return out, AdrcState(tuple(z1n), tuple(z2n), tuple(z3n), tuple(t1n), tuple(t2n), tau_t)
