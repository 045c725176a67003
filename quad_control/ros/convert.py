"""Message <-> core conversions. Stamps are integer nanoseconds of the sender's clock."""

from __future__ import annotations

import math
import struct

from builtin_interfaces.msg import Time

from quad_control.core.frames import body_to_world, euler_from_quaternion, quaternion_from_euler
from quad_control.core.trajectory import Reference


def peek_stamp_ns(cdr: bytes) -> int:
    """header.stamp (ns) of a serialized message that starts with a std_msgs/Header.

    CDR: a 4-byte encapsulation header, then int32 sec and uint32 nanosec, little- or big-endian
    as the encapsulation says. Lets a subscriber skip messages without deserializing them.
    """
    fmt = "<iI" if cdr[1] & 1 else ">iI"
    sec, nsec = struct.unpack_from(fmt, cdr, 4)
    return sec * 1_000_000_000 + nsec


def stamp_to_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def ns_to_stamp(t_ns: int, out: Time | None = None) -> Time:
    out = out if out is not None else Time()
    out.sec, out.nanosec = divmod(int(t_ns), 1_000_000_000)
    return out


def set_quaternion(q, roll, pitch, yaw):
    q.w, q.x, q.y, q.z = quaternion_from_euler(roll, pitch, yaw)


def quaternion_euler(q):
    """Euler (roll, pitch, yaw) of a geometry_msgs Quaternion; raises ValueError if not unit."""
    n = math.sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z)
    if not (abs(n - 1.0) < 1e-3):
        raise ValueError(f"quaternion norm {n:.6g} is not 1")
    return euler_from_quaternion(q.w / n, q.x / n, q.y / n, q.z / n)


def odom_to_state(msg):
    """nav_msgs/Odometry -> (pos_w_m, vel_w_m_s, eta_rad, omega_b_rad_s).

    nav_msgs defines the twist in child_frame_id (the body): linear velocity is rotated to world.
    """
    p, tw = msg.pose.pose.position, msg.twist.twist
    eta = quaternion_euler(msg.pose.pose.orientation)
    vb = (tw.linear.x, tw.linear.y, tw.linear.z)
    vel = body_to_world(eta, vb)
    return (p.x, p.y, p.z), vel, eta, (tw.angular.x, tw.angular.y, tw.angular.z)


def reference_from_msg(msg) -> Reference:
    """trajectory_msgs/MultiDOFJointTrajectory (first point) -> Reference."""
    if not msg.points or not msg.points[0].transforms:
        raise ValueError("reference has no point/transform")
    pt = msg.points[0]
    tr = pt.transforms[0]
    _, _, yaw = quaternion_euler(tr.rotation)
    vel = pt.velocities[0] if pt.velocities else None
    acc = pt.accelerations[0] if pt.accelerations else None
    zero = (0.0, 0.0, 0.0)
    return Reference(
        (tr.translation.x, tr.translation.y, tr.translation.z),
        (vel.linear.x, vel.linear.y, vel.linear.z) if vel else zero,
        (acc.linear.x, acc.linear.y, acc.linear.z) if acc else zero,
        yaw,
        vel.angular.z if vel else 0.0,
    )


def set_vector3(v, xyz):
    v.x, v.y, v.z = float(xyz[0]), float(xyz[1]), float(xyz[2])


def all_finite(*values) -> bool:
    return all(math.isfinite(v) for v in values)
