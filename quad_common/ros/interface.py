"""The topic contract, in code. docs/interfaces.md is the same table with the reasons.

Names are relative (resolved in the vehicle's namespace, default /quad) except /clock and
/diagnostics, which are global by ROS convention.
"""

from __future__ import annotations

import os

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

WORLD_FRAME = "world"  #: ENU (REP 103)
BODY_FRAME = "base_link"  #: FLU (REP 103)

CLOCK = "/clock"
DIAGNOSTICS = "/diagnostics"
ODOM = "odom"
#: ``odom`` at the outer-loop ticks only (the same messages, every 5th at 500/100 Hz): what the
#: ASMC reads in lockstep when the vehicle offers it (docs/interfaces.md, "odom_outer")
ODOM_OUTER = "odom_outer"
GROUND_TRUTH = "ground_truth/odom"
REFERENCE = "reference"
ATTITUDE_SETPOINT = "attitude_setpoint"
THRUST_SETPOINT = "thrust_setpoint"
WRENCH_CMD = "wrench_cmd"
WRENCH_APPLIED = "wrench_applied"
MASS_ESTIMATE = "mass_estimate"
INERTIA_ESTIMATE = "inertia_estimate"
PAYLOAD_MASS = "payload/mass"
PAYLOAD_INERTIA = "payload/inertia"
PAYLOAD_EVENT = "payload/event"
#: input of the simulator only (std_msgs/Float64, kg; reliable, volatile): not in TOPICS, which
#: lists what the graph publishes (the listener waits for a publisher of each)
PAYLOAD_COMMAND = "payload/command"
#: Visualization (quad_common.ros.tf), optional vehicle outputs (:data:`OPTIONAL_TOPICS`): tf
#: is global by ROS convention, its frames carry the namespace (``quad/base_link``)
TF = "/tf"
TF_STATIC = "/tf_static"
PATH = "path"
REFERENCE_PATH = "reference_path"
VEHICLE_MARKER = "vehicle_marker"
SLIDING_SURFACE = "asmc/sliding_surface"
FORCE_DISTURBANCE_ESTIMATE = "asmc/disturbance_estimate"
TRACKING_ERROR = "tracking_error"
ESO_DISTURBANCE = "adrc/disturbance_estimate"
RATE_SETPOINT = "adrc/euler_rate_setpoint"

def qos(depth: int, *, reliable: bool = True, transient_local: bool = False) -> QoSProfile:
    """A keep-last ``depth`` profile, reliable or best effort, volatile or transient-local: the
    one shape of every profile of the contract."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=(ReliabilityPolicy.RELIABLE if reliable
                                   else ReliabilityPolicy.BEST_EFFORT),
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if transient_local
                                  else DurabilityPolicy.VOLATILE))


#: Streams on the control path: reliable, keep last 5000. In lockstep nothing may be lost; the deep
#: history lets a recorder that falls behind by up to 5000 messages (10 s of odometry) catch up
#: without a loss (a reliable KEEP_LAST writer overwrites what a slow reader has not acknowledged).
CONTROL_QOS = qos(5000)
#: Telemetry for plots and tests: reliable, deeper queue so a busy subscriber does not lose any.
TELEMETRY_QOS = qos(5000)
#: Payload events: reliable and transient-local, so a late subscriber still sees what happened.
EVENT_QOS = qos(20, transient_local=True)
#: /clock: reliable, keep last 5000.
CLOCK_QOS = qos(5000)
#: The same streams in realtime mode: best effort, keep last 1. A realtime loop wants the latest
#: sample, not every one: a reliable reader holds back everything after a lost packet until the
#: writer's next heartbeat brings the repair (docs/performance.md has the stalls measured across
#: a lossy link); a best-effort reader just takes the next sample, one inner tick later. A lost
#: odom or wrench costs one inner tick, counted on /diagnostics (quad_common.ros.loss).
REALTIME_CONTROL_QOS = qos(1, reliable=False)
#: What a recorder (the launcher's listener) subscribes the realtime control streams with: best
#: effort (a reliable reader does not match a best-effort writer), a deep queue so that a busy
#: listener does not overwrite what it has not read.
REALTIME_LISTENER_QOS = qos(5000, reliable=False)
#: /tf as tf2_ros's TransformBroadcaster offers it (reliable, volatile, keep last 100).
TF_QOS = qos(100)
#: /tf_static as tf2_ros's StaticTransformBroadcaster offers it: transient local, keep last 1
#: (one message carries every static frame of the publisher), so a late subscriber gets it.
TF_STATIC_QOS = qos(1, transient_local=True)
#: The vehicle marker: published once, transient local, for a late RViz / Foxglove.
MARKER_QOS = qos(1, transient_local=True)
#: Topics whose QoS depends on the mode (:func:`control_qos`).
CONTROL_STREAMS = (ODOM, ODOM_OUTER, REFERENCE, ATTITUDE_SETPOINT, THRUST_SETPOINT, WRENCH_CMD)


def realtime_reliable() -> bool:
    """``QUAD_REALTIME_QOS=reliable``: realtime streams keep the lockstep profile (reliable, keep
    last 5000). A measurement switch, to show what the default costs; not for flying."""
    return os.environ.get("QUAD_REALTIME_QOS", "").strip().lower() == "reliable"


def control_qos(mode: str) -> QoSProfile:
    """QoS of the control streams (:data:`CONTROL_STREAMS`) for a node in ``mode``: lockstep
    reliable and deep (nothing may be lost), realtime best effort, keep last 1."""
    if mode == "lockstep" or realtime_reliable():
        return CONTROL_QOS
    return REALTIME_CONTROL_QOS

#: (relative name, type string, QoS) of every topic of the contract, for tools and tests.
TOPICS = (
    (CLOCK, "rosgraph_msgs/msg/Clock", CLOCK_QOS),
    (ODOM, "nav_msgs/msg/Odometry", CONTROL_QOS),
    (ODOM_OUTER, "nav_msgs/msg/Odometry", CONTROL_QOS),
    (GROUND_TRUTH, "nav_msgs/msg/Odometry", TELEMETRY_QOS),
    (REFERENCE, "trajectory_msgs/msg/MultiDOFJointTrajectory", CONTROL_QOS),
    (ATTITUDE_SETPOINT, "geometry_msgs/msg/QuaternionStamped", CONTROL_QOS),
    (THRUST_SETPOINT, "geometry_msgs/msg/Vector3Stamped", CONTROL_QOS),
    (WRENCH_CMD, "geometry_msgs/msg/WrenchStamped", CONTROL_QOS),
    (WRENCH_APPLIED, "geometry_msgs/msg/WrenchStamped", TELEMETRY_QOS),
    (MASS_ESTIMATE, "std_msgs/msg/Float64", TELEMETRY_QOS),
    (INERTIA_ESTIMATE, "geometry_msgs/msg/InertiaStamped", TELEMETRY_QOS),
    (PAYLOAD_MASS, "std_msgs/msg/Float64", TELEMETRY_QOS),
    (PAYLOAD_INERTIA, "geometry_msgs/msg/InertiaStamped", TELEMETRY_QOS),
    (PAYLOAD_EVENT, "std_msgs/msg/String", EVENT_QOS),
    (PAYLOAD_COMMAND, "std_msgs/msg/Float64", CONTROL_QOS),
    (SLIDING_SURFACE, "geometry_msgs/msg/Vector3Stamped", TELEMETRY_QOS),
    (FORCE_DISTURBANCE_ESTIMATE, "geometry_msgs/msg/Vector3Stamped", TELEMETRY_QOS),
    (TRACKING_ERROR, "geometry_msgs/msg/Vector3Stamped", TELEMETRY_QOS),
    (ESO_DISTURBANCE, "geometry_msgs/msg/Vector3Stamped", TELEMETRY_QOS),
    (RATE_SETPOINT, "geometry_msgs/msg/Vector3Stamped", TELEMETRY_QOS),
    (DIAGNOSTICS, "diagnostic_msgs/msg/DiagnosticArray", TELEMETRY_QOS),
)


#: Optional vehicle outputs for RViz and Foxglove (quad_common.ros.tf.TfPublisher): a vehicle may
#: publish none of them (/tf and /tf_static need the built tf2_msgs, interfaces/tf2_msgs), so they
#: are not in :data:`TOPICS`, whose every topic a listener waits for. ``reference_path`` is
#: published by whoever holds the reference (not the vehicle).
OPTIONAL_TOPICS = (
    (TF, "tf2_msgs/msg/TFMessage", TF_QOS),
    (TF_STATIC, "tf2_msgs/msg/TFMessage", TF_STATIC_QOS),
    (PATH, "nav_msgs/msg/Path", TELEMETRY_QOS),
    (REFERENCE_PATH, "nav_msgs/msg/Path", TELEMETRY_QOS),
    (VEHICLE_MARKER, "visualization_msgs/msg/MarkerArray", MARKER_QOS),
)


#: The inner-loop-rate streams: what a listener that only computes results leaves out (it takes
#: the state from GROUND_TRUTH and the torques from WRENCH_APPLIED, both at the outer rate).
HIGH_RATE = (ODOM, WRENCH_CMD)  # (odom_outer: a copy of odom, not needed for the results)
#: What the launcher's results and plots are built from (quad_sitl.launch.monitor.build_trace,
#: event_times), plus the global topics: all a results-only listener subscribes to.
RESULTS = (CLOCK, DIAGNOSTICS, GROUND_TRUTH, REFERENCE, ATTITUDE_SETPOINT, THRUST_SETPOINT,
           WRENCH_APPLIED, INERTIA_ESTIMATE, PAYLOAD_INERTIA, PAYLOAD_EVENT, SLIDING_SURFACE,
           FORCE_DISTURBANCE_ESTIMATE, ESO_DISTURBANCE)


#: Topics of :data:`TOPICS` that only an operator or a test publishes, on demand (no node of the
#: graph does): a listener records them but does not wait for a publisher, and a run may carry
#: none.
INPUT_ONLY = (PAYLOAD_COMMAND,)


#: Of :data:`RESULTS`, what only the plots use (the trace's extra columns): a results-only
#: listener leaves these out unless it plots (``quad-sitl run --plot``). Each of them is three
#: more cross-CPU messages per outer tick from the pinned critical path (docs/performance.md).
PLOT_ONLY = (SLIDING_SURFACE, FORCE_DISTURBANCE_ESTIMATE, ESO_DISTURBANCE)


def topics(mode: str = "lockstep"):
    """:data:`TOPICS` with the QoS a listener (recorder) uses in ``mode``."""
    if mode == "lockstep" or realtime_reliable():
        return TOPICS
    return tuple((n, t, REALTIME_LISTENER_QOS if n in CONTROL_STREAMS else q)
                 for n, t, q in TOPICS)


def offered(mode: str = "lockstep"):
    """:data:`TOPICS` with the QoS their publishers offer in ``mode`` (what a bag records as
    ``offered_qos_profiles``, so that a player offers the same): the control streams in realtime
    as :func:`control_qos` gives them, the rest as in the contract."""
    return tuple((n, t, control_qos(mode) if n in CONTROL_STREAMS else q) for n, t, q in TOPICS)


def resolve(namespace: str, name: str) -> str:
    """Absolute topic name of a relative contract name in ``namespace``."""
    if name.startswith("/"):
        return name
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    return f"{ns}/{name}"
