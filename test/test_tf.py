"""quad_common.ros.tf: the built tf2_msgs (hash as Jazzy's), the frame, path and marker builders,
and TfPublisher in a private ROS domain."""

import math
import os
import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor

from quad_common.frames import quaternion_from_euler
from quad_common.ros import interface as itf
from quad_common.ros import tf
from quad_sitl.bag.msgdefs import get_message_definition, get_type_hash
from quad_sitl.testing import private_domain_id


def require_tf2_msgs():
    """Skip without the built tf2_msgs, except on CI (CI=true), where its build is part of the
    setup (make venv) and a missing one is a failure."""
    ok, reason = tf.tf_available()
    if not ok:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"CI: the tf2_msgs build is missing: {reason}")
        pytest.skip(reason)


# ---- the built type ------------------------------------------------------------------------

def test_built_tf2_msgs_has_the_jazzy_type_hash():
    require_tf2_msgs()
    assert tf.TF_TYPE_HASH.startswith("RIHS01_e369d0f0")
    # what the package installs (share/tf2_msgs/msg/TFMessage.json), as bags record it
    assert get_type_hash(tf.TF_TYPE) == tf.TF_TYPE_HASH
    d = get_message_definition(tf.TF_TYPE)
    assert d.text.startswith("geometry_msgs/TransformStamped[] transforms\n")
    assert d.dependencies[0] == "geometry_msgs/msg/TransformStamped"
    # and what rclpy's type support (the compiled C code) announces on the graph: below


def test_tf_message_round_trips_through_cdr():
    require_tf2_msgs()
    from rclpy.serialization import deserialize_message, serialize_message
    from tf2_msgs.msg import TFMessage
    m = tf.tf_message([tf.base_link_transform(1_500_000_000, (1, 2, 3), (1, 0, 0, 0))])
    back = deserialize_message(serialize_message(m), TFMessage)
    assert back.transforms[0].child_frame_id == "quad/base_link"
    assert back.transforms[0].header.stamp.sec == 1
    assert back.transforms[0].header.stamp.nanosec == 500_000_000
    assert back.transforms[0].transform.translation.z == 3.0


def test_tf_available_says_why_not(monkeypatch):
    import builtins
    real_import = builtins.__import__

    def no_tf2(name, *a, **k):
        if name.startswith("tf2_msgs"):
            raise ImportError("No module named 'tf2_msgs'")
        return real_import(name, *a, **k)

    monkeypatch.setattr(tf, "_TF_STATE", None)
    monkeypatch.setattr(tf, "_WARNED", False)
    monkeypatch.setattr(builtins, "__import__", no_tf2)
    ok, reason = tf.tf_available()
    assert not ok and reason.startswith("/tf is off: tf2_msgs is not installed")
    assert "interfaces/tf2_msgs" in reason and "\n" not in reason
    said = []
    assert tf.warn_tf_off(said.append) is False
    assert tf.warn_tf_off(said.append) is False
    assert said == [reason]  # once
    monkeypatch.setattr(builtins, "__import__", real_import)
    monkeypatch.setattr(tf, "_TF_STATE", None)


# ---- builders --------------------------------------------------------------------------------

def test_frames_are_prefixed_per_namespace():
    assert tf.frame("/quad") == "quad/base_link"
    assert tf.frame("quad2/") == "quad2/base_link"
    assert tf.frame("/fleet/quad3", "rotor_1") == "fleet/quad3/rotor_1"
    assert tf.frame("") == "base_link" and tf.frame("/") == "base_link"
    assert tf.frame("/quad", tf.WORLD) == "world"
    assert tf.rotor_frame("/quad", 4) == "quad/rotor_4"
    with pytest.raises(ValueError):
        tf.rotor_frame("/quad", 0)


def test_base_link_transform():
    q = quaternion_from_euler(0.1, -0.2, 0.3)
    m = tf.base_link_transform(12_345_678_901, (1.0, -2.0, 3.5), q, "/quad2")
    assert m.header.frame_id == "world" and m.child_frame_id == "quad2/base_link"
    assert (m.header.stamp.sec, m.header.stamp.nanosec) == (12, 345_678_901)
    t, r = m.transform.translation, m.transform.rotation
    assert (t.x, t.y, t.z) == (1.0, -2.0, 3.5)
    assert (r.w, r.x, r.y, r.z) == pytest.approx(q)


def test_two_vehicles_do_not_collide():
    a = tf.base_link_transform(0, (0, 0, 0), (1, 0, 0, 0), "/quad")
    b = tf.base_link_transform(0, (0, 0, 0), (1, 0, 0, 0), "/quad2")
    assert a.header.frame_id == b.header.frame_id == "world"  # one shared world
    assert a.child_frame_id != b.child_frame_id
    sa = {m.child_frame_id for m in tf.static_transforms("/quad")}
    sb = {m.child_frame_id for m in tf.static_transforms("/quad2")}
    assert not sa & sb


def test_static_frames_are_the_rotor_axes_in_the_plus_layout():
    ms = tf.static_transforms("/quad", arm_length_m=0.225)
    assert [m.child_frame_id for m in ms] == [f"quad/rotor_{i}" for i in (1, 2, 3, 4)]
    assert {m.header.frame_id for m in ms} == {"quad/base_link"}
    xyz = [(m.transform.translation.x, m.transform.translation.y, m.transform.translation.z)
           for m in ms]
    # docs/interfaces.md: 1 front (+x), 2 right (-y), 3 back (-x), 4 left (+y)
    assert xyz == [(0.225, 0, 0), (0, -0.225, 0), (-0.225, 0, 0), (0, 0.225, 0)]
    for m in ms:
        r = m.transform.rotation
        assert (r.w, r.x, r.y, r.z) == (1.0, 0.0, 0.0, 0.0)


def test_path_and_trail():
    p = tf.path(2_000_000_000, [(0, (0, 0, 1)), (1_000_000_000, (1, 0, 1), (0, 0, 0, 1))])
    assert p.header.frame_id == "world" and p.header.stamp.sec == 2
    assert [ps.pose.position.x for ps in p.poses] == [0.0, 1.0]
    assert p.poses[1].header.stamp.sec == 1 and p.poses[1].pose.orientation.z == 1.0
    assert p.poses[0].pose.orientation.w == 1.0
    trail = tf.PathTrail(max_poses=3, min_dist_m=0.1, min_dt_s=1.0)
    assert trail.add(0, (0, 0, 0))
    assert not trail.add(10_000_000, (0.01, 0, 0))  # too close, too soon
    assert trail.add(20_000_000, (0.2, 0, 0))  # far enough
    assert trail.add(1_100_000_000, (0.21, 0, 0))  # late enough
    assert trail.add(1_200_000_000, (1.0, 0, 0))
    assert [p[1][0] for p in trail.poses] == [0.2, 0.21, 1.0]  # the last max_poses
    assert len(trail.message(0).poses) == 3


def test_vehicle_geometry_from_config():
    g = tf.VehicleGeometry.from_yaml()
    assert g.arm_length_m == 0.225  # config/vehicle.yaml
    assert g.rotor_radius_m == pytest.approx(0.1125)


def test_vehicle_geometry_rejects_a_bad_arm(tmp_path):
    f = tmp_path / "v.yaml"
    f.write_text("vehicle:\n  arm_length_m: -1\n")
    with pytest.raises(ValueError, match="arm_length_m"):
        tf.VehicleGeometry.from_yaml(f)
    f.write_text("vehicle:\n  arm_length_m: 0.5\n")
    assert tf.VehicleGeometry.from_yaml(f).arm_length_m == 0.5


@pytest.mark.parametrize("arm", [0.225, 0.5])
def test_vehicle_marker_is_scaled_from_the_arm_length(arm):
    from visualization_msgs.msg import Marker
    ma = tf.vehicle_markers(3_000_000_000, "/quad2", tf.VehicleGeometry(arm_length_m=arm))
    ms = ma.markers
    assert {m.header.frame_id for m in ms} == {"quad2/base_link"}  # follows /tf
    assert all(m.frame_locked and m.action == Marker.ADD for m in ms)
    assert all(m.header.stamp.sec == 3 for m in ms)
    by_ns = {}
    for m in ms:
        by_ns.setdefault(m.ns, []).append(m)
    assert sorted(by_ns) == ["quad2/arms", "quad2/body", "quad2/rotors"]
    (body,) = by_ns["quad2/body"]
    assert body.type == Marker.CUBE
    assert (body.scale.x, body.scale.y, body.scale.z) == pytest.approx(
        (0.5 * arm, 0.5 * arm, 0.2 * arm))
    rotors = by_ns["quad2/rotors"]
    assert [m.id for m in rotors] == [1, 2, 3, 4] and {m.type for m in rotors} == {
        Marker.CYLINDER}
    for m, (x, y, _) in zip(rotors, tf.rotor_offsets(arm)):
        assert (m.pose.position.x, m.pose.position.y) == pytest.approx((x, y))
        assert math.hypot(m.pose.position.x, m.pose.position.y) == pytest.approx(arm)
        assert m.scale.x == m.scale.y == pytest.approx(arm)  # diameter 2 * 0.5 l
        assert m.scale.z < 0.1 * arm  # a disc
        assert m.color.a > 0
    # neighbouring discs do not overlap
    assert 2 * 0.5 * arm < math.sqrt(2) * arm
    ids = [(m.ns, m.id) for m in ms]
    assert len(ids) == len(set(ids))  # every marker its own (ns, id)


def test_a_rotor_point_moves_with_the_body():
    q = quaternion_from_euler(0, 0, math.pi / 2)  # yaw 90 deg: front points to +y (ENU)
    x, y, z = tf.body_point_in_world((1, 1, 1), q, (0.225, 0, 0))
    assert (x, y, z) == pytest.approx((1, 1.225, 1))


def test_optional_topics_are_in_the_contract_but_not_waited_for():
    names = {n for n, _, _ in itf.OPTIONAL_TOPICS}
    assert names == {"/tf", "/tf_static", "path", "reference_path", "vehicle_marker"}
    assert not names & {n for n, _, _ in itf.TOPICS}
    types = {n: t for n, t, _ in itf.OPTIONAL_TOPICS}
    assert types["/tf"] == types["/tf_static"] == tf.TF_TYPE
    from rclpy.qos import DurabilityPolicy
    qos = {n: q for n, _, q in itf.OPTIONAL_TOPICS}
    assert qos["/tf_static"].durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert qos["vehicle_marker"].durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert qos["/tf"].durability == DurabilityPolicy.VOLATILE
    for _name, type_name, _ in itf.OPTIONAL_TOPICS:
        if not type_name.startswith("tf2_msgs"):
            get_message_definition(type_name)  # schemas for the bag writer and Foxglove


# ---- TfPublisher in a private domain -------------------------------------------------------

@pytest.fixture
def ros_pair():
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=private_domain_id())
    pub = rclpy.create_node("tf_pub_test", context=ctx)
    sub = rclpy.create_node("tf_sub_test", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(pub)
    ex.add_node(sub)
    yield pub, sub, ex
    ex.shutdown()
    pub.destroy_node()
    sub.destroy_node()
    rclpy.try_shutdown(context=ctx)


def _spin_until(ex, cond, timeout_s=10.0):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end and not cond():
        ex.spin_once(timeout_sec=0.05)
    return cond()


def test_tf_publisher_in_a_private_domain(ros_pair):
    require_tf2_msgs()
    from nav_msgs.msg import Path
    from tf2_msgs.msg import TFMessage
    from visualization_msgs.msg import MarkerArray
    pub_node, sub_node, ex = ros_pair
    got = {"tf": [], "static": [], "path": [], "marker": []}
    sub_node.create_subscription(TFMessage, "/tf", got["tf"].append, itf.TF_QOS)
    sub_node.create_subscription(Path, "/quad/path", got["path"].append, itf.TELEMETRY_QOS)
    p = tf.TfPublisher(pub_node, "/quad", tf.VehicleGeometry(0.3), path_period_s=0.5)
    assert p.enabled
    # the type on the graph is the built one, with Jazzy's hash (rclpy's type support)
    info = pub_node.get_publishers_info_by_topic("/tf")
    assert [i.topic_type for i in info] == ["tf2_msgs/msg/TFMessage"]
    h = info[0].topic_type_hash
    assert f"RIHS{h.version:02d}_{h.value.hex()}" == tf.TF_TYPE_HASH
    assert _spin_until(ex, lambda: sub_node.count_publishers("/tf") and pub_node.count_subscribers(
        "/tf") and pub_node.count_subscribers("/quad/path"))
    q = quaternion_from_euler(0.0, 0.0, 0.5)
    for k in range(10):  # 0.1 s apart: path every 0.5 s -> stamps 0 and 0.5 s
        p.publish(k * 100_000_000, (0.1 * k, 0.0, 1.0), q)
    assert _spin_until(ex, lambda: len(got["tf"]) == 10 and len(got["path"]) == 2)
    last = got["tf"][-1].transforms[0]
    assert last.header.frame_id == "world" and last.child_frame_id == "quad/base_link"
    assert last.header.stamp.nanosec == 900_000_000
    assert last.transform.translation.x == pytest.approx(0.9)
    assert last.transform.rotation.z == pytest.approx(q[3])
    assert [m.header.stamp.nanosec for m in got["path"]] == [0, 500_000_000]
    assert len(got["path"][-1].poses) >= 2
    # late subscribers still get the static frames and the marker (transient local)
    sub_node.create_subscription(TFMessage, "/tf_static", got["static"].append,
                                 itf.TF_STATIC_QOS)
    sub_node.create_subscription(MarkerArray, "/quad/vehicle_marker", got["marker"].append,
                                 itf.MARKER_QOS)
    assert _spin_until(ex, lambda: got["static"] and got["marker"])
    static = got["static"][0].transforms
    assert [t.child_frame_id for t in static] == [f"quad/rotor_{i}" for i in (1, 2, 3, 4)]
    assert static[0].transform.translation.x == pytest.approx(0.3)
    rotors = [m for m in got["marker"][0].markers if m.ns == "quad/rotors"]
    assert len(rotors) == 4 and rotors[0].scale.x == pytest.approx(0.3)
    p.destroy()


def test_tf_publisher_without_tf2_msgs_still_publishes_path_and_marker(ros_pair, monkeypatch):
    pub_node, _, _ = ros_pair
    monkeypatch.setattr(tf, "_TF_STATE", (False, "/tf is off: test"))
    monkeypatch.setattr(tf, "_WARNED", False)
    said = []
    monkeypatch.setattr(pub_node, "get_logger",
                        lambda: type("L", (), {"warning": staticmethod(said.append)})())
    p = tf.TfPublisher(pub_node, "/quad")
    assert not p.enabled and said == ["/tf is off: test"]
    p.publish(0, (0, 0, 0), (1, 0, 0, 0))  # no error
    names = {n for n, _ in pub_node.get_topic_names_and_types()}
    assert "/quad/path" in names and "/quad/vehicle_marker" in names and "/tf" not in names
    p.destroy()


def test_tf_cdr_equals_rclpy_serialization():
    require_tf2_msgs()
    from rclpy.serialization import serialize_message
    q = quaternion_from_euler(0.3, -0.1, 2.0)
    plain = [(1_234_567_890, "world", "quad/base_link", (1.0, -2.0, 0.5), q),
             (5, "quad/base_link", "quad/rotor_1", (0.225, 0, 0), (1, 0, 0, 0)),
             (0, "w", "abc", (0, 0, 0), (1, 0, 0, 0))]  # odd string lengths: padding
    from rclpy.serialization import deserialize_message
    from tf2_msgs.msg import TFMessage
    msg = tf.tf_message([tf.transform(*p) for p in plain])
    ours, theirs = tf.tf_cdr(plain), bytes(serialize_message(msg))
    # the same layout (Fast CDR leaves its padding bytes uninitialised: compare the rest)
    assert len(ours) == len(theirs)
    assert deserialize_message(ours, TFMessage) == msg
    assert tf.tf_cdr([]) == bytes(serialize_message(tf.tf_message([])))


def test_tf_is_recorded_in_a_bag_with_the_jazzy_hash(tmp_path):
    """/tf and /tf_static in a bag of ours: the built type's schema and hash go into the MCAP
    file and metadata.yaml, and an independent reader (rosbags) decodes the transforms."""
    require_tf2_msgs()
    import yaml
    from rclpy.serialization import serialize_message

    from quad_sitl.bag.reader import BagReader
    from quad_sitl.bag.writer import BagWriter
    bag = tmp_path / "tf_bag"
    with BagWriter(bag) as w:
        w.create_topic(itf.TF, tf.TF_TYPE, itf.TF_QOS)
        w.create_topic(itf.TF_STATIC, tf.TF_TYPE, itf.TF_STATIC_QOS)
        w.write(itf.TF_STATIC, serialize_message(tf.tf_message(tf.static_transforms("/quad"))), 0)
        for k in range(3):
            m = tf.tf_message([tf.base_link_transform(k * 10_000_000, (k, 0, 1), (1, 0, 0, 0))])
            w.write(itf.TF, serialize_message(m), k * 10_000_000)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    hashes = {t["topic_metadata"]["name"]: t["topic_metadata"]["type_description_hash"]
              for t in meta["topics_with_message_count"]}
    assert hashes == {"/tf": tf.TF_TYPE_HASH, "/tf_static": tf.TF_TYPE_HASH}
    with BagReader(bag) as r:
        msgs = [m.deserialize() for m in r.messages("/tf")]
    assert [t.transforms[0].transform.translation.x for t in msgs] == [0.0, 1.0, 2.0]
    from rosbags.highlevel import AnyReader
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == "/tf_static"]
        (_, _, raw), = list(reader.messages(connections=conns))
        static = reader.deserialize(raw, conns[0].msgtype)
    assert [t.child_frame_id for t in static.transforms] == [
        f"quad/rotor_{i}" for i in (1, 2, 3, 4)]
