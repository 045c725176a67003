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
