"""/tf, /tf_static, paths and the vehicle marker for RViz and Foxglove.

Frames (REP 103 / REP 105): one fixed frame ``world`` (ENU) shared by every vehicle, and per
vehicle ``<ns>/base_link`` (FLU) plus the static rotor frames ``<ns>/rotor_1`` .. ``<ns>/rotor_4``
(plus layout, docs/interfaces.md: 1 front +x, 2 right -y, 3 back -x, 4 left +y), all prefixed
with the vehicle's namespace so that a second vehicle does not collide (``/quad`` ->
``quad/base_link``; no namespace -> ``base_link``). The contract topics keep their unprefixed
``base_link`` (docs/interfaces.md); only tf names carry the prefix.

The builders take plain numbers (stamps in integer ns, positions (x, y, z), quaternions
(w, x, y, z) as in :mod:`quad_common.frames`) and return messages of the common interfaces
(geometry_msgs, nav_msgs, visualization_msgs: always installed with the ROS wheels). Only
:func:`tf_message` and :class:`TfPublisher` need ``tf2_msgs``, which is no wheel but built by
``make venv`` (interfaces/tf2_msgs): :func:`tf_available` says whether it is there and why not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from quad_common.frames import body_to_world, euler_from_quaternion

WORLD = "world"  #: the fixed frame (ENU), global: every vehicle flies in the same world
BASE_LINK = "base_link"  #: body frame (FLU), per vehicle
TF_TYPE = "tf2_msgs/msg/TFMessage"
#: geometry2's tf2_msgs (Jazzy) TFMessage: the hash a real Jazzy install gives the type
TF_TYPE_HASH = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"

#: rotor axis directions in the body frame, rotors 1..4 (plus layout)
ROTOR_DIRECTIONS = ((1.0, 0.0), (0.0, -1.0), (-1.0, 0.0), (0.0, 1.0))
#: marker proportions, relative to the arm length l (centre to rotor axis): rotor disc radius
#: 0.5 l (discs of neighbours 1.41 l apart do not touch), body a box of 0.5 l x 0.5 l x 0.2 l
ROTOR_RADIUS_PER_ARM = 0.5
ROTOR_THICKNESS_PER_ARM = 0.04
BODY_SIZE_PER_ARM = (0.5, 0.5, 0.2)
ARM_WIDTH_PER_ARM = 0.08


def frame(namespace: str, name: str = BASE_LINK) -> str:
    """tf frame ``name`` of the vehicle in ``namespace``: ``/quad`` -> ``quad/base_link``.

    ``world`` (the fixed frame) is never prefixed; an empty namespace leaves ``name`` as is."""
    if name == WORLD:
        return WORLD
    ns = namespace.strip("/")
    return f"{ns}/{name}" if ns else name


def rotor_frame(namespace: str, index: int) -> str:
    """Frame of rotor ``index`` (1..4)."""
    if index not in (1, 2, 3, 4):
        raise ValueError(f"rotor index {index!r}: expected 1..4")
    return frame(namespace, f"rotor_{index}")


# ---- tf2_msgs: built here, may be missing -------------------------------------------------

_TF_STATE: tuple[bool, str] | None = None


def tf_available() -> tuple[bool, str]:
    """``(True, '')`` if ``tf2_msgs`` imports (with rclpy's type support), else ``(False,
    reason)``: one line saying why ``/tf`` is off and how to get it. Cached."""
    global _TF_STATE
    if _TF_STATE is None:
        try:
            from rclpy.type_support import check_for_type_support
            from tf2_msgs.msg import TFMessage

            check_for_type_support(TFMessage)
            _TF_STATE = (True, "")
        except Exception as exc:  # ImportError, or a broken build (missing .so, type support)
            _TF_STATE = (False, (
                f"/tf is off: tf2_msgs is not installed ({type(exc).__name__}: {exc}); it is "
                "no wheel but built from interfaces/tf2_msgs, which needs cmake and a C++ "
                "compiler: `.venv/bin/pip install ./interfaces/tf2_msgs` (make venv does it)"))
    return _TF_STATE


_WARNED = False


def warn_tf_off(log=None) -> bool:
    """Say once per process (``log(text)``, default stderr) that /tf is off and why. Returns
    whether tf is available."""
    global _WARNED
    ok, reason = tf_available()
    if not ok and not _WARNED:
        _WARNED = True
        if log is None:
            import sys
            print(reason, file=sys.stderr)
        else:
            log(reason)
    return ok


# ---- TFMessage as CDR without tf2_msgs ------------------------------------------------------

#: tf2_msgs/msg/TFMessage.msg (geometry2, Jazzy): the root text of its ros2msg schema (the rest
#: is geometry_msgs/TransformStamped's: quad_sitl.foxglove_view.tf_schema_text)
TF_MSG_TEXT = "geometry_msgs/TransformStamped[] transforms\n"


def tf_cdr(transforms) -> bytes:
    """A tf2_msgs/TFMessage serialized as ROS 2 CDR (little endian), from plain tuples
    ``(t_ns, parent, child, pos, quat_wxyz)``: what rclpy's serialize_message gives for the
    same message, without needing the built tf2_msgs (the Foxglove view's /tf)."""
    import struct
    out = bytearray(b"\x00\x01\x00\x00")  # CDR_LE encapsulation; alignment from after it

    def align(n):
        pad = (-(len(out) - 4)) % n
        out.extend(b"\x00" * pad)

    def string(text):
        data = text.encode("utf-8") + b"\x00"
        align(4)
        out.extend(struct.pack("<I", len(data)))
        out.extend(data)

    transforms = list(transforms)
    out.extend(struct.pack("<I", len(transforms)))
    for t_ns, parent, child, pos, quat in transforms:
        sec, nsec = divmod(int(t_ns), 1_000_000_000)
        align(4)
        out.extend(struct.pack("<iI", sec, nsec))
        string(parent)
        string(child)
        align(8)
        w, x, y, z = quat
        out.extend(struct.pack("<7d", *(float(v) for v in pos), float(x), float(y), float(z),
                               float(w)))
    return bytes(out)


# ---- builders -------------------------------------------------------------------------------

def _stamp(t_ns: int):
    from builtin_interfaces.msg import Time
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nsec)


def _set_quat(q, quat):
    q.w, q.x, q.y, q.z = (float(v) for v in quat)


def transform(t_ns: int, parent: str, child: str, pos=(0.0, 0.0, 0.0),
              quat=(1.0, 0.0, 0.0, 0.0)):
    """geometry_msgs/TransformStamped ``parent -> child`` (child's pose in parent)."""
    from geometry_msgs.msg import TransformStamped
    m = TransformStamped()
    m.header.stamp = _stamp(t_ns)
    m.header.frame_id = parent
    m.child_frame_id = child
    tr = m.transform.translation
    tr.x, tr.y, tr.z = (float(v) for v in pos)
    _set_quat(m.transform.rotation, quat)
    return m


def base_link_transform(t_ns: int, pos, quat, namespace: str = "/quad"):
    """``world -> <ns>/base_link`` at ``t_ns``: the vehicle's position (m, world ENU) and
    attitude (w, x, y, z), base_link -> world."""
    return transform(t_ns, WORLD, frame(namespace), pos, quat)


def rotor_offsets(arm_length_m: float):
    """Rotor axis positions (x, y, 0) in the body frame, rotors 1..4."""
    return tuple((dx * arm_length_m, dy * arm_length_m, 0.0) for dx, dy in ROTOR_DIRECTIONS)


def static_transforms(namespace: str = "/quad", arm_length_m: float = 0.225, t_ns: int = 0):
    """The static frames of ``/tf_static``: ``<ns>/base_link -> <ns>/rotor_1..4``."""
    return [transform(t_ns, frame(namespace), rotor_frame(namespace, i + 1), off)
            for i, off in enumerate(rotor_offsets(arm_length_m))]


def tf_message(transforms):
    """tf2_msgs/TFMessage of ``transforms`` (needs the built tf2_msgs: :func:`tf_available`)."""
    from tf2_msgs.msg import TFMessage
    return TFMessage(transforms=list(transforms))


def pose_stamped(t_ns: int, pos, quat=(1.0, 0.0, 0.0, 0.0), frame_id: str = WORLD):
    from geometry_msgs.msg import PoseStamped
    m = PoseStamped()
    m.header.stamp = _stamp(t_ns)
    m.header.frame_id = frame_id
    p = m.pose.position
    p.x, p.y, p.z = (float(v) for v in pos)
    _set_quat(m.pose.orientation, quat)
    return m


def path(t_ns: int, poses, frame_id: str = WORLD):
    """nav_msgs/Path stamped ``t_ns`` of ``poses``: ``(t_ns, pos)`` or ``(t_ns, pos, quat)``
    tuples (the flown path from odometry, the reference path from the trajectory)."""
    from nav_msgs.msg import Path as PathMsg
    m = PathMsg()
    m.header.stamp = _stamp(t_ns)
    m.header.frame_id = frame_id
    m.poses = [pose_stamped(p[0], p[1], p[2] if len(p) > 2 else (1.0, 0.0, 0.0, 0.0), frame_id)
               for p in poses]
    return m


def reference_pose(ref):
    """``(pos, quat)`` of a :class:`quad_common.reference.Reference` (position, heading
    ``yaw_rad`` as a quaternion): a pose of the reference path."""
    from quad_common.frames import quaternion_from_euler
    return tuple(ref.pos_m), quaternion_from_euler(0.0, 0.0, ref.yaw_rad)


class PathTrail:
    """A path that grows as the vehicle flies: keeps a pose when it is at least ``min_dist_m``
    from the last kept one or ``min_dt_s`` after it, and the last ``max_poses`` (a Path of
    every 500 Hz odometry would be megabytes by the end of a flight)."""

    def __init__(self, max_poses: int = 5000, min_dist_m: float = 0.02, min_dt_s: float = 0.5):
        self.max_poses, self.min_dist, self.min_dt_ns = max_poses, min_dist_m, int(min_dt_s * 1e9)
        self.poses: list[tuple] = []

    def add(self, t_ns: int, pos, quat=(1.0, 0.0, 0.0, 0.0)) -> bool:
        """Offer a pose; returns whether it was kept."""
        if self.poses:
            t0, p0 = self.poses[-1][0], self.poses[-1][1]
            if (t_ns - t0 < self.min_dt_ns
                    and math.dist(p0, pos) < self.min_dist):
                return False
        self.poses.append((int(t_ns), tuple(float(v) for v in pos), tuple(quat)))
        if len(self.poses) > self.max_poses:
            del self.poses[: len(self.poses) - self.max_poses]
        return True

    def message(self, t_ns: int, frame_id: str = WORLD):
        return path(t_ns, self.poses, frame_id)


@dataclass(frozen=True)
class VehicleGeometry:
    """What the marker is scaled from (config/vehicle.yaml)."""

    arm_length_m: float = 0.225

    @classmethod
    def from_yaml(cls, path: str | Path | None = None) -> VehicleGeometry:
        """From the ``vehicle:`` section of ``path`` (default config/vehicle.yaml)."""
        import yaml

        from quad_common import scenario_file
        path = Path(path) if path else scenario_file.config_dir() / "vehicle.yaml"
        data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
        vehicle = data.get("vehicle", data) or {}
        arm = float(vehicle.get("arm_length_m", cls.arm_length_m))
        if not (arm > 0 and math.isfinite(arm)):
            raise ValueError(f"{path}: vehicle.arm_length_m {arm!r} is not a positive length")
        return cls(arm_length_m=arm)

    @property
    def rotor_radius_m(self) -> float:
        return ROTOR_RADIUS_PER_ARM * self.arm_length_m

    @property
    def body_size_m(self) -> tuple[float, float, float]:
        return tuple(k * self.arm_length_m for k in BODY_SIZE_PER_ARM)


#: marker namespaces (Marker.ns) of the vehicle marker: one body, two arms, four rotors
MARKER_BODY, MARKER_ARMS, MARKER_ROTORS = "body", "arms", "rotors"


def vehicle_markers(t_ns: int = 0, namespace: str = "/quad",
                    geometry: VehicleGeometry | None = None):
    """visualization_msgs/MarkerArray of the vehicle in its ``<ns>/base_link`` (so it follows
    /tf): a body box, two crossed arms and four rotor discs (cylinders) at the rotor axes,
    scaled from ``geometry`` (default config/vehicle.yaml's arm length). Marker.ns is
    ``<ns>/body``, ``<ns>/arms``, ``<ns>/rotors``; rotor ids 1..4 are the rotor numbers."""
    from visualization_msgs.msg import Marker, MarkerArray
    g = geometry or VehicleGeometry.from_yaml()
    base = frame(namespace)
    ns = namespace.strip("/")
    l = g.arm_length_m

    def marker(kind, mid, mns, pos, scale, rgba, quat=(1.0, 0.0, 0.0, 0.0)):
        m = Marker()
        m.header.stamp = _stamp(t_ns)
        m.header.frame_id = base
        m.ns = f"{ns}/{mns}" if ns else mns
        m.id = mid
        m.type = kind
        m.action = Marker.ADD
        m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in pos)
        _set_quat(m.pose.orientation, quat)
        m.scale.x, m.scale.y, m.scale.z = (float(v) for v in scale)
        m.color.r, m.color.g, m.color.b, m.color.a = rgba
        m.frame_locked = True  # re-transformed every frame as base_link moves
        return m

    s = math.sqrt(0.5)
    markers = [marker(Marker.CUBE, 0, MARKER_BODY, (0, 0, 0), g.body_size_m,
                      (0.2, 0.2, 0.25, 1.0))]
    arm_w = ARM_WIDTH_PER_ARM * l
    # arm 1-3 along x, arm 2-4 along y (a box of length 2 l rotated 90 deg about z)
    markers.append(marker(Marker.CUBE, 0, MARKER_ARMS, (0, 0, 0), (2 * l, arm_w, arm_w),
                          (0.35, 0.35, 0.35, 1.0)))
    markers.append(marker(Marker.CUBE, 1, MARKER_ARMS, (0, 0, 0), (2 * l, arm_w, arm_w),
                          (0.35, 0.35, 0.35, 1.0), (s, 0.0, 0.0, s)))
    d, h = 2 * g.rotor_radius_m, ROTOR_THICKNESS_PER_ARM * l
    for i, (x, y, _) in enumerate(rotor_offsets(l)):
        # rotor 1 (front) red, the rest blue: the heading at a glance
        rgba = (0.9, 0.2, 0.2, 0.6) if i == 0 else (0.2, 0.4, 0.9, 0.6)
        markers.append(marker(Marker.CYLINDER, i + 1, MARKER_ROTORS, (x, y, arm_w), (d, d, h),
                              rgba))
    return MarkerArray(markers=markers)


def body_point_in_world(pos, quat, point):
    """Where a body-frame ``point`` of the vehicle at (pos, quat) is in world (tests)."""
    eta = euler_from_quaternion(*quat)
    w = body_to_world(eta, point)
    return tuple(p + v for p, v in zip(pos, w))


# ---- the publishers the nodes call ----------------------------------------------------------

class PathPublisher:
    """A :class:`PathTrail` published as nav_msgs/Path on ``topic`` at most every ``period_s``
    of the stamps it is given (the flown path: ``<ns>/path``; the reference: ``<ns>/
    reference_path``, from whoever holds the reference)."""

    def __init__(self, node, topic: str, period_s: float = 0.5, trail: PathTrail | None = None):
        from nav_msgs.msg import Path as PathMsg

        from quad_common.ros import interface as itf
        self.node, self.trail = node, trail or PathTrail()
        self._period_ns, self._next_ns = int(period_s * 1e9), None
        self._pub = node.create_publisher(PathMsg, topic, itf.TELEMETRY_QOS)

    def add(self, t_ns: int, pos, quat=(1.0, 0.0, 0.0, 0.0)) -> None:
        self.trail.add(t_ns, pos, quat)
        if self._next_ns is None or t_ns >= self._next_ns:
            self._next_ns = int(t_ns) + self._period_ns
            self._pub.publish(self.trail.message(t_ns))

    def heard(self) -> bool:
        return self._pub.get_subscription_count() > 0

    def destroy(self) -> None:
        self.node.destroy_publisher(self._pub)


class TfPublisher:
    """Publishes the vehicle's frames for RViz / Foxglove from its node:

    * ``/tf``: ``world -> <ns>/base_link`` at every :meth:`publish` (one TFMessage each);
    * ``/tf_static``: ``<ns>/base_link -> <ns>/rotor_1..4``, once, transient local (a late
      subscriber still gets it);
    * ``<ns>/path``: the flown path (nav_msgs/Path, every ``path_period_s`` of sim time);
    * ``<ns>/vehicle_marker``: the vehicle (visualization_msgs/MarkerArray in
      ``<ns>/base_link``), once, transient local.

    Without the built tf2_msgs /tf and /tf_static are off (:attr:`enabled` False; said once
    through the node's logger, with the reason); path and marker are published all the same.
    """

    def __init__(self, node, namespace: str = "/quad", geometry: VehicleGeometry | None = None,
                 path_period_s: float = 0.5):
        from visualization_msgs.msg import MarkerArray

        from quad_common.ros import interface as itf
        self.node, self.namespace = node, namespace
        self.geometry = geometry or VehicleGeometry.from_yaml()
        self.enabled = warn_tf_off(lambda text: node.get_logger().warning(text))
        self._tf = self._tf_static = self._msg = None
        if self.enabled:
            from tf2_msgs.msg import TFMessage
            self._tf = node.create_publisher(TFMessage, itf.TF, itf.TF_QOS)
            self._tf_static = node.create_publisher(TFMessage, itf.TF_STATIC, itf.TF_STATIC_QOS)
            self._tf_static.publish(tf_message(static_transforms(
                namespace, self.geometry.arm_length_m)))
        self.path = PathPublisher(node, itf.resolve(namespace, itf.PATH), path_period_s)
        self._marker = node.create_publisher(
            MarkerArray, itf.resolve(namespace, itf.VEHICLE_MARKER), itf.MARKER_QOS)
        self._marker.publish(vehicle_markers(0, namespace, self.geometry))

    def publish(self, t_ns: int, pos, quat) -> None:
        """The vehicle at ``t_ns`` (ns): position (m, world ENU), attitude (w, x, y, z)."""
        if self._tf is not None:
            if self._msg is None:
                self._msg = tf_message([base_link_transform(t_ns, pos, quat, self.namespace)])
            else:  # reuse the message: this runs at the odometry rate
                tr = self._msg.transforms[0]
                tr.header.stamp.sec, tr.header.stamp.nanosec = divmod(int(t_ns), 1_000_000_000)
                v = tr.transform.translation
                v.x, v.y, v.z = (float(c) for c in pos)
                _set_quat(tr.transform.rotation, quat)
            self._tf.publish(self._msg)
        self.path.add(t_ns, pos, quat)

    def heard(self) -> bool:
        """Whether anyone listens to /tf or the path (else :meth:`publish` can be skipped: it
        runs on the vehicle's tick)."""
        return ((self._tf is not None and self._tf.get_subscription_count() > 0)
                or self.path.heard())

    def destroy(self) -> None:
        for pub in (self._tf, self._tf_static, self._marker):
            if pub is not None:
                self.node.destroy_publisher(pub)
        self.path.destroy()
