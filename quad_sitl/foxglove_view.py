"""A live view of a flight in Foxglove: a Foxglove WebSocket server (the ``foxglove-sdk``
package, MIT) that serves ROS topics as they arrive.

Every channel carries ROS 2 CDR (message encoding ``cdr``) with its ``ros2msg`` schema, the
text rosbag2 stores in MCAP bags (:mod:`quad_sitl.bag.msgdefs`), so Foxglove decodes the bytes
the listener received unchanged and a panel set up on a recorded bag shows the live flight too
(config/foxglove/quad_sitl.json). The server has the Time capability: :meth:`FoxgloveView.
set_time` broadcasts sim time, so panels follow the simulation in lockstep.

    view = FoxgloveView(port=8765)                    # ws://127.0.0.1:8765
    view.add_channel("/quad/odom", "nav_msgs/msg/Odometry")
    view.publish("/quad/odom", cdr_bytes, t_ns)       # as received (raw subscription)
    view.set_time(t_ns)                               # /clock
    view.add_vehicle("/quad")                         # /tf, /tf_static, marker, path
    view.publish_pose(t_ns, pos, quat)                # world -> quad/base_link, flown path
    view.publish_reference(t_ns, ref)                 # the reference path
    view.close()

Topics of transient-local QoS (payload events, /tf_static, the marker) are latched: a client
that subscribes later still gets their last messages, as from a ROS 2 transient-local writer.
"""

from __future__ import annotations

import threading

from quad_common.ros import interface as itf
from quad_common.ros import tf

FOXGLOVE_MISSING = ("the Foxglove live view needs the foxglove-sdk package: "
                    "pip install foxglove-sdk (or: pip install 'quad_control[foxglove]')")
DEFAULT_PORT = 8765


def tf_schema_text() -> str:
    """The ``ros2msg`` schema text of TFMessage as rosbag2 writes it (quad_sitl.bag.msgdefs):
    from the installed tf2_msgs, else composed from :data:`quad_common.ros.tf.TF_MSG_TEXT` and
    geometry_msgs' own definitions (the same text: TFMessage's one dependency is
    TransformStamped)."""
    from quad_sitl.bag.msgdefs import SCHEMA_SEPARATOR, BagError, get_message_definition
    try:
        return get_message_definition(tf.TF_TYPE).text
    except BagError:
        dep = get_message_definition("geometry_msgs/msg/TransformStamped").text
        return f"{tf.TF_MSG_TEXT}\n{SCHEMA_SEPARATOR}\nMSG: geometry_msgs/TransformStamped\n{dep}"


class FoxgloveMissing(RuntimeError):
    """foxglove-sdk is not installed (the message says how to get it)."""


def _import_foxglove():
    try:
        import foxglove
        import foxglove.websocket
        from foxglove.websocket import Capability
    except ImportError:
        raise FoxgloveMissing(FOXGLOVE_MISSING) from None
    return foxglove, Capability


def _latched_by_contract():
    from rclpy.qos import DurabilityPolicy
    return {name for name, _, qos in itf.TOPICS + itf.OPTIONAL_TOPICS
            if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL}


class FoxgloveView:
    """The server. ``port=0`` picks a free port (:attr:`port` tells which)."""

    def __init__(self, port: int = DEFAULT_PORT, host: str = "127.0.0.1",
                 name: str = "quad_sitl"):
        foxglove, capability = _import_foxglove()
        self._fg = foxglove
        self._context = foxglove.Context()  # ours alone: no other logger's channels
        self._channels: dict[str, object] = {}
        self._latched: dict[str, tuple[bytes, int] | None] = {}
        self._lock = threading.Lock()
        self._latched_names = _latched_by_contract()
        self._vehicle = None
        view = self

        class Listener(foxglove.websocket.ServerListener):  # the other callbacks: no-ops
            def on_subscribe(self, client, channel):
                view._resend_latched(client, channel)

        self._server = foxglove.start_server(
            name=name, host=host, port=port, capabilities=[capability.Time],
            supported_encodings=["cdr"], server_listener=Listener(), context=self._context)

    # ---- channels ----------------------------------------------------------------------

    @property
    def port(self) -> int:
        return self._server.port

    def url(self) -> str:
        return f"ws://127.0.0.1:{self.port}"

    def topics(self) -> list[str]:
        return list(self._channels)

    def add_channel(self, topic: str, type_name: str, latched: bool | None = None,
                    schema_text: str | None = None) -> None:
        """Advertise ``topic`` (absolute name) of ROS type ``pkg/msg/Name``. ``latched``
        (default: the contract's transient-local topics) re-sends the last message to a client
        that subscribes later. Raises :class:`quad_sitl.bag.msgdefs.BagError` for a type whose
        definition is not installed."""
        from quad_sitl.bag.msgdefs import get_message_definition
        if topic in self._channels:
            return
        if schema_text is None:
            schema_text = (tf_schema_text() if type_name == tf.TF_TYPE
                           else get_message_definition(type_name).text)
        schema = self._fg.Schema(name=type_name, encoding="ros2msg",
                                 data=schema_text.encode("utf-8"))
        channel = self._fg.Channel(topic, schema=schema, message_encoding="cdr",
                                   context=self._context)
        if latched is None:  # a contract topic of transient-local QoS, in any namespace
            latched = any(topic == n or topic.endswith("/" + n.lstrip("/"))
                          for n in self._latched_names)
        with self._lock:
            self._channels[topic] = channel
            if latched:
                self._latched[topic] = None

    def add_contract(self, namespace: str = "/quad", optional: bool = True) -> None:
        """Every topic of the contract (:data:`interface.TOPICS`, and with ``optional`` the
        visualization outputs :data:`interface.OPTIONAL_TOPICS`), resolved in ``namespace``."""
        for name, type_name, _ in itf.TOPICS + (itf.OPTIONAL_TOPICS if optional else ()):
            self.add_channel(itf.resolve(namespace, name), type_name,
                             latched=name in self._latched_names)

    def publish(self, topic: str, cdr_bytes: bytes, t_ns: int) -> None:
        """One message of ``topic`` (serialized ROS 2 CDR), logged at ``t_ns`` (its stamp or
        the sim time it arrived at). A topic not added is ignored."""
        channel = self._channels.get(topic)
        if channel is None:
            return
        data = bytes(cdr_bytes)
        if topic in self._latched:
            with self._lock:
                self._latched[topic] = (data, int(t_ns))
        channel.log(data, log_time=int(t_ns))

    def set_time(self, t_ns: int) -> None:
        """Broadcast the current (sim) time to every client (the Time capability)."""
        self._server.broadcast_time(int(t_ns))

    def _resend_latched(self, client, channel) -> None:
        topic = channel.topic
        with self._lock:
            last = self._latched.get(topic)
            ch = self._channels.get(topic)
        if last is not None and ch is not None:
            ch.log(last[0], log_time=last[1], sink_id=client.id)

    # ---- the vehicle's frames, path and marker -------------------------------------------

    def add_vehicle(self, namespace: str = "/quad", geometry: tf.VehicleGeometry | None = None,
                    path_period_s: float = 0.5) -> None:
        """Advertise and fill what the 3-D panel shows from the odometry alone: ``/tf``
        (``world -> <ns>/base_link``, by :meth:`publish_pose`), ``/tf_static`` (the rotor
        frames), ``<ns>/vehicle_marker`` and ``<ns>/path`` (the flown path). Needs no
        tf2_msgs: /tf is encoded here (:func:`quad_common.ros.tf.tf_cdr`)."""
        from rclpy.serialization import serialize_message
        g = geometry or tf.VehicleGeometry.from_yaml()
        marker_topic = itf.resolve(namespace, itf.VEHICLE_MARKER)
        path_topic = itf.resolve(namespace, itf.PATH)
        self.add_channel(itf.TF, tf.TF_TYPE)
        self.add_channel(itf.TF_STATIC, tf.TF_TYPE, latched=True)
        self.add_channel(marker_topic, "visualization_msgs/msg/MarkerArray", latched=True)
        self.add_channel(path_topic, "nav_msgs/msg/Path")
        self.add_channel(itf.resolve(namespace, itf.REFERENCE_PATH), "nav_msgs/msg/Path")
        static = [(0, tf.frame(namespace), tf.rotor_frame(namespace, i + 1), off,
                   (1.0, 0.0, 0.0, 0.0)) for i, off in enumerate(tf.rotor_offsets(g.arm_length_m))]
        self.publish(itf.TF_STATIC, tf.tf_cdr(static), 0)
        self.publish(marker_topic, serialize_message(tf.vehicle_markers(0, namespace, g)), 0)
        self._vehicle = (namespace, path_topic, tf.PathTrail(), int(path_period_s * 1e9), [None])
        self._reference = (itf.resolve(namespace, itf.REFERENCE_PATH), tf.PathTrail(),
                           int(path_period_s * 1e9), [None])

    def publish_pose(self, t_ns: int, pos, quat) -> None:
        """The vehicle of :meth:`add_vehicle` at ``t_ns``: position (m, world), attitude (w, x,
        y, z): ``/tf`` now, the flown path every ``path_period_s``."""
        if self._vehicle is None:
            raise RuntimeError("publish_pose before add_vehicle")
        namespace, path_topic, trail, period_ns, next_ns = self._vehicle
        self.publish(itf.TF, tf.tf_cdr([(t_ns, tf.WORLD, tf.frame(namespace), pos, quat)]), t_ns)
        trail.add(t_ns, pos, quat)
        if next_ns[0] is None or t_ns >= next_ns[0]:
            from rclpy.serialization import serialize_message
            next_ns[0] = int(t_ns) + period_ns
            self.publish(path_topic, serialize_message(trail.message(t_ns)), t_ns)

    def publish_reference(self, t_ns: int, ref) -> None:
        """A reference (:class:`quad_common.reference.Reference`) of the vehicle of
        :meth:`add_vehicle` at ``t_ns``: ``<ns>/reference_path`` every ``path_period_s``."""
        if self._vehicle is None:
            raise RuntimeError("publish_reference before add_vehicle")
        topic, trail, period_ns, next_ns = self._reference
        trail.add(t_ns, *tf.reference_pose(ref))
        if next_ns[0] is None or t_ns >= next_ns[0]:
            from rclpy.serialization import serialize_message
            next_ns[0] = int(t_ns) + period_ns
            self.publish(topic, serialize_message(trail.message(t_ns)), t_ns)

    def close(self) -> None:
        """Stop the server and close every channel (idempotent)."""
        server, self._server = getattr(self, "_server", None), None
        if server is not None:
            server.stop()
        for channel in self._channels.values():
            channel.close()
        self._channels.clear()

    def __enter__(self) -> FoxgloveView:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# ---- the layout (config/foxglove/quad_sitl.json) ---------------------------------------------

LAYOUT_PATH = "config/foxglove/quad_sitl.json"
_COLORS = ("#e6194b", "#3cb44b", "#4363d8")


def _plot(title, series, y_label):
    return {"title": title, "paths": [
        {"value": value, "enabled": True, "label": label,
         **({"color": color} if color else {})} for value, label, color in series],
        "showXAxisLabels": True, "showYAxisLabels": True, "showLegend": True,
        "legendDisplay": "floating", "isSynced": True, "xAxisVal": "timestamp",
        "sidebarDimension": 240, "yAxisLabel": y_label}


def _xyz(topic, field, names, unit):
    return [(f"{topic}.{field}.{axis}", f"{name} ({unit})", color)
            for axis, name, color in zip("xyz", names, _COLORS)]


def foxglove_layout(namespace: str = "/quad") -> dict:
    """The Foxglove layout of a flight (the app's layout file: Layouts -> Import from file):
    a 3-D panel (fixed frame ``world``, following ``<ns>/base_link``: vehicle marker, flown and
    reference path, tf frames, and the odometry pose, which recorded bags carry even without
    /tf), plots of the tracking error, true vs estimated mass, the ESO and ASMC disturbance
    estimates, thrust and torques, and the payload events. Message paths use the message
    receive time: sim time live (:meth:`FoxgloveView.publish`) and in lockstep bags."""
    def t(name):
        return itf.resolve(namespace, name)

    base = tf.frame(namespace)
    three_d = {
        "cameraState": {"distance": 8.0, "perspective": True, "phi": 60.0, "thetaOffset": 45.0,
                        "target": [0, 0, 0], "targetOffset": [0, 0, 0],
                        "targetOrientation": [0, 0, 0, 1], "fovy": 45.0, "near": 0.01,
                        "far": 5000.0},
        "followMode": "follow-position", "followTf": base, "fixedFrame": tf.WORLD,
        "scene": {"enableStats": False, "transforms": {"showLabel": True, "axisScale": 0.5}},
        "transforms": {f"frame:{tf.WORLD}": {"visible": True},
                       f"frame:{base}": {"visible": True}},
        "topics": {
            t(itf.VEHICLE_MARKER): {"visible": True},
            t(itf.PATH): {"visible": True, "lineWidth": 0.03, "gradient": ["#3cb44bff",
                                                                            "#3cb44bff"]},
            t(itf.REFERENCE_PATH): {"visible": True, "lineWidth": 0.02,
                                    "gradient": ["#f58231ff", "#f58231ff"]},
            t(itf.ODOM): {"visible": True, "type": "arrow", "arrowScale": [0.4, 0.06, 0.06],
                          "color": "#4363d8ff", "showCovariance": False},
            t(itf.GROUND_TRUTH): {"visible": False},
        },
        "layers": {"grid": {"visible": True, "frameId": tf.WORLD, "layerId": "foxglove.Grid",
                            "size": 10, "divisions": 10, "lineWidth": 1, "color": "#248eff",
                            "position": [0, 0, 0], "rotation": [0, 0, 0], "order": 1}},
        "publish": {"type": "point", "poseTopic": "/move_base_simple/goal",
                    "pointTopic": "/clicked_point", "poseEstimateTopic": "/initialpose"},
        "imageMode": {},
    }
    configs = {
        "3D!vehicle": three_d,
        "Plot!tracking_error": _plot(
            "Tracking error e = xi - xi_d (world)",
            _xyz(t(itf.TRACKING_ERROR), "vector", ("e_x", "e_y", "e_z"), "m"), "m"),
        "Plot!mass": _plot("Mass: true vs estimated", [
            (f"{t(itf.PAYLOAD_MASS)}.data", "true m (kg)", "#000000"),
            (f"{t(itf.MASS_ESTIMATE)}.data", "estimated m^ (kg)", "#e6194b")], "kg"),
        "Plot!eso": _plot("ADRC ESO disturbance estimate z3",
                          _xyz(t(itf.ESO_DISTURBANCE), "vector", ("phi", "theta", "psi"),
                               "rad/s^2"), "rad/s^2"),
        "Plot!asmc_disturbance": _plot(
            "ASMC disturbance estimate Delta1^ (world)",
            _xyz(t(itf.FORCE_DISTURBANCE_ESTIMATE), "vector", ("x", "y", "z"), "N"), "N"),
        "Plot!thrust": _plot("Thrust", [
            (f"{t(itf.WRENCH_APPLIED)}.wrench.force.z", "applied T (N)", "#000000"),
            (f"{t(itf.THRUST_SETPOINT)}.vector.z", "setpoint T_d (N)", "#e6194b")], "N"),
        "Plot!torques": _plot("Torques (applied, body)",
                              _xyz(t(itf.WRENCH_APPLIED), "wrench.torque",
                                   ("tau_x", "tau_y", "tau_z"), "N m"), "N m"),
        "StateTransitions!payload": {
            "title": "Payload events",
            "paths": [{"value": f"{t(itf.PAYLOAD_EVENT)}.data", "timestampMethod":
                       "receiveTime", "label": "payload/event"}],
            "isSynced": True, "showPoints": True},
        "RawMessages!payload": {"topicPath": t(itf.PAYLOAD_EVENT), "diffEnabled": False,
                                "diffMethod": "custom", "diffTopicPath": "",
                                "showFullMessageForDiff": False, "expansion": "all"},
    }

    def split(direction, first, second, pct=50):
        return {"direction": direction, "first": first, "second": second,
                "splitPercentage": pct}

    layout = split(
        "row",
        split("column", "3D!vehicle",
              split("row", "StateTransitions!payload", "RawMessages!payload", 65), 72),
        split("column",
              split("column", "Plot!tracking_error", "Plot!mass"),
              split("column", split("column", "Plot!eso", "Plot!asmc_disturbance"),
                    split("column", "Plot!thrust", "Plot!torques"))),
        55)
    return {"configById": configs, "globalVariables": {}, "userNodes": {},
            "playbackConfig": {"speed": 1.0}, "layout": layout}


def layout_paths(layout: dict) -> list[str]:
    """Every message path (``/topic.field.sub``) the layout's panels read."""
    out = []
    for config in layout["configById"].values():
        out += [p["value"] for p in config.get("paths", [])]
        if "topicPath" in config:
            out.append(config["topicPath"])
    return out


def write_layout(path=None, namespace: str = "/quad") -> str:
    """Write :func:`foxglove_layout` as JSON (default: the repo's config/foxglove/
    quad_sitl.json); returns the path."""
    import json
    from pathlib import Path
    path = Path(path) if path else Path(__file__).resolve().parents[1] / LAYOUT_PATH
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(foxglove_layout(namespace), indent=2) + "\n", encoding="utf-8")
    return str(path)
