"""The vehicle contract, in code: what a vehicle must and may publish and accept, per mode, with
the QoS the controllers really use. docs/interfaces.md ("Vehicle bridge") is the same table
with the reasons; ``test/test_contract.py`` fails when the two disagree.

The launcher waits for exactly the required part (:func:`required`) and refuses a vehicle whose
endpoint has the wrong type or a QoS the controllers cannot match (:func:`problems`, one line
naming the item); ``quad-sitl check-vehicle`` checks the same items the same way.
"""

from __future__ import annotations

from dataclasses import dataclass

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from quad_common.ros import interface as q

REQUIRED, OPTIONAL, FORBIDDEN = "required", "optional", "forbidden"
PUBLISHES, ACCEPTS = "publishes", "accepts"
MODES = ("lockstep", "realtime")
#: The command interfaces a vehicle may accept (the capability it declares): ``wrench`` (body
#: torques + collective thrust: ``wrench_cmd``, from the attitude controller) or ``attitude``
#: (an attitude + collective thrust, from the position controller: a vehicle with its own
#: attitude controller; the launcher then leaves the attitude controller out).
INTERFACES = ("wrench", "attitude")

#: The parameters the launcher gives every vehicle node (quad_sitl.launch.specs.node_specs). A
#: vehicle may not use them all (a bridge to a real vehicle has no ``duration_s``); one that
#: runs on quad_common.ros.runtime lists those it ignores in ``TOLERATED_PARAMETERS``, so that
#: the refusal of unknown parameter names (a typo) does not refuse them.
LAUNCHER_VEHICLE_PARAMETERS = ("scenario", "mode", "duration_s", "expected_odom_subscribers",
                               "expected_clock_subscribers", "step_timeout_s",
                               "applied_every_tick")


@dataclass(frozen=True)
class Item:
    """One topic of the vehicle's side of the contract."""

    name: str  #: relative to the vehicle namespace (``/clock``, ``/diagnostics``: global)
    type: str
    direction: str  #: PUBLISHES (the vehicle writes it) or ACCEPTS (the vehicle reads it)
    lockstep: str  #: REQUIRED, OPTIONAL or FORBIDDEN
    realtime: str
    qos: str  #: the profile of the controllers' (or tools') end: "control", "clock", ...
    peer: str  #: who is at the other end
    #: a scenario flag that makes an optional row required in lockstep (a controller's step
    #: then waits for it): ``use_applied_torque`` or ``feedforward_payload``
    when: str = ""
    #: the command interface (:data:`INTERFACES`) the row belongs to: for a vehicle that
    #: accepts another one it is optional (nothing of the graph uses it); "": every vehicle
    interface: str = ""

    def need(self, mode: str, flags=()) -> str:
        if self.interface and self.interface != accepts_of(flags):
            return OPTIONAL
        if mode == "lockstep" and self.when and self.when in flags:
            return REQUIRED
        return self.lockstep if mode == "lockstep" else self.realtime

    def lockstep_text(self) -> str:
        """The lockstep cell of the document's table."""
        return self.lockstep + (f" (required with `{self.when}`)" if self.when else "") \
            + self._interface_text()

    def realtime_text(self) -> str:
        """The realtime cell of the document's table."""
        return self.realtime + self._interface_text()

    def _interface_text(self) -> str:
        return f" ({self.interface}-level vehicles)" if self.interface else ""

    def peer_qos(self, mode: str) -> QoSProfile:
        """The QoS of the other end (the controllers' reader or writer) in ``mode``."""
        return profile(self.qos, mode)


def profile(name: str, mode: str) -> QoSProfile:
    """A named profile of docs/interfaces.md ("QoS, and why") in ``mode``."""
    if name == "control":
        return q.control_qos(mode)
    return {"clock": q.CLOCK_QOS, "telemetry": q.TELEMETRY_QOS, "event": q.EVENT_QOS,
            "command": q.CONTROL_QOS}[name]


#: The vehicle's side of the contract (docs/interfaces.md, "Vehicle bridge"). ``qos`` is the
#: profile the controllers (or the launcher's tools) use at the other end.
VEHICLE = (
    Item(q.ODOM, "nav_msgs/msg/Odometry", PUBLISHES, REQUIRED, REQUIRED, "control",
         "asmc_position_node, adrc_attitude_node"),
    Item(q.CLOCK, "rosgraph_msgs/msg/Clock", PUBLISHES, REQUIRED, FORBIDDEN, "clock",
         "every node (use_sim_time)"),
    Item(q.WRENCH_CMD, "geometry_msgs/msg/WrenchStamped", ACCEPTS, REQUIRED, REQUIRED,
         "control", "adrc_attitude_node", interface="wrench"),
    Item(q.ATTITUDE_SETPOINT, "geometry_msgs/msg/QuaternionStamped", ACCEPTS, REQUIRED,
         REQUIRED, "control", "asmc_position_node", interface="attitude"),
    Item(q.THRUST_SETPOINT, "geometry_msgs/msg/Vector3Stamped", ACCEPTS, REQUIRED, REQUIRED,
         "control", "asmc_position_node", interface="attitude"),
    Item(q.ODOM_OUTER, "nav_msgs/msg/Odometry", PUBLISHES, OPTIONAL, OPTIONAL, "control",
         "asmc_position_node (ours only)"),
    Item(q.GROUND_TRUTH, "nav_msgs/msg/Odometry", PUBLISHES, OPTIONAL, OPTIONAL, "telemetry",
         "results"),
    Item(q.WRENCH_APPLIED, "geometry_msgs/msg/WrenchStamped", PUBLISHES, OPTIONAL, OPTIONAL,
         "telemetry", "results, adrc_attitude_node (use_applied_torque)", "use_applied_torque"),
    Item(q.PAYLOAD_MASS, "std_msgs/msg/Float64", PUBLISHES, OPTIONAL, OPTIONAL, "telemetry",
         "check-vehicle, results"),
    Item(q.PAYLOAD_INERTIA, "geometry_msgs/msg/InertiaStamped", PUBLISHES, OPTIONAL, OPTIONAL,
         "telemetry", "results, asmc_position_node (feedforward_payload)", "feedforward_payload"),
    Item(q.PAYLOAD_EVENT, "std_msgs/msg/String", PUBLISHES, OPTIONAL, OPTIONAL, "event",
         "results"),
    Item(q.DIAGNOSTICS, "diagnostic_msgs/msg/DiagnosticArray", PUBLISHES, OPTIONAL, OPTIONAL,
         "telemetry", "launcher (heartbeat)"),
    Item(q.PAYLOAD_COMMAND, "std_msgs/msg/Float64", ACCEPTS, OPTIONAL, OPTIONAL, "command",
         "operator, tests"),
)


def item(name: str) -> Item:
    for i in VEHICLE:
        if i.name == name:
            return i
    raise KeyError(name)


def required(mode: str, direction: str | None = None, flags=()) -> tuple:
    """The items a vehicle must keep in ``mode`` (optionally of one direction) for a scenario
    with ``flags`` (:func:`scenario_flags`)."""
    return tuple(i for i in VEHICLE if i.need(mode, flags) == REQUIRED
                 and (direction is None or i.direction == direction))


def not_required(mode: str, flags=()) -> tuple:
    """Names of what a vehicle publishes that the launcher must not wait for in ``mode``."""
    return tuple(i.name for i in VEHICLE if i.direction == PUBLISHES
                 and i.need(mode, flags) != REQUIRED)


def scenario_flags(*, use_applied_torque=False, feedforward_payload=False,
                   accepts="wrench") -> tuple:
    """The flags of :attr:`Item.when` a scenario sets, and the vehicle's command interface
    (``accepts``, :data:`INTERFACES`; :func:`accepts_of` reads it back). With an
    attitude-level vehicle no attitude controller runs: ``use_applied_torque`` is then off."""
    if accepts not in INTERFACES:
        raise ValueError(f"vehicle interface {accepts!r} is not one of {', '.join(INTERFACES)}")
    if accepts != "wrench":
        use_applied_torque = False
    return tuple(n for n, on in (("use_applied_torque", use_applied_torque),
                                 ("feedforward_payload", feedforward_payload)) if on) + (
        (f"accepts:{accepts}",) if accepts != "wrench" else ())


def accepts_of(flags) -> str:
    """The vehicle's command interface in ``flags`` (:func:`scenario_flags`; default wrench)."""
    for f in flags:
        if f.startswith("accepts:"):
            return f.split(":", 1)[1]
    return "wrench"


def describe_qos(p) -> str:
    rel = "reliable" if p.reliability == ReliabilityPolicy.RELIABLE else "best effort"
    dur = ", transient local" if p.durability == DurabilityPolicy.TRANSIENT_LOCAL else ""
    return rel + dur


def qos_compatible(writer, reader) -> bool:
    """DDS request/offered: a reliable reader needs a reliable writer, a transient-local reader
    a transient-local writer (anything else matches)."""
    if (reader.reliability == ReliabilityPolicy.RELIABLE
            and writer.reliability != ReliabilityPolicy.RELIABLE):
        return False
    return not (reader.durability == DurabilityPolicy.TRANSIENT_LOCAL
                and writer.durability != DurabilityPolicy.TRANSIENT_LOCAL)


def problems(it: Item, mode: str, endpoints, flags=()) -> list:
    """What is wrong with the vehicle's endpoints (rclpy TopicEndpointInfo, the vehicle's only)
    of item ``it`` in ``mode``, as one-line texts naming the item; [] when it keeps the
    contract (a missing optional item is no problem, a present forbidden one is)."""
    need = it.need(mode, flags)
    verb = "publish" if it.direction == PUBLISHES else "accept"
    head = f"{it.name} ({verb}, {need} in {mode}" + (
        f" with {it.when})" if need == REQUIRED and it.when in flags and it.when else ")")
    eps = list(endpoints)
    if not eps:
        what = "not published" if it.direction == PUBLISHES else "not subscribed"
        kind = (f" (it is taken for a {it.interface}-level vehicle: --vehicle-accepts)"
                if it.interface else "")
        return [f"{head}: {what} by the vehicle{kind}"] if need == REQUIRED else []
    if need == FORBIDDEN:
        return [f"{head}: published by the vehicle; a realtime vehicle must not publish it "
                "(the controllers would take its time instead of the wall clock)"]
    out = []
    types = sorted({e.topic_type for e in eps})
    if types != [it.type]:
        out.append(f"{head}: type {', '.join(types)}, the contract says {it.type}")
    peer = it.peer_qos(mode)
    for e in eps:
        w, r = (e.qos_profile, peer) if it.direction == PUBLISHES else (peer, e.qos_profile)
        if not qos_compatible(w, r):
            side = "publishes" if it.direction == PUBLISHES else "subscribes"
            out.append(f"{head}: the vehicle {side} {describe_qos(e.qos_profile)}; the "
                       f"controllers' {'reader' if it.direction == PUBLISHES else 'writer'} "
                       f"is {describe_qos(peer)}, which does not match it")
            break
    return out


def vehicle_endpoints(node, it: Item, namespace: str, vehicle_node=None):
    """The endpoints of item ``it`` of the vehicle in ``namespace`` as ``node`` sees them: its
    publishers (PUBLISHES) or subscriptions (ACCEPTS), this node's own left out, and only
    those of ``vehicle_node`` (a node name) when given."""
    topic = q.resolve(namespace, it.name)
    infos = (node.get_publishers_info_by_topic(topic) if it.direction == PUBLISHES
             else node.get_subscriptions_info_by_topic(topic))
    own = node.get_name()
    return [i for i in infos if i.node_name != own
            and (vehicle_node is None or i.node_name == vehicle_node)]


def check_graph(node, namespace: str, mode: str, vehicle_node=None, flags=()) -> list:
    """Every problem of the vehicle's endpoints in ``namespace`` (:func:`problems` of each
    item), as seen by ``node``."""
    out = []
    for it in VEHICLE:
        out += problems(it, mode, vehicle_endpoints(node, it, namespace, vehicle_node), flags)
    return out


def qos_text(p) -> str:
    """A profile as docs/interfaces.md writes it: ``reliable, volatile, keep last 5000``."""
    dur = "transient local" if p.durability == DurabilityPolicy.TRANSIENT_LOCAL else "volatile"
    return f"{describe_qos(p).split(',')[0]}, {dur}, keep last {p.depth}"


#: the columns of the contract table in docs/interfaces.md ("Vehicle bridge"), which
#: test/test_contract.py compares with :func:`table_rows` (a last column, the content, is free)
COLUMNS = ("topic", "type", "vehicle", "lockstep", "realtime", "QoS lockstep", "QoS realtime",
           "other end")


def table_rows() -> list:
    """The contract table as rows of cells (:data:`COLUMNS`), as the document must show it."""
    return [(f"`{i.name}`", i.type, i.direction, i.lockstep_text(), i.realtime_text(),
             qos_text(i.peer_qos("lockstep")), qos_text(i.peer_qos("realtime")), i.peer)
            for i in VEHICLE]
