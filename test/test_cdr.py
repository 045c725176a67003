"""The CDR fast path of quad_common.ros.convert against rclpy's own (de)serialization."""

import random

import pytest

rclpy_ser = pytest.importorskip("rclpy.serialization")

from builtin_interfaces.msg import Time  # noqa: E402
from geometry_msgs.msg import (  # noqa: E402
    InertiaStamped,
    QuaternionStamped,
    Transform,
    Twist,
    Vector3Stamped,
    WrenchStamped,
)
from nav_msgs.msg import Odometry  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402
from trajectory_msgs.msg import (  # noqa: E402
    MultiDOFJointTrajectory,
    MultiDOFJointTrajectoryPoint,
)

from quad_common.frames import quaternion_from_euler  # noqa: E402
from quad_common.ros import convert as cv  # noqa: E402

ser, deser = rclpy_ser.serialize_message, rclpy_ser.deserialize_message
FRAMES = ["", "w", "map", "world", "base_link", "quad/base_link_long"]


def _rng():
    return random.Random(1234)


def _f(r):
    return r.choice([0.0, -0.0, 1.0, r.uniform(-1e3, 1e3), r.uniform(-1e-9, 1e-9), 1e300,
                     float("inf"), -float("inf")])


def _stamp(r):
    return r.randrange(0, 2**31) * 1_000_000_000 + r.randrange(0, 1_000_000_000)


def _quat(r):
    return quaternion_from_euler(r.uniform(-3, 3), r.uniform(-1.5, 1.5), r.uniform(-3, 3))


def _t(msg_stamp):
    return msg_stamp.sec * 1_000_000_000 + msg_stamp.nanosec


@pytest.mark.parametrize("frame", FRAMES)
def test_odometry_writer_and_reader_match_rclpy(frame):
    r = _rng()
    for child in FRAMES:
        w = cv.OdometryWriter(frame, child)
        for _ in range(20):
            t = _stamp(r)
            pos, q = (_f(r), _f(r), _f(r)), _quat(r)
            lin, ang = (_f(r), _f(r), _f(r)), (_f(r), _f(r), _f(r))
            data = w.pack(t, pos, q, lin, ang)
            m = deser(data, Odometry)
            assert _t(m.header.stamp) == t
            assert (m.header.frame_id, m.child_frame_id) == (frame, child)
            p, o, tw = m.pose.pose.position, m.pose.pose.orientation, m.twist.twist
            assert (p.x, p.y, p.z) == pos and (o.w, o.x, o.y, o.z) == q
            assert (tw.linear.x, tw.linear.y, tw.linear.z) == lin
            assert (tw.angular.x, tw.angular.y, tw.angular.z) == ang
            assert not any(m.pose.covariance) and not any(m.twist.covariance)
            # and the reader of rclpy's own bytes (covariances non-zero: must be skipped)
            m.pose.covariance[:] = [r.uniform(-1, 1) for _ in range(36)]
            m.twist.covariance[:] = [r.uniform(-1, 1) for _ in range(36)]
            assert cv.read_odometry(ser(m)) == (t, pos, q, lin, ang)
            assert cv.read_odometry(data) == (t, pos, q, lin, ang)
            assert cv.peek_stamp_ns(data) == t


@pytest.mark.parametrize("cls,n,fields", [
    (Vector3Stamped, 3, lambda m: (m.vector.x, m.vector.y, m.vector.z)),
    (QuaternionStamped, 4, lambda m: (m.quaternion.x, m.quaternion.y, m.quaternion.z,
                                      m.quaternion.w)),
    (WrenchStamped, 6, lambda m: (m.wrench.force.x, m.wrench.force.y, m.wrench.force.z,
                                  m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z)),
    (InertiaStamped, 10, lambda m: (m.inertia.m, m.inertia.com.x, m.inertia.com.y,
                                    m.inertia.com.z, m.inertia.ixx, m.inertia.ixy,
                                    m.inertia.ixz, m.inertia.iyy, m.inertia.iyz,
                                    m.inertia.izz)),
])
def test_stamped_writer_matches_rclpy(cls, n, fields):
    r = _rng()
    for frame in FRAMES:
        w = cv.StampedWriter(frame, n)
        for _ in range(20):
            t, vals = _stamp(r), tuple(_f(r) for _ in range(n))
            m = deser(w.pack(t, *vals), cls)
            assert _t(m.header.stamp) == t and m.header.frame_id == frame
            assert fields(m) == vals


def test_stamped_readers_match_rclpy():
    r = _rng()
    for frame in FRAMES:
        for _ in range(20):
            t = _stamp(r)
            v = Vector3Stamped()
            v.header.frame_id, v.header.stamp = frame, cv.ns_to_stamp(t)
            v.vector.x, v.vector.y, v.vector.z = _f(r), _f(r), _f(r)
            assert cv.read_vector3(ser(v)) == (t, (v.vector.x, v.vector.y, v.vector.z))
            q = QuaternionStamped()
            q.header.frame_id, q.header.stamp = frame, cv.ns_to_stamp(t)
            qq = q.quaternion
            qq.w, qq.x, qq.y, qq.z = _quat(r)
            assert cv.read_quaternion(ser(q)) == (t, (qq.w, qq.x, qq.y, qq.z))
            w = WrenchStamped()
            w.header.frame_id, w.header.stamp = frame, cv.ns_to_stamp(t)
            f, tq = w.wrench.force, w.wrench.torque
            f.x, f.y, f.z, tq.x, tq.y, tq.z = (_f(r) for _ in range(6))
            assert cv.read_wrench(ser(w)) == (t, (f.x, f.y, f.z), (tq.x, tq.y, tq.z))


def test_float64_and_clock():
    r = _rng()
    for _ in range(50):
        v, t = _f(r), _stamp(r)
        assert deser(cv.float64_cdr(v), Float64).data == v
        c = deser(cv.clock_cdr(t), Clock)
        assert _t(c.clock) == t
        assert cv.read_clock(ser(Clock(clock=cv.ns_to_stamp(t)))) == t


def _reference_msg(r, frame, joints, n_tr=1, n_vel=1, n_acc=1):
    msg = MultiDOFJointTrajectory()
    msg.header.frame_id = frame
    msg.header.stamp = cv.ns_to_stamp(_stamp(r))
    msg.joint_names = joints
    trs, vels, accs = [], [], []
    for _ in range(n_tr):
        tr = Transform()
        cv.set_vector3(tr.translation, (_f(r), _f(r), _f(r)))
        cv.set_quaternion(tr.rotation, 0.0, 0.0, r.uniform(-3, 3))
        trs.append(tr)
    for seq, n in ((vels, n_vel), (accs, n_acc)):
        for _ in range(n):
            tw = Twist()
            cv.set_vector3(tw.linear, (_f(r), _f(r), _f(r)))
            cv.set_vector3(tw.angular, (_f(r), _f(r), _f(r)))
            seq.append(tw)
    msg.points = [MultiDOFJointTrajectoryPoint(transforms=trs, velocities=vels,
                                               accelerations=accs,
                                               time_from_start=Time(sec=1, nanosec=5))]
    return msg


def test_reference_reader_matches_reference_from_msg():
    r = _rng()
    for frame in FRAMES:
        for joints in ([], ["base_link"], ["a", "bcdefgh", ""]):
            for shape in ((1, 1, 1), (2, 3, 1), (1, 0, 0), (1, 0, 2), (3, 2, 0)):
                msg = _reference_msg(r, frame, joints, *shape)
                t, ref = cv.read_reference(ser(msg))
                assert t == _t(msg.header.stamp)
                assert ref == cv.reference_from_msg(msg)
    empty = MultiDOFJointTrajectory()
    with pytest.raises(ValueError):
        cv.read_reference(ser(empty))
    no_tr = _reference_msg(r, "world", ["base_link"], 0, 1, 1)
    with pytest.raises(ValueError):
        cv.read_reference(ser(no_tr))


def test_reference_writer_matches_rclpy():
    r = _rng()
    w = cv.ReferenceWriter("world", "base_link")
    for _ in range(20):
        t = _stamp(r)
        pos, vel, acc = [(_f(r), _f(r), _f(r)) for _ in range(3)]
        yaw, yaw_rate = r.uniform(-3, 3), _f(r)
        q = quaternion_from_euler(0.0, 0.0, yaw)
        m = deser(w.pack(t, pos, q, vel, yaw_rate, acc), MultiDOFJointTrajectory)
        assert _t(m.header.stamp) == t and m.header.frame_id == "world"
        assert list(m.joint_names) == ["base_link"] and len(m.points) == 1
        pt = m.points[0]
        assert len(pt.transforms) == len(pt.velocities) == len(pt.accelerations) == 1
        tr, v, a = pt.transforms[0], pt.velocities[0], pt.accelerations[0]
        assert (tr.translation.x, tr.translation.y, tr.translation.z) == pos
        assert (tr.rotation.w, tr.rotation.x, tr.rotation.y, tr.rotation.z) == q
        assert (v.linear.x, v.linear.y, v.linear.z) == vel
        assert (v.angular.x, v.angular.y, v.angular.z) == (0.0, 0.0, yaw_rate)
        assert (a.linear.x, a.linear.y, a.linear.z) == acc
        assert (a.angular.x, a.angular.y, a.angular.z) == (0.0, 0.0, 0.0)
        assert (pt.time_from_start.sec, pt.time_from_start.nanosec) == (0, 0)


def test_other_encapsulations_go_through_rclpy(monkeypatch):
    """A buffer that is not plain CDR (e.g. XCDR2 from another middleware) is handed to
    rclpy.serialization; plain CDR never is."""
    seen = []
    real = cv._fallback

    def spy(data, cls):
        seen.append(cls)
        return real(b"\x00\x01" + bytes(data[2:]), cls)  # decode it as the LE CDR it is

    monkeypatch.setattr(cv, "_fallback", spy)
    w = cv.StampedWriter("base_link", 6)
    data = w.pack(123, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    assert cv.read_wrench(data) == (123, (1.0, 2.0, 3.0), (4.0, 5.0, 6.0)) and not seen
    odd = b"\x00\x07" + data[2:]
    assert cv.read_wrench(odd) == (123, (1.0, 2.0, 3.0), (4.0, 5.0, 6.0))
    assert seen == [WrenchStamped]


def test_big_endian_cdr_is_read():
    """CDR_BE (encapsulation 0x0000) is decoded natively, like CDR_LE."""
    import struct

    body = struct.pack(">iII", 7, 9, 6) + b"world\0" + bytes(6) + struct.pack(">3d", 1.5, -2.0,
                                                                                 3.25)
    data = b"\x00\x00\x00\x00" + body
    assert cv.read_vector3(data) == (7_000_000_009, (1.5, -2.0, 3.25))


def test_odometry_state_matches_odom_to_state():
    r = _rng()
    w = cv.OdometryWriter("world", "base_link")
    for _ in range(50):
        q = _quat(r)
        data = w.pack(_stamp(r), (r.uniform(-9, 9),) * 3, q,
                      (r.uniform(-2, 2), r.uniform(-2, 2), r.uniform(-2, 2)),
                      (r.uniform(-2, 2), r.uniform(-2, 2), r.uniform(-2, 2)))
        _, pos, quat, lin, ang = cv.read_odometry(data)
        assert cv.odometry_state(pos, quat, lin, ang) == cv.odom_to_state(deser(data, Odometry))
    with pytest.raises(ValueError):
        cv.odometry_state((0.0,) * 3, (2.0, 0.0, 0.0, 0.0), (0.0,) * 3, (0.0,) * 3)
