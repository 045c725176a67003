"""Frame conversions (REP 103: world ENU, body FLU), ROS-free.

Quaternions are (w, x, y, z) of the rotation body -> world, i.e. the same rotation as
R(eta) = Rz(psi) Ry(theta) Rx(phi) of :mod:`quad_sim_node.core.dynamics`.
"""

from __future__ import annotations

import math

from quad_common.ops import SCALAR


def quaternion_from_euler(roll, pitch, yaw):
    """ZYX Euler angles (rad) -> unit quaternion (w, x, y, z)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def euler_from_quaternion(w, x, y, z):
    """Unit quaternion -> ZYX Euler angles (roll, pitch, yaw) in rad; pitch in [-pi/2, pi/2]."""
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    pitch = math.asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def world_to_body(eta, v):
    """R(eta)^T v: a world-frame vector in body coordinates."""
    sf, cf = math.sin(eta[0]), math.cos(eta[0])
    st, ct = math.sin(eta[1]), math.cos(eta[1])
    sp, cp = math.sin(eta[2]), math.cos(eta[2])
    r00, r01, r02 = ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp
    r10, r11, r12 = ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp
    r20, r21, r22 = -st, sf * ct, cf * ct
    x, y, z = v
    return (r00 * x + r10 * y + r20 * z, r01 * x + r11 * y + r21 * z, r02 * x + r12 * y + r22 * z)


def body_to_world(eta, v):
    """R(eta) v: a body-frame vector in world coordinates."""
    sf, cf = math.sin(eta[0]), math.cos(eta[0])
    st, ct = math.sin(eta[1]), math.cos(eta[1])
    sp, cp = math.sin(eta[2]), math.cos(eta[2])
    x, y, z = v
    return ((ct * cp) * x + (sf * st * cp - cf * sp) * y + (cf * st * cp + sf * sp) * z,
            (ct * sp) * x + (sf * st * sp + cf * cp) * y + (cf * st * sp - sf * cp) * z,
            (-st) * x + (sf * ct) * y + (cf * ct) * z)


def rotate(q, v):
    """``v`` rotated by the unit quaternion ``q`` = (w, x, y, z): a body-frame vector in world
    coordinates when ``q`` is the attitude (body -> world)."""
    w, x, y, z = q
    vx, vy, vz = v
    # t = 2 q_vec x v; v' = v + w t + q_vec x t
    tx, ty, tz = 2 * (y * vz - z * vy), 2 * (z * vx - x * vz), 2 * (x * vy - y * vx)
    return (vx + w * tx + y * tz - z * ty, vy + w * ty + z * tx - x * tz,
            vz + w * tz + x * ty - y * tx)


def rotate_inverse(q, v):
    """``v`` rotated by the inverse of the unit quaternion ``q``: a world-frame vector in the
    body frame of attitude ``q``."""
    w, x, y, z = q
    return rotate((w, -x, -y, -z), v)


def rotation_matrix(eta, xp=SCALAR):
    """R(eta) from {B} to {I}, exactly as printed in the paper, as a tuple of rows."""
    sf, cf = xp.sin(eta[0]), xp.cos(eta[0])
    st, ct = xp.sin(eta[1]), xp.cos(eta[1])
    sp, cp = xp.sin(eta[2]), xp.cos(eta[2])
    return (
        (ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp),
        (ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp),
        (-st, sf * ct, cf * ct),
    )


# ------------------------------------------------------------------ NED/FRD autopilots (bridges)
# PX4 and ArduPilot speak NED (world: x north, y east, z down) and FRD (body: x forward, y right,
# z down). These are the only conversions a bridge needs (docs/bridges.md); the controllers
# never see NED.
_S = math.sqrt(0.5)
#: rotates NED vectors into ENU: 180 deg about (1, 1, 0)/sqrt 2 (its own inverse up to sign)
Q_ENU_NED = (0.0, _S, _S, 0.0)
#: rotates FLU vectors into FRD: 180 deg about x (its own inverse up to sign)
Q_FRD_FLU = (0.0, 1.0, 0.0, 0.0)


def ned_to_enu(v):
    """A world vector NED (north, east, down) -> ENU (east, north, up); its own inverse."""
    return (v[1], v[0], -v[2])


def frd_to_flu(v):
    """A body vector FRD (forward, right, down) -> FLU (forward, left, up); its own inverse."""
    return (v[0], -v[1], -v[2])


enu_to_ned = ned_to_enu
flu_to_frd = frd_to_flu


def quat_multiply(a, b):
    """The Hamilton product a * b of quaternions (w, x, y, z)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def q_frd_ned_to_flu_enu(q_ned_frd):
    """Attitude FRD -> NED (w, x, y, z), as an autopilot reports it (PX4 ``VehicleOdometry.q``),
    -> attitude FLU -> ENU (REP 103): q_ENU<-FLU = q_ENU<-NED * q_NED<-FRD * q_FRD<-FLU."""
    return quat_multiply(quat_multiply(Q_ENU_NED, q_ned_frd), Q_FRD_FLU)


def q_flu_enu_to_frd_ned(q_enu_flu):
    """The inverse of :func:`q_frd_ned_to_flu_enu` (the same formula: both constant rotations
    are their own inverse up to sign)."""
    return quat_multiply(quat_multiply(Q_ENU_NED, q_enu_flu), Q_FRD_FLU)


def normalised_thrust_frd(thrust_n, max_thrust_n):
    """Collective thrust T (N, along +z FLU) as PX4's normalised body thrust setpoint
    (``VehicleThrustSetpoint.xyz``, FRD, in [-1, 1]): (0, 0, -T / T_max), clipped; ValueError
    for a non-finite value or T_max <= 0 (never forward those to an autopilot)."""
    if not (math.isfinite(thrust_n) and math.isfinite(max_thrust_n)) or max_thrust_n <= 0:
        raise ValueError(f"thrust {thrust_n!r} N / max {max_thrust_n!r} N: not finite or "
                         "max <= 0")
    return (0.0, 0.0, -min(max(thrust_n / max_thrust_n, 0.0), 1.0))


def normalised_torque_frd(torque_flu_nm, max_torque_nm):
    """Body torque τ (N m, FLU) as PX4's normalised torque setpoint
    (``VehicleTorqueSetpoint.xyz``, FRD, each in [-1, 1]): frd(τ) / τ_max per axis, clipped;
    ValueError for a non-finite value or a τ_max <= 0."""
    vals = tuple(torque_flu_nm) + tuple(max_torque_nm)
    if not all(math.isfinite(v) for v in vals) or min(max_torque_nm) <= 0:
        raise ValueError(f"torque {tuple(torque_flu_nm)!r} / max {tuple(max_torque_nm)!r}: not "
                         "finite or max <= 0")
    return tuple(min(max(t / m, -1.0), 1.0)
                 for t, m in zip(frd_to_flu(torque_flu_nm), max_torque_nm))


def check_unit_quaternion(q, tol=1e-3):
    """``q`` (w, x, y, z) if finite and within ``tol`` of unit norm, else ValueError: what a
    bridge checks before an attitude reaches an autopilot."""
    if not all(math.isfinite(c) for c in q):
        raise ValueError(f"quaternion {tuple(q)!r} is not finite")
    n = math.sqrt(sum(c * c for c in q))
    if abs(n - 1.0) > tol:
        raise ValueError(f"quaternion norm {n:.6f} is not 1 (tolerance {tol:g})")
    return tuple(q)
