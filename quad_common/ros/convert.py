"""Message <-> core conversions. Stamps are integer nanoseconds of the sender's clock."""

from __future__ import annotations

import math
import struct

from builtin_interfaces.msg import Time
from geometry_msgs.msg import QuaternionStamped, Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from trajectory_msgs.msg import MultiDOFJointTrajectory

from quad_common.frames import body_to_world, euler_from_quaternion, quaternion_from_euler
from quad_common.reference import Reference


def peek_stamp_ns(cdr: bytes) -> int:
    """header.stamp (ns) of a serialized message that starts with a std_msgs/Header.

    CDR: a 4-byte encapsulation header, then int32 sec and uint32 nanosec, little- or big-endian
    as the encapsulation says. Lets a subscriber skip messages without deserializing them.
    """
    fmt = "<iI" if cdr[1] & 1 else ">iI"
    sec, nsec = struct.unpack_from(fmt, cdr, 4)
    return sec * 1_000_000_000 + nsec


def stamp_or_none(cdr: bytes) -> int | None:
    """:func:`peek_stamp_ns`, or None for a buffer too short to hold a stamp (a listener or a
    recorder keeps such a message, and must not stop on it)."""
    try:
        return peek_stamp_ns(cdr)
    except (struct.error, IndexError):
        return None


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
    return quaternion_euler_wxyz(q.w, q.x, q.y, q.z)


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


# ------------------------------------------------------------------------------------------------
# CDR fast path for the lockstep control loop.
#
# rclpy's conversion between Python message objects and C structs costs far more than the DDS
# transport on this stack (measured, docs/performance.md): a process-to-process Odometry/Wrench
# round trip takes ~4x longer with message objects than with raw subscriptions. The nodes therefore
# subscribe raw and publish bytes, with the codecs below: plain CDR (XCDR1, the encoding the ROS 2
# typesupport writes: a 4-byte encapsulation header, then the fields in declaration order, each
# aligned to its size relative to the end of that header). Writers pack a whole message in one
# ``struct`` call with its constant strings and zero covariances precompiled; readers unpack the
# numeric blocks after skipping the header's string(s). Values are the same doubles either way,
# bit for bit. Any other encapsulation (XCDR2, from another middleware) goes through
# ``rclpy.serialization`` instead, so the readers accept whatever a publisher may send.

_ENCAPSULATION = {b"\x00\x01": "<", b"\x00\x00": ">"}  # CDR_LE, CDR_BE (XCDR1)
_ENC_LE = b"\x00\x01\x00\x00"


class _Layout:
    """Builds a little-endian XCDR1 ``struct`` format field by field (offsets tracked)."""

    def __init__(self):
        self.parts = ["<4s"]
        self.pos = 0  # relative to the end of the encapsulation header
        self.consts = []

    def _align(self, n):
        pad = -self.pos % n
        if pad:
            self.parts.append(f"{pad}x")
            self.pos += pad

    def time(self):
        self._align(4)
        self.parts.append("iI")
        self.pos += 8

    def string(self, text: str):
        """A constant string (its uint32 length, the bytes and the NUL) as one ``s`` field."""
        b = text.encode() + b"\0"
        self._align(4)
        self.parts.append(f"{4 + len(b)}s")
        self.pos += 4 + len(b)
        return struct.pack("<I", len(b)) + b

    def uint32(self):
        self._align(4)
        self.parts.append("I")
        self.pos += 4

    def doubles(self, n):
        self._align(8)
        self.parts.append(f"{n}d")
        self.pos += 8 * n

    def zero_doubles(self, n):
        self._align(8)
        self.parts.append(f"{8 * n}x")
        self.pos += 8 * n

    def compile(self) -> struct.Struct:
        return struct.Struct("".join(self.parts))


def _split_ns(t_ns):
    return divmod(int(t_ns), 1_000_000_000)


class StampedWriter:
    """Serialized ``<Header> + n doubles`` messages with a constant ``frame_id``.

    Covers geometry_msgs Vector3Stamped (3), QuaternionStamped (4: x, y, z, w), WrenchStamped
    (6: force, torque) and InertiaStamped (10: m, com, ixx, ixy, ixz, iyy, iyz, izz).
    """

    def __init__(self, frame_id: str, n_doubles: int):
        lay = _Layout()
        lay.time()
        self._frame = lay.string(frame_id)
        lay.doubles(n_doubles)
        self._s = lay.compile()
        self.n = n_doubles

    def pack(self, t_ns: int, *values) -> bytes:
        sec, nsec = _split_ns(t_ns)
        return self._s.pack(_ENC_LE, sec, nsec, self._frame, *values)


class OdometryWriter:
    """Serialized nav_msgs/Odometry with constant frames and zero covariances."""

    def __init__(self, frame_id: str, child_frame_id: str):
        lay = _Layout()
        lay.time()
        self._frame = lay.string(frame_id)
        self._child = lay.string(child_frame_id)
        lay.doubles(7)  # pose.pose: position x y z, orientation x y z w
        lay.zero_doubles(36)  # pose.covariance
        lay.doubles(6)  # twist.twist: linear, angular
        lay.zero_doubles(36)  # twist.covariance
        self._s = lay.compile()

    def pack(self, t_ns, position, quat_wxyz, linear, angular) -> bytes:
        sec, nsec = _split_ns(t_ns)
        w, x, y, z = quat_wxyz
        return self._s.pack(_ENC_LE, sec, nsec, self._frame, self._child, *position, x, y, z, w,
                            *linear, *angular)


_F64 = struct.Struct("<4sd")
_CLOCK = struct.Struct("<4siI")


def float64_cdr(value: float) -> bytes:
    """Serialized std_msgs/Float64."""
    return _F64.pack(_ENC_LE, value)


def clock_cdr(t_ns: int) -> bytes:
    """Serialized rosgraph_msgs/Clock."""
    return _CLOCK.pack(_ENC_LE, *_split_ns(t_ns))


class ReferenceWriter:
    """Serialized trajectory_msgs/MultiDOFJointTrajectory of one joint and one point (one
    transform, one velocity, one acceleration, time_from_start 0): the ``reference`` topic."""

    def __init__(self, frame_id: str, joint_name: str):
        lay = _Layout()
        lay.time()
        self._frame = lay.string(frame_id)
        lay.uint32()  # joint_names: 1
        self._joint = lay.string(joint_name)
        lay.uint32()  # points: 1
        lay.uint32()  # transforms: 1
        lay.doubles(7)  # translation, rotation (x y z w)
        lay.uint32()  # velocities: 1
        lay.doubles(6)
        lay.uint32()  # accelerations: 1
        lay.doubles(6)
        lay.time()  # time_from_start
        self._s = lay.compile()

    def pack(self, t_ns, pos, quat_wxyz, vel, yaw_rate, acc) -> bytes:
        sec, nsec = _split_ns(t_ns)
        w, x, y, z = quat_wxyz
        return self._s.pack(_ENC_LE, sec, nsec, self._frame, 1, self._joint, 1, 1, *pos,
                            x, y, z, w, 1, *vel, 0.0, 0.0, yaw_rate, 1, *acc, 0.0, 0.0, 0.0, 0, 0)


# ---- readers
_STRUCTS = {e: {k: struct.Struct(e + k) for k in ("iII", "I", "iI", "3d", "4d", "6d", "7d")}
            for e in ("<", ">")}


def _align(off: int, n: int) -> int:
    """``off`` (from the start of the buffer) rounded up to ``n`` relative to the CDR body."""
    return off + (-(off - 4) % n)


def _header(data):
    """(struct table, t_ns, offset after header.frame_id), or None if not plain CDR."""
    e = _ENCAPSULATION.get(bytes(data[0:2]))
    if e is None:
        return None
    s = _STRUCTS[e]
    sec, nsec, n = s["iII"].unpack_from(data, 4)
    return s, sec * 1_000_000_000 + nsec, 16 + n


def _fallback(data, cls):
    return deserialize_message(bytes(data), cls)


def _stamped(data, key, cls, get):
    h = _header(data)
    if h is None:
        m = _fallback(data, cls)
        return stamp_to_ns(m.header.stamp), get(m)
    s, t_ns, off = h
    return t_ns, s[key].unpack_from(data, _align(off, 8))


def read_odometry(data):
    """Serialized nav_msgs/Odometry -> (t_ns, position, quaternion (w, x, y, z), twist linear,
    twist angular) as tuples of floats."""
    h = _header(data)
    if h is None:
        m = _fallback(data, Odometry)
        p, o, tw = m.pose.pose.position, m.pose.pose.orientation, m.twist.twist
        return (stamp_to_ns(m.header.stamp), (p.x, p.y, p.z), (o.w, o.x, o.y, o.z),
                (tw.linear.x, tw.linear.y, tw.linear.z),
                (tw.angular.x, tw.angular.y, tw.angular.z))
    s, t_ns, off = h
    off = _align(off, 4)
    (n,) = s["I"].unpack_from(data, off)
    off = _align(off + 4 + n, 8)
    px, py, pz, qx, qy, qz, qw = s["7d"].unpack_from(data, off)
    tw = s["6d"].unpack_from(data, off + 8 * 43)
    return t_ns, (px, py, pz), (qw, qx, qy, qz), tw[0:3], tw[3:6]


def read_wrench(data):
    """Serialized geometry_msgs/WrenchStamped -> (t_ns, force, torque)."""
    t_ns, v = _stamped(data, "6d", WrenchStamped, lambda m: (
        m.wrench.force.x, m.wrench.force.y, m.wrench.force.z,
        m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z))
    return t_ns, v[0:3], v[3:6]


def read_vector3(data):
    """Serialized geometry_msgs/Vector3Stamped -> (t_ns, (x, y, z))."""
    return _stamped(data, "3d", Vector3Stamped, lambda m: (m.vector.x, m.vector.y, m.vector.z))


def read_quaternion(data):
    """Serialized geometry_msgs/QuaternionStamped -> (t_ns, (w, x, y, z))."""
    t_ns, (x, y, z, w) = _stamped(data, "4d", QuaternionStamped, lambda m: (
        m.quaternion.x, m.quaternion.y, m.quaternion.z, m.quaternion.w))
    return t_ns, (w, x, y, z)


def read_clock(data) -> int:
    """Serialized rosgraph_msgs/Clock -> t_ns."""
    e = _ENCAPSULATION.get(bytes(data[0:2]))
    if e is None:
        return stamp_to_ns(_fallback(data, Clock).clock)
    sec, nsec = _STRUCTS[e]["iI"].unpack_from(data, 4)
    return sec * 1_000_000_000 + nsec


def read_reference(data):
    """Serialized trajectory_msgs/MultiDOFJointTrajectory -> (t_ns, Reference) from its first
    point, as :func:`reference_from_msg`; raises ValueError if it has no point/transform."""
    h = _header(data)
    if h is None:
        m = _fallback(data, MultiDOFJointTrajectory)
        return stamp_to_ns(m.header.stamp), reference_from_msg(m)
    s, t_ns, off = h
    u32 = s["I"]
    off = _align(off, 4)
    (n_joints,) = u32.unpack_from(data, off)
    off += 4
    for _ in range(n_joints):
        off = _align(off, 4)
        (n,) = u32.unpack_from(data, off)
        off += 4 + n
    off = _align(off, 4)
    (n_points,) = u32.unpack_from(data, off)
    off += 4
    if n_points == 0:
        raise ValueError("reference has no point/transform")
    blocks = []
    for key in ("7d", "6d", "6d"):  # transforms, velocities, accelerations of the first point
        off = _align(off, 4)
        (n,) = u32.unpack_from(data, off)
        off += 4
        if n:
            off = _align(off, 8)
            blocks.append(s[key].unpack_from(data, off))
            off += 8 * int(key[0]) * n
        else:
            blocks.append(None)
    tr, vel, acc = blocks
    if tr is None:
        raise ValueError("reference has no point/transform")
    x, y, z, w = tr[3:7]
    _, _, yaw = quaternion_euler_wxyz(w, x, y, z)
    zero = (0.0, 0.0, 0.0)
    return t_ns, Reference(tr[0:3], vel[0:3] if vel else zero, acc[0:3] if acc else zero, yaw,
                           vel[5] if vel else 0.0)


def quaternion_euler_wxyz(w, x, y, z):
    """:func:`quaternion_euler` of a (w, x, y, z) quaternion given as floats."""
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not (abs(n - 1.0) < 1e-3):
        raise ValueError(f"quaternion norm {n:.6g} is not 1")
    return euler_from_quaternion(w / n, x / n, y / n, z / n)


def odometry_state(position, quat_wxyz, linear, angular):
    """:func:`odom_to_state` of the fields of :func:`read_odometry`."""
    eta = quaternion_euler_wxyz(*quat_wxyz)
    return tuple(position), body_to_world(eta, linear), eta, tuple(angular)


def read_frame_ids(data, cls, child=False):
    """``header.frame_id`` of a serialized stamped message (and Odometry's ``child_frame_id``
    with ``child=True``: then a pair) without deserializing the rest; XCDR2 falls back to
    ``rclpy.serialization``."""
    h = _header(data)
    if h is None:
        m = _fallback(data, cls)
        return (m.header.frame_id, m.child_frame_id) if child else m.header.frame_id
    s, _, off = h
    (n,) = s["I"].unpack_from(data, 12)
    frame = bytes(data[16:16 + max(n - 1, 0)]).decode("utf-8", "replace")
    if not child:
        return frame
    off = _align(off, 4)
    (n2,) = s["I"].unpack_from(data, off)
    return frame, bytes(data[off + 4:off + 4 + max(n2 - 1, 0)]).decode("utf-8", "replace")


def read_float64(data) -> float:
    """Serialized std_msgs/Float64 -> its value."""
    e = _ENCAPSULATION.get(bytes(data[0:2]))
    if e is None:
        from std_msgs.msg import Float64

        return float(_fallback(data, Float64).data)
    return struct.unpack_from(e + "d", data, 4)[0]
