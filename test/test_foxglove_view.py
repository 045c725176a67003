"""quad_sitl.foxglove_view with a real WebSocket client (``websockets``): it connects with the
Foxglove subprotocol, receives serverInfo, the advertisements and the sim time, subscribes, and
decodes messages equal to what was published (with rclpy, and from the served ros2msg schema
alone with mcap_ros2, as Foxglove does)."""

import asyncio
import json
import struct

import pytest

pytest.importorskip("foxglove", reason="foxglove-sdk not installed (requirements-dev.txt)")
websockets = pytest.importorskip("websockets")

from geometry_msgs.msg import Vector3Stamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from quad_common.frames import quaternion_from_euler  # noqa: E402
from quad_common.reference import Reference  # noqa: E402
from quad_common.ros import interface as itf  # noqa: E402
from quad_common.ros import tf  # noqa: E402
from quad_sitl.bag.msgdefs import get_message_definition  # noqa: E402
from quad_sitl.foxglove_view import FoxgloveView, tf_schema_text  # noqa: E402

SUBPROTOCOL = "foxglove.sdk.v1"  # what foxglove-sdk serves (its tests use it too)
OP_MESSAGE_DATA, OP_TIME = 0x01, 0x02


def _odom(t_ns):
    m = Odometry()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
    m.header.frame_id, m.child_frame_id = "world", "base_link"
    m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z = 1.0, -2.0, 3.0
    m.pose.pose.orientation.w = 1.0
    m.twist.twist.angular.z = 0.25
    return m


class Client:
    """A minimal Foxglove WebSocket protocol client."""

    def __init__(self, ws):
        self.ws = ws
        self.channels = {}  # topic -> advertised channel
        self.times = []
        self.data = []  # (subscription id, log time, payload)
        self.server_info = None

    async def recv(self, timeout=5.0):
        msg = await asyncio.wait_for(self.ws.recv(), timeout)
        if isinstance(msg, str):
            op = json.loads(msg)
            if op["op"] == "serverInfo":
                self.server_info = op
            elif op["op"] == "advertise":
                self.channels.update({c["topic"]: c for c in op["channels"]})
            return op
        if msg[0] == OP_TIME:
            self.times.append(struct.unpack_from("<Q", msg, 1)[0])
        elif msg[0] == OP_MESSAGE_DATA:
            sub, t = struct.unpack_from("<IQ", msg, 1)
            self.data.append((sub, t, bytes(msg[13:])))
        return msg

    async def until(self, cond, timeout=10.0):
        loop = asyncio.get_running_loop()
        end = loop.time() + timeout
        while not cond():
            await self.recv(max(0.01, end - loop.time()))
        return True

    async def subscribe(self, subs):
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": sid, "channelId": self.channels[topic]["id"]} for sid, topic in subs]}))


@pytest.fixture
def view():
    v = FoxgloveView(port=0)  # a free port on localhost
    yield v
    v.close()


def test_missing_foxglove_sdk_is_one_clear_line(monkeypatch):
    import builtins

    from quad_sitl import foxglove_view
    real = builtins.__import__

    def no_foxglove(name, *a, **k):
        if name.split(".")[0] == "foxglove":
            raise ImportError(name)
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_foxglove)
    with pytest.raises(foxglove_view.FoxgloveMissing) as err:
        FoxgloveView(port=0)
    text = str(err.value)
    assert "\n" not in text and "pip install foxglove-sdk" in text


def test_a_websocket_client_gets_info_channels_time_and_messages(view):
    view.add_contract("/quad")
    view.add_vehicle("/quad", tf.VehicleGeometry(arm_length_m=0.3))
    # a payload event before anyone listens: latched like a transient-local topic
    event = String(data="drop 0.5 kg")
    view.publish("/quad/payload/event", serialize_message(event), 2_000_000_000)
    q = quaternion_from_euler(0.0, 0.1, 0.5)
    odom = _odom(5_250_000_000)

    async def session():
        async with websockets.connect(view.url(), subprotocols=[SUBPROTOCOL]) as ws:
            assert ws.subprotocol == SUBPROTOCOL
            c = Client(ws)
            await c.until(lambda: c.server_info and c.channels)
            assert "time" in c.server_info["capabilities"]
            assert c.server_info["supportedEncodings"] == ["cdr"]
            await c.until(lambda: "/tf" in c.channels and "/quad/odom" in c.channels)
            view.set_time(5_000_000_000)
            await c.until(lambda: c.times)
            await c.subscribe([(1, "/quad/odom"), (2, "/tf"), (3, "/tf_static"),
                               (4, "/quad/payload/event"), (5, "/quad/vehicle_marker"),
                               (6, "/quad/tracking_error"), (8, "/quad/reference_path")])
            # the latched ones arrive on subscription
            await c.until(lambda: {3, 4, 5} <= {d[0] for d in c.data})
            await asyncio.sleep(0.2)  # the subscription is in place server-side
            view.publish("/quad/odom", serialize_message(odom), 5_250_000_000)
            view.publish_pose(5_250_000_000, (1.0, -2.0, 3.0), q)
            view.publish_reference(5_250_000_000, Reference((1.0, -2.0, 3.1), (0, 0, 0),
                                                            (0, 0, 0), yaw_rad=0.5))
            view.publish("/quad/mass_estimate", b"\x00\x01\x00\x00" + bytes(8), 1)  # no sub
            view.set_time(5_250_000_000)
            await c.until(lambda: {1, 2, 8} <= {d[0] for d in c.data} and len(c.times) >= 2)
            return c

    c = asyncio.run(asyncio.wait_for(session(), 30))
    assert c.times[:2] == [5_000_000_000, 5_250_000_000]
    # every contract topic advertised, CDR with its ros2msg schema (as in MCAP bags)
    for name, type_name, _ in itf.TOPICS:
        ch = c.channels[itf.resolve("/quad", name)]
        assert ch["encoding"] == "cdr" and ch["schemaEncoding"] == "ros2msg"
        assert ch["schemaName"] == type_name
        assert ch["schema"] == get_message_definition(type_name).text
    assert c.channels["/tf"]["schemaName"] == "tf2_msgs/msg/TFMessage"
    assert c.channels["/tf"]["schema"] == tf_schema_text()
    data = {sub: (t, payload) for sub, t, payload in c.data}
    assert 6 not in data and all(s in (1, 2, 3, 4, 5, 8) for s, _, _ in c.data)
    from nav_msgs.msg import Path
    (ref_pose,) = deserialize_message(data[8][1], Path).poses
    assert ref_pose.header.frame_id == "world" and ref_pose.pose.position.z == 3.1
    assert ref_pose.pose.orientation.z == pytest.approx(quaternion_from_euler(0, 0, 0.5)[3])
    # odom: the bytes published, decoded equal
    t, payload = data[1]
    assert t == 5_250_000_000 and deserialize_message(payload, Odometry) == odom
    assert deserialize_message(data[4][1], String) == event
    # /tf and /tf_static decoded from the served schema alone (mcap_ros2, as Foxglove does)
    from mcap_ros2._dynamic import generate_dynamic
    decode = generate_dynamic("tf2_msgs/msg/TFMessage", c.channels["/tf"]["schema"])[
        "tf2_msgs/msg/TFMessage"]
    (tr,) = decode(data[2][1]).transforms
    assert tr.header.frame_id == "world" and tr.child_frame_id == "quad/base_link"
    assert (tr.header.stamp.sec, tr.header.stamp.nanosec) == (5, 250_000_000)
    assert (tr.transform.translation.x, tr.transform.translation.z) == (1.0, 3.0)
    r = tr.transform.rotation
    assert (r.w, r.x, r.y, r.z) == pytest.approx(q)
    static = decode(data[3][1]).transforms
    assert [s.child_frame_id for s in static] == [f"quad/rotor_{i}" for i in (1, 2, 3, 4)]
    assert static[0].transform.translation.x == pytest.approx(0.3)
    from visualization_msgs.msg import MarkerArray
    markers = deserialize_message(data[5][1], MarkerArray).markers
    assert {m.header.frame_id for m in markers} == {"quad/base_link"}


def test_two_clients_and_a_late_one_get_the_latched_static_frames(view):
    view.add_vehicle("/quad2")
    view.add_channel("/quad2/tracking_error", "geometry_msgs/msg/Vector3Stamped")

    async def one_client():
        async with websockets.connect(view.url(), subprotocols=[SUBPROTOCOL]) as ws:
            c = Client(ws)
            await c.until(lambda: "/tf_static" in c.channels)
            await c.subscribe([(7, "/tf_static")])
            await c.until(lambda: c.data)
            return c.data[0]

    async def both():
        return await asyncio.gather(one_client(), one_client())

    first, second = asyncio.run(asyncio.wait_for(both(), 30))
    assert first[0] == second[0] == 7 and first[2] == second[2]
    late = asyncio.run(asyncio.wait_for(one_client(), 30))
    assert late[2] == first[2]
    v = Vector3Stamped()
    view.publish("/quad2/tracking_error", serialize_message(v), 0)  # nobody subscribed: fine


def test_publish_pose_needs_a_vehicle(view):
    with pytest.raises(RuntimeError, match="add_vehicle"):
        view.publish_pose(0, (0, 0, 0), (1, 0, 0, 0))
    with pytest.raises(RuntimeError, match="add_vehicle"):
        view.publish_reference(0, Reference((0, 0, 0), (0, 0, 0), (0, 0, 0)))
    view.publish("/not/added", b"", 0)  # ignored
    view.close()
    view.close()  # idempotent


# ---- the layout ------------------------------------------------------------------------------

def _field_types(type_name):
    """{field: type} of a message type, from its installed definition."""
    from quad_sitl.bag.msgdefs import MessageDefinitionSource, normalize_type_name, parse_msg_fields
    src = MessageDefinitionSource()
    pkg, _ = normalize_type_name(type_name)
    return {f.name: f for f in parse_msg_fields(src.msg_text(type_name), pkg) if not f.is_constant}


def _resolve_path(path, types):
    topic, _, fields = path.partition(".")
    type_name = types[topic]
    for name in filter(None, fields.split(".")):
        f = _field_types(type_name)[name]  # KeyError: no such field
        type_name = f.type_name
    return type_name


def test_shipped_layout_is_the_generated_one():
    from pathlib import Path

    from quad_sitl.foxglove_view import LAYOUT_PATH, foxglove_layout
    shipped = json.loads((Path(__file__).resolve().parents[1] / LAYOUT_PATH).read_text())
    assert shipped == foxglove_layout("/quad")


def test_layout_reads_contract_topics_and_fields_that_exist():
    from quad_sitl.foxglove_view import foxglove_layout, layout_paths
    layout = foxglove_layout("/quad")
    types = {itf.resolve("/quad", n): t for n, t, _ in itf.TOPICS + itf.OPTIONAL_TOPICS}
    paths = layout_paths(layout)
    assert len(paths) >= 14
    for p in paths:
        leaf = _resolve_path(p, types)
        if "." in p:
            assert leaf in ("float64", "string"), p  # a plottable / showable value
    three_d = layout["configById"]["3D!vehicle"]
    assert three_d["fixedFrame"] == "world" and three_d["followTf"] == "quad/base_link"
    assert set(three_d["topics"]) <= set(types)
    assert {"/quad/vehicle_marker", "/quad/path", "/quad/reference_path"} <= set(three_d["topics"])
    # the plots: tracking errors, true vs estimated mass, ESO estimates, thrust, torques, events
    plotted = " ".join(paths)
    for needle in ("/quad/tracking_error.vector.x", "/quad/payload/mass.data",
                   "/quad/mass_estimate.data", "/quad/adrc/disturbance_estimate.vector.z",
                   "/quad/wrench_applied.wrench.force.z", "/quad/wrench_applied.wrench.torque.y",
                   "/quad/payload/event.data"):
        assert needle in plotted
    # every panel of configById is placed in the mosaic, and only those
    placed = []

    def walk(node):
        if isinstance(node, str):
            placed.append(node)
        else:
            walk(node["first"])
            walk(node["second"])

    walk(layout["layout"])
    assert sorted(placed) == sorted(layout["configById"])


def test_layout_opens_the_recorded_reference_bag():
    """The plotted topics are in a bag `quad-sitl run --record` wrote, with the same types."""
    from pathlib import Path

    from quad_sitl.bag.reader import BagReader
    from quad_sitl.foxglove_view import foxglove_layout, layout_paths
    bag = Path(__file__).resolve().parents[1] / "bags/reference/paper-35s"
    with BagReader(bag) as b:
        in_bag = {t.name: t.type for t in b.topics}
    for p in layout_paths(foxglove_layout("/quad")):
        _resolve_path(p, in_bag)  # the topic is recorded and the field path exists in its type
    assert "/quad/odom" in in_bag  # the 3-D panel's pose, without /tf


# ---- a tiny demo: a ROS listener feeds the view (what `quad-sitl run --foxglove` will do) -----

def test_demo_a_ros_listener_feeds_the_view(view):
    import threading
    import time

    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from quad_common.ros.convert import peek_stamp_ns
    from quad_sitl.testing import private_domain_id

    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=private_domain_id())
    talker = rclpy.create_node("fg_demo_talker", context=ctx)
    listener = rclpy.create_node("fg_demo_listener", context=ctx)
    topic = "/quad/odom"
    view.add_channel(topic, "nav_msgs/msg/Odometry")

    def on_odom(data):  # raw CDR, as the launcher's listener receives it
        t_ns = peek_stamp_ns(data)
        view.publish(topic, data, t_ns)
        view.set_time(t_ns)

    listener.create_subscription(Odometry, topic, on_odom, itf.CONTROL_QOS, raw=True)
    pub = talker.create_publisher(Odometry, topic, itf.CONTROL_QOS)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(talker)
    ex.add_node(listener)
    stop = threading.Event()
    def spin():
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.05)

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    sent = [_odom(1_000_000_000 + 2_000_000 * k) for k in range(5)]
    try:
        deadline = time.monotonic() + 10
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.05)

        async def session():
            async with websockets.connect(view.url(), subprotocols=[SUBPROTOCOL]) as ws:
                c = Client(ws)
                await c.until(lambda: topic in c.channels)
                await c.subscribe([(1, topic)])
                await asyncio.sleep(0.2)
                for m in sent:
                    pub.publish(m)
                await c.until(lambda: len(c.data) == len(sent) and len(c.times) >= len(sent))
                return c

        c = asyncio.run(asyncio.wait_for(session(), 30))
    finally:
        stop.set()
        spinner.join(5)
        ex.shutdown()
        talker.destroy_node()
        listener.destroy_node()
        rclpy.try_shutdown(context=ctx)
    assert [deserialize_message(p, Odometry) for _, _, p in c.data] == sent
    assert [t for _, t, _ in c.data] == [1_000_000_000 + 2_000_000 * k for k in range(5)]
    assert c.times[-1] == 1_008_000_000


def test_tf_schema_text_without_tf2_msgs_is_the_same(monkeypatch):
    import os
    ok, reason = tf.tf_available()  # compares with the built tf2_msgs: required on CI
    if not ok:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"CI: the tf2_msgs build is missing: {reason}")
        pytest.skip(reason)
    from quad_sitl.bag import msgdefs
    real = tf_schema_text()
    assert real == get_message_definition(tf.TF_TYPE).text
    orig = msgdefs.get_message_definition

    def no_tf2(type_name):
        if type_name.startswith("tf2_msgs"):
            raise msgdefs.BagError("unknown message type")
        return orig(type_name)

    monkeypatch.setattr(msgdefs, "get_message_definition", no_tf2)
    assert tf_schema_text() == real


@pytest.mark.graph
def test_run_foxglove_serves_the_flight_live(tmp_path):
    """``quad-sitl run --foxglove PORT --record BAG``: a client connects while the graph flies,
    gets the contract's channels and sim time, subscribes to odom and /tf, and the odometry it
    decodes is byte for byte the one recorded in the bag at the same stamp."""
    import os
    import socket
    import subprocess
    import sys

    from quad_sitl.bag import BagReader

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    bag = tmp_path / "live"
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "quad_sitl", "run", "paper", "--duration", "12", "--quiet",
         "--foxglove", str(port), "--record", str(bag), "--no-report"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)

    async def session():
        for _ in range(600):  # the server starts with the launcher
            try:
                ws = await websockets.connect(f"ws://127.0.0.1:{port}",
                                              subprotocols=[SUBPROTOCOL])
                break
            except OSError:
                await asyncio.sleep(0.1)
        else:
            raise AssertionError("no Foxglove server came up")
        async with ws:
            c = Client(ws)
            await c.until(lambda: "/quad/odom" in c.channels and "/tf" in c.channels, 30)
            await c.subscribe([(1, "/quad/odom"), (2, "/tf")])
            await c.until(lambda: sum(1 for d in c.data if d[0] == 1) >= 50
                          and any(d[0] == 2 for d in c.data) and c.times, 60)
            return c

    try:
        c = asyncio.run(session())
        out, _ = proc.communicate(timeout=180)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, out
    assert "Foxglove: open a connection to ws://127.0.0.1" in out
    assert c.server_info["name"] and max(c.times) > 0
    odom = [d for d in c.data if d[0] == 1]
    recorded = {}
    for m in BagReader(bag).messages(["/quad/odom"]):
        recorded.setdefault(m.log_time_ns, m.data)
    live = deserialize_message(odom[-1][2], Odometry)
    t = live.header.stamp.sec * 1_000_000_000 + live.header.stamp.nanosec
    assert bytes(recorded[t]) == odom[-1][2]
    tf_msg = next(d for d in c.data if d[0] == 2)[2]
    assert b"quad/base_link" in tf_msg
