"""Newton-Euler rigid-body model of the paper (ZYX Euler angles), right-hand side and RK4.

Frames (REP 103): world {I} is ENU (z up, gravity along -e3), body {B} is FLU. Euler angles
eta = (phi, theta, psi) are roll, pitch, yaw in the Z-Y-X convention: R = Rz(psi) Ry(theta) Rx(phi)
maps body vectors to world vectors.

State vector x (12 components, each a float or an (N,) array):
``(X, Y, Z, Xd, Yd, Zd, phi, theta, psi, p, q, r)`` — position (m, world), velocity (m/s, world),
Euler angles (rad), body angular rate omega = (p, q, r) (rad/s, body).

Equations (the paper's symbols):

.. math::

    \\dot\\xi = v,\\qquad m \\dot v = -m g e_3 + F_{ext} + T R(\\eta) e_3,\\qquad
    \\dot\\eta = W(\\eta)\\,\\omega,\\qquad
    I \\dot\\omega = -\\omega \\times I\\omega - G_a + \\tau_{ext} + \\tau

with the gyroscopic moment :math:`G_a = \\omega \\times (0, 0, J_r \\Omega_r)^T` and, for a payload
of mass m_p held at body offset r_p from the vehicle's centre, the moment of its weight
:math:`r_p \\times R^T(-m_p g e_3)` added to the torques. (The reference point stays the vehicle
centre; the translational coupling terms of an offset payload are neglected, which is accurate for
offsets small against the arm length.)
"""

from __future__ import annotations

from quad_common.frames import rotation_matrix  # noqa: F401 - R(eta), used here and by MuJoCo
from quad_common.ops import SCALAR, ops_for


def euler_rate_matrix(eta, xp=SCALAR):
    """W(eta) with eta_dot = W(eta) omega (singular at theta = +-pi/2), as a tuple of rows."""
    sf, cf = xp.sin(eta[0]), xp.cos(eta[0])
    ct, tt = xp.cos(eta[1]), xp.tan(eta[1])
    return ((1.0, sf * tt, cf * tt), (0.0 * sf, cf, -sf), (0.0 * sf, sf / ct, cf / ct))


def inertia_inverse(i6):
    """Inverse of a symmetric inertia (Ixx, Iyy, Izz, Ixy, Ixz, Iyz) in the same 6-tuple form."""
    a, e, k, b, c, f = i6
    co_a = e * k - f * f
    co_b = c * f - b * k
    co_c = b * f - c * e
    det = a * co_a + b * co_b + c * co_c
    return (
        co_a / det,
        (a * k - c * c) / det,
        (a * e - b * b) / det,
        co_b / det,
        co_c / det,
        (b * c - a * f) / det,
    )


def sym_mul(i6, v):
    """Symmetric 3x3 (6-tuple form) times a 3-vector."""
    a, e, k, b, c, f = i6
    x, y, z = v
    return (a * x + b * y + c * z, b * x + e * y + f * z, c * x + f * y + k * z)


def rhs(x, thrust_n, tau_nm, force_w_n, torque_b_nm, mass_kg, inertia, inertia_inv,
        gyro_momentum_nms, payload_moment_arm_m, g):
    """x_dot = f(x, u): the paper's model. All inputs are held constant over the call.

    ``gyro_momentum_nms`` is J_r Omega_r (N m s). ``payload_moment_arm_m`` is m_p g r_p (N m per
    unit body-frame gravity direction) or None for a payload at the centre.
    """
    # the plant's inner loop: locals, no helper calls (sym_mul is written out, in its order)
    _, _, _, vx, vy, vz, phi, theta, psi, p, q, r = x
    xp = ops_for(phi, theta, psi)  # only the angles go through xp; the rest is arithmetic
    sf, cf = xp.sin(phi), xp.cos(phi)
    st, ct = xp.sin(theta), xp.cos(theta)
    sp, cp = xp.sin(psi), xp.cos(psi)
    a = thrust_n / mass_kg
    ax = a * (cf * st * cp + sf * sp) + force_w_n[0] / mass_kg
    ay = a * (cf * st * sp - sf * cp) + force_w_n[1] / mass_kg
    az = a * (cf * ct) + force_w_n[2] / mass_kg - g
    tt = st / ct
    phid = p + (sf * q + cf * r) * tt
    thed = cf * q - sf * r
    psid = (sf * q + cf * r) / ct
    i_a, i_e, i_k, i_b, i_c, i_f = inertia  # I omega
    ix = i_a * p + i_b * q + i_c * r
    iy = i_b * p + i_e * q + i_f * r
    iz = i_c * p + i_f * q + i_k * r
    h = gyro_momentum_nms
    mx = tau_nm[0] + torque_b_nm[0] - (q * iz - r * iy) - q * h
    my = tau_nm[1] + torque_b_nm[1] - (r * ix - p * iz) + p * h
    mz = tau_nm[2] + torque_b_nm[2] - (p * iy - q * ix)
    if payload_moment_arm_m is not None:
        # r_p x (m_p g) g_b with g_b = R^T (-e3) = (st, -sf ct, -cf ct)
        gx, gy, gz = st, -sf * ct, -cf * ct
        rx, ry, rz = payload_moment_arm_m
        mx = mx + ry * gz - rz * gy
        my = my + rz * gx - rx * gz
        mz = mz + rx * gy - ry * gx
    j_a, j_e, j_k, j_b, j_c, j_f = inertia_inv  # I^-1 (moments)
    return (vx, vy, vz, ax, ay, az, phid, thed, psid,
            j_a * mx + j_b * my + j_c * mz, j_b * mx + j_e * my + j_f * mz,
            j_c * mx + j_f * my + j_k * mz)


def rk4_step(f, x, dt_s, f_args_t0, f_args_mid, f_args_t1):
    """One classical RK4 step of x_dot = f(x, *args); args may differ at t, t+h/2 and t+h."""
    # list comprehensions, not generators: this is the plant's inner loop (~2x faster here)
    h2 = 0.5 * dt_s
    k1 = f(x, *f_args_t0)
    k2 = f([xi + h2 * ki for xi, ki in zip(x, k1)], *f_args_mid)
    k3 = f([xi + h2 * ki for xi, ki in zip(x, k2)], *f_args_mid)
    k4 = f([xi + dt_s * ki for xi, ki in zip(x, k3)], *f_args_t1)
    h6 = dt_s / 6.0
    return tuple([
        xi + h6 * (a + 2.0 * b + 2.0 * c + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4)
    ])
