"""Tests of quad_sitl.bag: rosbag2 (Jazzy) MCAP bags written and read without rosbag2.

Bags are written from real ROS 2 messages serialized by rclpy and read back by three
independent readers: ``rosbags`` (rosbag2 folder reader), ``mcap`` + ``mcap_ros2`` (the MCAP
reference Python reader with the ROS 2 decoder) and our own BagReader. Tests that need an
optional package skip cleanly when it is missing.
"""

from __future__ import annotations

import array
import importlib.util
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import NamedTuple

import pytest
import yaml

pytest.importorskip("rclpy")
pytest.importorskip("mcap")

from builtin_interfaces.msg import Duration as DurationMsg  # noqa: E402
from builtin_interfaces.msg import Time  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from geometry_msgs.msg import Transform, Twist, WrenchStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402
from trajectory_msgs.msg import (  # noqa: E402
    MultiDOFJointTrajectory,
    MultiDOFJointTrajectoryPoint,
)

from quad_sitl.bag import (  # noqa: E402
    BagError,
    BagReader,
    BagTruncatedWarning,
    BagWriter,
    MessageDefinitionSource,
    get_message_definition,
    make_qos_profile,
    parse_msg_fields,
    qos_from_rclpy,
    qos_profiles_from_yaml,
    qos_profiles_to_yaml,
    qos_to_rclpy,
)

REPO = Path(__file__).resolve().parents[1]
T0_NS = 1_700_000_000_000_000_000  # synthetic start time, nanoseconds since the epoch
STEP_NS = 10_000_000  # 10 ms between messages of one topic

TOPICS = {
    "/odom": "nav_msgs/msg/Odometry",
    "/wrench": "geometry_msgs/msg/WrenchStamped",
    "/thrust": "std_msgs/msg/Float64",
    "/clock": "rosgraph_msgs/msg/Clock",
    "/trajectory": "trajectory_msgs/msg/MultiDOFJointTrajectory",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
}
N_PER_TOPIC = 40

# BagWriter's default chunk compression is zstd (needs the zstandard package)
HAVE_ZSTD = importlib.util.find_spec("zstandard") is not None
COMPRESSION = "zstd" if HAVE_ZSTD else "none"
ZSTD = pytest.param(
    "zstd", marks=pytest.mark.skipif(not HAVE_ZSTD, reason="zstandard not installed")
)


# -- message fixtures -------------------------------------------------------------------------


def _stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _odometry(i: int, ns: int) -> Odometry:
    msg = Odometry()
    msg.header.stamp = _stamp(ns)
    msg.header.frame_id = "odom"
    msg.child_frame_id = "base_link"
    msg.pose.pose.position.x = 0.1 * i
    msg.pose.pose.position.y = -0.2 * i
    msg.pose.pose.position.z = 1.0 + 1e-3 * i
    msg.pose.pose.orientation.w = 1.0
    msg.pose.covariance = [float(i + k) / 7.0 for k in range(36)]
    msg.twist.twist.linear.x = 0.5 + i
    msg.twist.twist.angular.z = -0.01 * i
    msg.twist.covariance = [float(k) * 1e-6 for k in range(36)]
    return msg


def _wrench(i: int, ns: int) -> WrenchStamped:
    msg = WrenchStamped()
    msg.header.stamp = _stamp(ns)
    msg.header.frame_id = "payload"
    msg.wrench.force.x = 1.5 * i
    msg.wrench.force.z = -9.81
    msg.wrench.torque.y = 1e-4 * i
    return msg


def _thrust(i: int, ns: int) -> Float64:  # same signature as the others
    return Float64(data=14.7 + 0.001 * i)


def _clock(i: int, ns: int) -> Clock:
    return Clock(clock=_stamp(ns))


def _trajectory(i: int, ns: int) -> MultiDOFJointTrajectory:
    msg = MultiDOFJointTrajectory()
    msg.header.stamp = _stamp(ns)
    msg.header.frame_id = "world"
    msg.joint_names = ["quad"]
    for k in range(3):
        point = MultiDOFJointTrajectoryPoint()
        transform = Transform()
        transform.translation.x = float(i + k)
        transform.rotation.w = 1.0
        point.transforms = [transform]
        twist = Twist()
        twist.linear.z = 0.25 * k
        point.velocities = [twist]
        point.accelerations = [Twist()]
        point.time_from_start = DurationMsg(sec=k, nanosec=500_000_000)
        msg.points.append(point)
    return msg


def _diagnostics(i: int, ns: int) -> DiagnosticArray:
    msg = DiagnosticArray()
    msg.header.stamp = _stamp(ns)
    status = DiagnosticStatus()
    status.level = DiagnosticStatus.WARN if i % 2 else DiagnosticStatus.OK
    status.name = "controller: asmc"
    status.message = f"tick {i}"
    status.hardware_id = "sim"
    status.values = [KeyValue(key="i", value=str(i)), KeyValue(key="unit", value="N·m")]
    msg.status = [status]
    return msg


_FACTORIES = {
    "/odom": _odometry,
    "/wrench": _wrench,
    "/thrust": _thrust,
    "/clock": _clock,
    "/trajectory": _trajectory,
    "/diagnostics": _diagnostics,
}


class Sample(NamedTuple):
    """One message to write: topic, rclpy message, log time (ns), its CDR bytes."""

    topic: str
    msg: object
    ns: int
    data: bytes


def make_messages(n_per_topic: int = N_PER_TOPIC) -> list[Sample]:
    """Samples in write order.

    Topics are interleaved with distinct timestamps; /wrench messages are written 25 ms
    late (after later-stamped messages) so that log-time order differs from write order.
    The CDR bytes are serialized once and kept: rclpy does not zero CDR padding bytes, so
    serializing the same message twice may give different (equally valid) bytes.
    """
    out = []
    for i in range(n_per_topic):
        for k, (topic, factory) in enumerate(_FACTORIES.items()):
            ns = T0_NS + i * STEP_NS + k * 1_000_000
            if topic == "/wrench":
                ns -= 25_000_000
            msg = factory(i, ns)
            out.append(Sample(topic, msg, ns, bytes(serialize_message(msg))))
    return out


def write_bag(path: Path, messages, **kwargs) -> Path:
    kwargs.setdefault("compression", COMPRESSION)
    with BagWriter(path, **kwargs) as bag:
        for topic, msg_type in TOPICS.items():
            bag.create_topic(topic, msg_type)
        for sample in messages:
            bag.write(sample.topic, sample.data, sample.ns)
    return path


def time_order(messages):
    """Messages sorted by log time (stable: file order for equal times)."""
    return sorted(messages, key=lambda sample: sample.ns)


def topics_and_times(samples):
    return [(sample.topic, sample.ns) for sample in samples]


# -- comparing messages decoded by different libraries ------------------------------------------


def canon(value, ref):
    """A plain-Python form of ``value``, walked along the fields of rclpy message ``ref``.

    rclpy, rosbags and mcap_ros2 represent arrays, bytes and nested messages differently;
    this maps all of them to lists / ints / floats / str / dicts keyed by field name.
    """
    if hasattr(ref, "get_fields_and_field_types"):
        return {
            name: canon(getattr(value, name), getattr(ref, name))
            for name in ref.get_fields_and_field_types()
        }
    if isinstance(ref, (list, tuple, array.array)) or type(ref).__name__ == "ndarray":
        if len(value) != len(ref):
            return ("length mismatch", len(value), len(ref))
        return [canon(v, r) for v, r in zip(value, ref)]
    if isinstance(value, (bytes, bytearray)):
        return value[0] if len(value) == 1 else list(value)
    if hasattr(value, "item"):  # numpy scalar
        return value.item()
    return value


def assert_same(decoded, original):
    assert canon(decoded, original) == canon(original, original)


# -- msgdefs --------------------------------------------------------------------------------------


def test_schema_text_follows_rosbag2_layout():
    source = MessageDefinitionSource()
    definition = source.get("nav_msgs/msg/Odometry")
    share = Path(definition_share("nav_msgs"))
    root_text = (share / "msg" / "Odometry.msg").read_text()
    assert definition.encoding == "ros2msg"
    assert definition.text.startswith(root_text)
    # rosbag2 (LocalMessageDefinitionSource): dependencies in sorted order, depth-first, once
    assert definition.dependencies == (
        "geometry_msgs/msg/PoseWithCovariance",
        "geometry_msgs/msg/Pose",
        "geometry_msgs/msg/Point",
        "geometry_msgs/msg/Quaternion",
        "geometry_msgs/msg/TwistWithCovariance",
        "geometry_msgs/msg/Twist",
        "geometry_msgs/msg/Vector3",
        "std_msgs/msg/Header",
        "builtin_interfaces/msg/Time",
    )
    sections = definition.text.split("\n" + "=" * 80 + "\n")
    assert sections[0] == root_text
    assert len(sections) == 1 + len(definition.dependencies)
    for section, dep in zip(sections[1:], definition.dependencies):
        package, _, name = dep.split("/")
        header, body = section.split("\n", 1)
        assert header == f"MSG: {package}/{name}"
        dep_text = (Path(definition_share(package)) / "msg" / f"{name}.msg").read_text()
        assert body == dep_text
    assert definition.type_hash == (
        "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0"
    )


def definition_share(package: str) -> str:
    from ament_index_python.packages import get_package_share_directory

    return get_package_share_directory(package)


@pytest.mark.parametrize("msg_type", sorted(set(TOPICS.values())))
def test_schema_reproduces_type_hash_in_rosbags(msg_type):
    """Parsing our schema text with rosbags and hashing it gives the installed RIHS01."""
    typesys = pytest.importorskip("rosbags.typesys")
    definition = get_message_definition(msg_type)
    assert definition.type_hash.startswith("RIHS01_")
    store = typesys.get_typestore(typesys.Stores.EMPTY)
    store.register(typesys.get_types_from_msg(definition.text, msg_type))
    assert store.hash_rihs01(msg_type) == definition.type_hash


def test_parse_msg_fields_handles_the_msg_language():
    text = textwrap.dedent(
        """\
        # a comment line
        int8 FOO=1   # constant
        string NAME = "a # not a comment"
        Header header
        float64[36] covariance
        Point[] points
        geometry_msgs/Twist[<=4] twists
        string<=10 short_name
        string[<=3] names
        uint8 level 2  # default value
        """
    )
    fields = parse_msg_fields(text, "geometry_msgs")
    by_name = {f.name: f for f in fields}
    assert list(by_name) == [
        "FOO",
        "NAME",
        "header",
        "covariance",
        "points",
        "twists",
        "short_name",
        "names",
        "level",
    ]
    assert by_name["FOO"].is_constant and by_name["FOO"].value == "1"
    assert by_name["NAME"].is_constant and by_name["NAME"].value == '"a # not a comment"'
    assert by_name["header"].type_name == "std_msgs/Header"
    assert by_name["covariance"].array_size == 36 and by_name["covariance"].is_builtin
    assert by_name["points"].type_name == "geometry_msgs/Point"
    assert by_name["points"].is_array and by_name["points"].array_size is None
    assert by_name["twists"].is_bounded and by_name["twists"].array_size == 4
    assert by_name["short_name"].string_bound == 10 and not by_name["short_name"].is_array
    assert by_name["names"].is_bounded and by_name["names"].type_name == "string"
    assert by_name["level"].value == "2" and not by_name["level"].is_constant
    with pytest.raises(BagError, match="cannot parse line 1"):
        parse_msg_fields("float64\n", "pkg")


@pytest.mark.parametrize(
    "bad_type",
    ["nav_msgs/msg/NoSuchType", "no_such_pkg_xyz/msg/Thing", "not a type", "pkg/srv/Foo"],
)
def test_unknown_message_type(bad_type, tmp_path):
    with pytest.raises(BagError, match="unknown message type"):
        get_message_definition(bad_type)
    with (
        BagWriter(tmp_path / "bag", compression=COMPRESSION) as bag,
        pytest.raises(BagError, match="unknown message type"),
    ):
        bag.create_topic("/x", bad_type)


# -- qos ------------------------------------------------------------------------------------------


def test_qos_yaml_round_trip_and_old_integer_form():
    profile = make_qos_profile(
        history="keep_all",
        depth=0,
        reliability="best_effort",
        durability="transient_local",
        deadline=1_500_000_000,
    )
    assert profile["deadline"] == {"sec": 1, "nsec": 500_000_000}
    text = qos_profiles_to_yaml([profile])
    assert text.startswith("- history: keep_all\n  depth: 0\n  reliability: best_effort")
    assert qos_profiles_from_yaml(text) == [profile]
    assert qos_profiles_from_yaml([profile]) == [profile]
    assert qos_profiles_to_yaml([]) == "[]" and qos_profiles_from_yaml("") == []
    # metadata versions <= 8 stored integer enum values in a YAML string
    old = (
        "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n"
        "  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n"
        "  lifespan:\n    sec: 0\n    nsec: 0\n  liveliness: 1\n"
        "  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n"
        "  avoid_ros_namespace_conventions: false"
    )
    (parsed,) = qos_profiles_from_yaml(old)
    assert parsed["history"] == "unknown" and parsed["reliability"] == "reliable"
    assert parsed["durability"] == "volatile" and parsed["liveliness"] == "automatic"
    with pytest.raises(BagError, match="invalid QoS reliability"):
        make_qos_profile(reliability="sometimes")
    with pytest.raises(BagError, match="invalid offered_qos_profiles YAML"):
        qos_profiles_from_yaml("- [unclosed")


def test_qos_rclpy_conversion():
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    qos = QoSProfile(
        depth=5,
        reliability=ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
        deadline=Duration(seconds=2),
    )
    profile = qos_from_rclpy(qos)
    assert profile["depth"] == 5 and profile["reliability"] == "best_effort"
    assert profile["durability"] == "transient_local"
    assert profile["deadline"] == {"sec": 2, "nsec": 0}
    assert profile["lifespan"] == {"sec": 0, "nsec": 0}  # rclpy default: unspecified
    back = qos_to_rclpy(profile)
    assert back == qos


# -- writing and reading back -----------------------------------------------------------------


@pytest.fixture(scope="module")
def messages():
    return make_messages()


@pytest.fixture(scope="module")
def bag_path(tmp_path_factory, messages):
    # a small chunk size gives many chunks, exercising the log-time merge across chunks
    return write_bag(tmp_path_factory.mktemp("bags") / "flight", messages, chunk_size=4096)


def test_bag_folder_layout(bag_path):
    assert sorted(p.name for p in bag_path.iterdir()) == ["flight_0.mcap", "metadata.yaml"]


def test_metadata_yaml_matches_rosbag2_jazzy(bag_path, messages):
    document = yaml.safe_load((bag_path / "metadata.yaml").read_text())
    assert list(document) == ["rosbag2_bagfile_information"]
    info = document["rosbag2_bagfile_information"]
    assert set(info) == {
        "version",
        "storage_identifier",
        "duration",
        "starting_time",
        "message_count",
        "topics_with_message_count",
        "compression_format",
        "compression_mode",
        "relative_file_paths",
        "files",
        "custom_data",
        "ros_distro",
    }
    times = [sample.ns for sample in messages]
    assert info["version"] == 9
    assert info["storage_identifier"] == "mcap"
    assert info["ros_distro"] == "jazzy"
    assert info["duration"] == {"nanoseconds": max(times) - min(times)}
    assert info["starting_time"] == {"nanoseconds_since_epoch": min(times)}
    assert info["message_count"] == len(messages)
    assert info["compression_format"] == "" and info["compression_mode"] == ""
    assert info["relative_file_paths"] == ["flight_0.mcap"]
    assert info["files"] == [
        {
            "path": "flight_0.mcap",
            "starting_time": {"nanoseconds_since_epoch": min(times)},
            "duration": {"nanoseconds": max(times) - min(times)},
            "message_count": len(messages),
        }
    ]
    assert info["custom_data"] is None
    entries = info["topics_with_message_count"]
    assert [e["topic_metadata"]["name"] for e in entries] == list(TOPICS)
    for entry in entries:
        assert set(entry) == {"topic_metadata", "message_count"}
        assert entry["message_count"] == N_PER_TOPIC
        meta = entry["topic_metadata"]
        assert set(meta) == {
            "name",
            "type",
            "serialization_format",
            "offered_qos_profiles",
            "type_description_hash",
        }
        assert meta["type"] == TOPICS[meta["name"]]
        assert meta["serialization_format"] == "cdr"
        assert meta["type_description_hash"] == get_message_definition(meta["type"]).type_hash
        # version 9: a YAML list of maps (versions <= 8 used a string)
        (qos,) = meta["offered_qos_profiles"]
        assert list(qos) == [
            "history",
            "depth",
            "reliability",
            "durability",
            "deadline",
            "lifespan",
            "liveliness",
            "liveliness_lease_duration",
            "avoid_ros_namespace_conventions",
        ]
        assert isinstance(qos["history"], str) and isinstance(qos["depth"], int)
        assert set(qos["deadline"]) == {"sec", "nsec"}
        assert isinstance(qos["avoid_ros_namespace_conventions"], bool)


def test_read_with_rosbags(bag_path, messages):
    rosbag2 = pytest.importorskip("rosbags.rosbag2")
    typesys = pytest.importorskip("rosbags.typesys")
    store = typesys.get_typestore(typesys.Stores.ROS2_JAZZY)
    with rosbag2.Reader(bag_path) as reader:
        assert reader.message_count == len(messages)
        conns = {c.topic: c for c in reader.connections}
        assert set(conns) == set(TOPICS)
        for topic, conn in conns.items():
            assert conn.msgtype == TOPICS[topic]
            assert conn.msgcount == N_PER_TOPIC
            assert conn.digest == get_message_definition(conn.msgtype).type_hash
            assert conn.msgdef.data == get_message_definition(conn.msgtype).text
            (qos,) = conn.ext.offered_qos_profiles
            assert qos.depth == 10 and qos.reliability.name == "RELIABLE"
        decoded = [
            (conn.topic, store.deserialize_cdr(raw, conn.msgtype), ns)
            for conn, ns, raw in reader.messages()
        ]
    expected = time_order(messages)
    assert [(t, ns) for t, _, ns in decoded] == topics_and_times(expected)
    for (_, got, _), want in zip(decoded, expected):
        assert_same(got, want.msg)


def test_read_with_mcap_ros2(bag_path, messages):
    pytest.importorskip("mcap_ros2")
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(bag_path / "flight_0.mcap", "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()], validate_crcs=True)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary.statistics.message_count == len(messages)
        assert {s.name: s.encoding for s in summary.schemas.values()} == {
            t: "ros2msg" for t in TOPICS.values()
        }
        assert {c.compression for c in summary.chunk_indexes} == {COMPRESSION.replace("none", "")}
        assert len(summary.chunk_indexes) > 5
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
            (qos,) = qos_profiles_from_yaml(channel.metadata["offered_qos_profiles"])
            assert qos == make_qos_profile()
            schema = summary.schemas[channel.schema_id]
            assert channel.metadata["topic_type_hash"] == (
                get_message_definition(schema.name).type_hash
            )
        (record,) = list(reader.iter_metadata())
        assert record.name == "rosbag2"
        serialized = yaml.safe_load(record.metadata["serialized_metadata"])
        assert serialized["version"] == 9 and serialized["message_count"] == len(messages)
        decoded = [
            (channel.topic, msg, message.log_time)
            for _, channel, message, msg in reader.iter_decoded_messages(log_time_order=True)
        ]
    expected = time_order(messages)
    assert [(t, ns) for t, _, ns in decoded] == topics_and_times(expected)
    for (_, got, _), want in zip(decoded, expected):
        assert_same(got, want.msg)


def test_read_with_own_reader(bag_path, messages):
    reader = BagReader(bag_path)
    assert not reader.truncated and reader.problems == []
    assert reader.message_count == len(messages)
    assert reader.ros_distro == "jazzy"
    assert [(t.name, t.type, t.message_count) for t in reader.topics] == [
        (name, msg_type, N_PER_TOPIC) for name, msg_type in TOPICS.items()
    ]
    assert reader.topic("/odom").offered_qos_profiles == [make_qos_profile()]
    decoded = list(reader.messages())
    expected = time_order(messages)
    assert [(m.topic, m.log_time_ns) for m in decoded] == topics_and_times(expected)
    for got, want in zip(decoded, expected):
        assert got.type == TOPICS[want.topic]
        assert got.publish_time_ns == want.ns
        assert got.data == want.data
        assert_same(got.deserialize(), want.msg)
    only = list(reader.messages(topics=["/thrust", "/clock"]))
    assert len(only) == 2 * N_PER_TOPIC and {m.topic for m in only} == {"/thrust", "/clock"}
    assert [m.log_time_ns for m in only] == sorted(m.log_time_ns for m in only)
    with pytest.raises(BagError, match="not in bag"):
        list(reader.messages(topics=["/nope"]))


@pytest.mark.parametrize("compression", ["none", "lz4", ZSTD])
def test_compression_options(tmp_path, compression):
    if compression == "lz4":
        pytest.importorskip("lz4")
    msgs = make_messages(5)
    path = write_bag(tmp_path / "bag", msgs, compression=compression, chunk_size=1024)
    from mcap.reader import make_reader

    with open(path / "bag_0.mcap", "rb") as handle:
        chunks = make_reader(handle).get_summary().chunk_indexes
    assert {c.compression for c in chunks} == {"" if compression == "none" else compression}
    assert [m.data for m in BagReader(path).messages()] == [
        sample.data for sample in time_order(msgs)
    ]


def test_reverse_bag_written_by_rosbags_is_read(tmp_path):
    rosbag2 = pytest.importorskip("rosbags.rosbag2")
    typesys = pytest.importorskip("rosbags.typesys")
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    store = typesys.get_typestore(typesys.Stores.ROS2_JAZZY)
    qos = Qos(
        QosHistory.KEEP_LAST,
        7,
        QosReliability.BEST_EFFORT,
        QosDurability.VOLATILE,
        QosTime(0, 0),
        QosTime(0, 0),
        QosLiveliness.AUTOMATIC,
        QosTime(0, 0),
        False,
    )
    originals = make_messages(12)
    path = tmp_path / "from_rosbags"
    with rosbag2.Writer(path, version=9, storage_plugin=rosbag2.StoragePlugin.MCAP) as writer:
        conns = {
            topic: writer.add_connection(
                topic, msg_type, typestore=store, offered_qos_profiles=[qos]
            )
            for topic, msg_type in TOPICS.items()
        }
        for sample in originals:
            writer.write(conns[sample.topic], sample.ns, sample.data)

    reader = BagReader(path)
    assert not reader.truncated
    assert reader.message_count == len(originals)
    for info in reader.topics:
        assert info.type == TOPICS[info.name] and info.message_count == 12
        (profile,) = info.offered_qos_profiles
        assert profile["depth"] == 7 and profile["reliability"] == "best_effort"
        assert info.type_description_hash == get_message_definition(info.type).type_hash
    decoded = list(reader.messages())
    expected = time_order(originals)
    assert [(m.topic, m.log_time_ns) for m in decoded] == topics_and_times(expected)
    for got, want in zip(decoded, expected):
        assert got.data == want.data
        assert_same(got.deserialize(), want.msg)


# -- bad input ----------------------------------------------------------------------------------


def _assert_one_line(exc_info):
    text = str(exc_info.value)
    assert text and "\n" not in text and "Traceback" not in text


def test_not_a_folder(tmp_path):
    missing = tmp_path / "nope"
    with pytest.raises(BagError, match="bag not found") as exc_info:
        BagReader(missing)
    _assert_one_line(exc_info)
    a_file = tmp_path / "x_0.mcap"
    a_file.write_bytes(b"\x89MCAP0\r\n")
    with pytest.raises(BagError, match="not a bag folder") as exc_info:
        BagReader(a_file)
    _assert_one_line(exc_info)


def test_missing_metadata(tmp_path):
    (tmp_path / "bag").mkdir()
    with pytest.raises(BagError, match="has no metadata.yaml") as exc_info:
        BagReader(tmp_path / "bag")
    _assert_one_line(exc_info)


def test_bad_yaml_and_wrong_storage(tmp_path):
    path = write_bag(tmp_path / "bag", make_messages(2))
    meta = path / "metadata.yaml"
    good = meta.read_text()
    meta.write_text("rosbag2_bagfile_information: [unclosed\n")
    with pytest.raises(BagError, match="cannot parse") as exc_info:
        BagReader(path)
    _assert_one_line(exc_info)
    meta.write_text("just a string\n")
    with pytest.raises(BagError, match="rosbag2_bagfile_information"):
        BagReader(path)
    meta.write_text(good.replace("storage_identifier: mcap", "storage_identifier: sqlite3"))
    with pytest.raises(BagError, match="unsupported storage 'sqlite3'") as exc_info:
        BagReader(path)
    _assert_one_line(exc_info)
    meta.write_text(good)
    (path / "bag_0.mcap").rename(path / "moved.mcap")
    with pytest.raises(BagError, match="missing"):
        BagReader(path)


@pytest.mark.parametrize("compression", [ZSTD, "none"])
def test_corrupt_chunk(tmp_path, compression):
    from mcap.reader import make_reader

    path = write_bag(tmp_path / "bag", make_messages(10), compression=compression, chunk_size=2048)
    mcap_file = path / "bag_0.mcap"
    with open(mcap_file, "rb") as handle:
        chunk = make_reader(handle).get_summary().chunk_indexes[1]
    data = bytearray(mcap_file.read_bytes())
    middle = chunk.chunk_start_offset + chunk.chunk_length // 2
    data[middle : middle + 16] = bytes(b ^ 0x5A for b in data[middle : middle + 16])
    mcap_file.write_bytes(bytes(data))
    reader = BagReader(path)  # the summary is intact; the damage shows when reading
    with pytest.raises(
        BagError, match=f"corrupt MCAP chunk at byte {chunk.chunk_start_offset}"
    ) as exc_info:
        list(reader.messages())
    _assert_one_line(exc_info)


def test_corrupt_chunk_in_truncated_file(tmp_path):
    """Without a summary the file is scanned; a damaged complete chunk is still an error."""
    from mcap.reader import make_reader

    path = write_bag(tmp_path / "bag", make_messages(10), chunk_size=2048)
    mcap_file = path / "bag_0.mcap"
    with open(mcap_file, "rb") as handle:
        summary = make_reader(handle).get_summary()
    chunk = summary.chunk_indexes[2]
    data = bytearray(mcap_file.read_bytes())
    middle = chunk.chunk_start_offset + chunk.chunk_length // 2
    data[middle : middle + 16] = bytes(b ^ 0x5A for b in data[middle : middle + 16])
    last = summary.chunk_indexes[-1]
    mcap_file.write_bytes(bytes(data[: last.chunk_start_offset + 20]))
    with pytest.raises(BagError, match="corrupt MCAP chunk at byte") as exc_info:
        BagReader(path)
    _assert_one_line(exc_info)


def test_writer_misuse(tmp_path):
    path = tmp_path / "bag"
    bag = BagWriter(path, compression=COMPRESSION)
    bag.create_topic("/a", "std_msgs/msg/Float64")
    bag.create_topic("/a", "std_msgs/msg/Float64")  # same again: no-op, like rosbag2
    with pytest.raises(BagError, match="already exists with type"):
        bag.create_topic("/a", "rosgraph_msgs/msg/Clock")
    with pytest.raises(BagError, match="unknown topic"):
        bag.write("/b", b"\x00\x01\x00\x00", 1)
    with pytest.raises(BagError, match="nanoseconds"):
        bag.write("/a", serialize_message(Float64()), 1.5)
    with pytest.raises(BagError, match="must be bytes"):
        bag.write("/a", Float64(), 1)
    bag.write("/a", serialize_message(Float64(data=1.0)), 5)
    bag.close()
    bag.close()  # idempotent
    assert bag.closed
    with pytest.raises(BagError, match="closed"):
        bag.write("/a", serialize_message(Float64()), 6)
    with pytest.raises(BagError, match="not empty"):
        BagWriter(path, compression=COMPRESSION)
    with pytest.raises(BagError, match="unknown compression"):
        BagWriter(tmp_path / "other", compression="bz2")
    assert not (tmp_path / "other").exists()
    assert BagReader(path).message_count == 1


def test_context_manager_closes_on_exception(tmp_path):
    path = tmp_path / "bag"
    with pytest.raises(RuntimeError), BagWriter(path, compression=COMPRESSION) as bag:
        bag.create_topic("/thrust", "std_msgs/msg/Float64")
        bag.write("/thrust", serialize_message(Float64(data=2.0)), 10)
        raise RuntimeError("boom")
    reader = BagReader(path)
    assert not reader.truncated and reader.message_count == 1


def test_empty_bag(tmp_path):
    path = tmp_path / "bag"
    with BagWriter(path, compression=COMPRESSION) as bag:
        bag.create_topic("/thrust", "std_msgs/msg/Float64")
    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == 0 and info["duration"] == {"nanoseconds": 0}
    reader = BagReader(path)
    assert reader.message_count == 0 and list(reader.messages()) == []
    assert [t.name for t in reader.topics] == ["/thrust"]


# -- truncated files ------------------------------------------------------------------------------


def chunk_ends_and_counts(mcap_file: Path) -> list[tuple[int, int]]:
    """(end offset, number of messages) of every chunk of an intact MCAP file."""
    from mcap.reader import make_reader
    from mcap.records import Message
    from mcap.stream_reader import StreamReader, breakup_chunk

    with open(mcap_file, "rb") as handle:
        indexes = make_reader(handle).get_summary().chunk_indexes
        out = []
        for index in indexes:
            handle.seek(index.chunk_start_offset)
            chunk = next(StreamReader(handle, skip_magic=True, emit_chunks=True).records)
            n = sum(isinstance(r, Message) for r in breakup_chunk(chunk))
            out.append((index.chunk_start_offset + index.chunk_length, n))
    return out


@pytest.mark.parametrize(
    ("where", "fraction"),
    [
        ("data", 0.0),  # empty file
        ("data", 0.001),  # inside the MCAP header
        ("data", 0.13),
        ("data", 0.5),
        ("data", 0.77),
        ("data", 1.0),  # right after the last chunk's message indexes
        ("summary", 0.5),  # everything survives, only the summary is lost
    ],
)
@pytest.mark.parametrize("compression", [ZSTD, "none"])
def test_truncated_file_reads_surviving_messages(tmp_path, where, fraction, compression):
    msgs = make_messages(20)
    path = write_bag(tmp_path / "bag", msgs, compression=compression, chunk_size=2048)
    mcap_file = path / "bag_0.mcap"
    data = mcap_file.read_bytes()
    chunks = chunk_ends_and_counts(mcap_file)
    # footer = opcode, length, summary_start (u64), summary_offset_start (u64), crc; magic
    summary_start = int.from_bytes(data[-28:-20], "little")
    data_end = max(end for end, _ in chunks)
    if where == "data":
        cut = int(data_end * fraction)
    else:
        cut = summary_start + int((len(data) - summary_start) * fraction)
    mcap_file.write_bytes(data[:cut])
    expected_count = sum(n for end, n in chunks if end <= cut)

    with pytest.warns(BagTruncatedWarning, match="truncated"):
        reader = BagReader(path)
    assert reader.truncated and reader.problems
    decoded = list(reader.messages())
    assert len(decoded) == reader.message_count == expected_count
    if 0.4 < fraction < 1.0 and where == "data":
        assert 0 < expected_count < len(msgs)
    # whole chunks survive: the messages are a prefix of what was written, read in time order
    survivors = time_order(msgs[: len(decoded)])
    assert [(m.topic, m.log_time_ns) for m in decoded] == topics_and_times(survivors)
    for got, want in zip(decoded, survivors):
        assert got.data == want.data
        assert_same(got.deserialize(), want.msg)


def test_truncated_file_also_readable_by_mcap_stream_reader(tmp_path):
    """Cross-check: the mcap library's linear reader sees the same surviving messages."""
    from mcap.exceptions import McapError
    from mcap.records import Message
    from mcap.stream_reader import StreamReader

    msgs = make_messages(20)
    path = write_bag(tmp_path / "bag", msgs, chunk_size=2048)
    mcap_file = path / "bag_0.mcap"
    data = mcap_file.read_bytes()
    mcap_file.write_bytes(data[: len(data) // 2])
    seen = 0
    with open(mcap_file, "rb") as handle, pytest.raises(McapError):
        for record in StreamReader(handle).records:
            seen += isinstance(record, Message)
    with pytest.warns(BagTruncatedWarning):
        assert BagReader(path).message_count == seen


_KILLED_WRITER = """
import os, signal, sys
sys.path.insert(0, {repo!r})
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64
from quad_sitl.bag import BagWriter
bag = BagWriter({path!r}, flush_interval_s={interval!r}, chunk_size=1 << 20,
                compression={compression!r})
bag.create_topic("/thrust", "std_msgs/msg/Float64")
for i in range({n}):
    bag.write("/thrust", serialize_message(Float64(data=float(i))), {t0} + i * 1000)
os.kill(os.getpid(), signal.SIGKILL)
"""


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs SIGKILL")
@pytest.mark.parametrize(("interval", "n_expected"), [(0, 50), (None, 0)])
def test_killed_writer_leaves_readable_bag(tmp_path, interval, n_expected):
    path = tmp_path / "killed"
    script = _KILLED_WRITER.format(
        repo=str(REPO), path=str(path), interval=interval, n=50, t0=T0_NS, compression=COMPRESSION
    )
    result = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ},
    )
    assert result.returncode == -signal.SIGKILL, result.stderr
    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert [t["topic_metadata"]["name"] for t in info["topics_with_message_count"]] == ["/thrust"]
    assert info["message_count"] == n_expected  # as of the last flush
    with pytest.warns(BagTruncatedWarning):
        reader = BagReader(path)
    assert reader.truncated
    values = [m.deserialize().data for m in reader.messages()]
    assert values == [float(i) for i in range(n_expected)]
    assert [t.name for t in reader.topics] == ["/thrust"]
