"""The launcher's listener: records every topic of the contract as serialized messages and turns
them into the same trace and metrics as the in-process run.

Subscriptions are raw (``raw=True``): a callback only stores bytes and a receive time, so the
listener stays cheap on a 2-core machine; messages are deserialized once, after the run. With
``sink=`` every message is also handed on as it arrives (``quad-sitl run --record`` passes the bag
recorder of quad_sitl.bagtools). :func:`build_trace` reads the trace's signals straight from the
serialized messages (:data:`READERS`, which ``quad-sitl report`` uses on a bag too);
:func:`event_times` takes the decoded messages of a Monitor or of a bag
(quad_sitl.bagtools.BagSource).
"""

from __future__ import annotations

import threading
import time
from collections import defaultdict
from collections.abc import Sequence

import numpy as np
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from quad_common.frames import euler_from_quaternion
from quad_common.ros import convert, interface
from quad_common.ros.convert import stamp_or_none
from quad_sitl.bag.reader import get_message_class as get_message
from quad_sitl.sim import EXTRA_COLUMNS, TRACE_COLUMNS

#: lockstep: the vehicle's odometry is stamped on the simulation's ticks; the listener's sim time
#: follows it as well as /clock (Monitor's ``sim_time_topics``)
SIM_TIME_TOPICS = (interface.GROUND_TRUTH, interface.ODOM)


class Monitor(Node):
    """Raw subscriber to every contract topic in ``namespace``; counts and stores messages."""

    def __init__(self, namespace: str, topics=interface.TOPICS, store=True, sink=None,
                 context=None, gate_topic=interface.CLOCK, high_rate=None, plots=True,
                 optional_topics=(), sim_time_topics=()):
        """``high_rate``: subscribe to every topic in ``topics``, the inner-loop-rate streams
        (interface.HIGH_RATE: odom, wrench_cmd) too. Default: only with a ``sink`` (a recorder
        wants everything); else only to interface.RESULTS — the results need the outer-rate
        ``ground_truth/odom`` and ``wrench_applied``, not the 500 Hz streams, and every reader
        costs its publisher on the lockstep critical path (docs/performance.md).
        ``plots`` False: a results-only listener also leaves out interface.PLOT_ONLY (the sliding
        surface and the disturbance estimates: plot columns, not results).
        ``gate_topic`` is subscribed last, by :meth:`open_gate`. ``optional_topics`` (e.g.
        interface.OPTIONAL_TOPICS: /tf, paths, markers) are heard when someone publishes them and
        never waited for (:meth:`unmatched`).
        ``sim_time_topics`` (lockstep: the vehicle's odometry, stamped on the simulation's ticks)
        advance :attr:`clock_ns` too, when later than the latest /clock: a /clock reader that a
        loaded machine matched late hears only what comes after, and the end of a short flight
        may come before it (the graph then ran, and the listener still sees where it is)."""
        super().__init__("quad_sitl_monitor", namespace=namespace, context=context)
        self.lock = threading.Lock()
        self.msgs = defaultdict(list)  # topic -> [(recv_ns, bytes)]
        self.counts = defaultdict(int)
        self.types = {}
        self.qos = {}
        self.store = store
        self.sink = sink  # callable(topic, type, bytes, recv_ns) e.g. a bag writer
        self.high_rate = sink is not None if high_rate is None else bool(high_rate)
        self.clock_ns = -1
        self.first_clock_wall = None
        self.clock_wall = None
        #: node name -> (monotonic time of its latest /diagnostics report, level, message): the
        #: launcher's heartbeat of each node (quad_sitl.launch.run, hang detection)
        self.heartbeats = {}
        self._subs = {}
        #: topic -> the last incompatible QoS policy a publisher offered it (rclpy's event)
        self.incompatible = {}
        self._input_only = {interface.resolve(namespace, n) for n in interface.INPUT_ONLY}
        self._time_topics = {interface.resolve(namespace, n) for n in sim_time_topics}
        self._gate = None
        for name, type_str, qos in topics:
            full = interface.resolve(namespace, name)
            self.types[full] = type_str
            self.qos[full] = qos
            if not self.high_rate and (name not in interface.RESULTS
                                       or (not plots and name in interface.PLOT_ONLY)):
                continue  # results-only: no 500 Hz stream, no duplicate or unused telemetry
            if name == gate_topic:
                self._gate = (full, type_str, qos)
                continue
            self._subscribe(full, type_str, qos)
        self._optional = set()
        for name, type_str, qos in optional_topics:
            full = interface.resolve(namespace, name)
            self.types[full] = type_str
            self.qos[full] = qos
            self._optional.add(full)
            self._subscribe(full, type_str, qos)

    def _subscribe(self, full, type_str, qos):
        from rclpy.event_handler import SubscriptionEventCallbacks

        # an incompatible publisher is recorded, not logged by rclpy: the launcher names it in
        # one line (quad_sitl.launch.run, the contract check)
        events = SubscriptionEventCallbacks(
            incompatible_qos=lambda ev, t=full: self.incompatible.__setitem__(
                t, str(getattr(ev, "last_policy_kind", ""))))
        self._subs[full] = self.create_subscription(get_message(type_str), full,
                                                    self._cb(full, type_str), qos, raw=True,
                                                    event_callbacks=events)

    def subscribed(self) -> set:
        """The topics (absolute names) this listener subscribes to."""
        return set(self._subs)

    def unmatched(self, optional=(interface.DIAGNOSTICS,)):
        """Topics whose subscription has no matched publisher yet (not counting ``optional`` and
        interface.INPUT_ONLY, which no node of the graph publishes)."""
        return [t for t, s in self._subs.items()
                if s.get_publisher_count() == 0 and t not in optional
                and t not in self._input_only and t not in self._optional]

    def open_gate(self):
        """Subscribe to the gate topic (/clock) last: the simulator starts only once it counts
        this subscriber, i.e. once every other topic of the listener is matched, so that
        nothing is published before the listener can hear it."""
        if self._gate is not None and self._gate[0] not in self._subs:
            self._subscribe(*self._gate)

    def _heartbeat(self, data):
        from diagnostic_msgs.msg import DiagnosticArray

        try:
            arr = deserialize_message(bytes(data), DiagnosticArray)
        except Exception:  # noqa: BLE001 - a malformed report is no heartbeat
            return
        now = time.monotonic()
        for st in arr.status:
            self.heartbeats[st.name.rsplit("/", 1)[-1]] = (now, st.level, st.message)

    def _cb(self, topic, type_str):
        gives_time = topic == interface.CLOCK or topic in self._time_topics
        beat = self._heartbeat if topic == interface.DIAGNOSTICS else None

        def cb(data):
            if beat is not None:
                beat(data)
            now = time.time_ns()
            if gives_time:  # Clock starts with its Time, as a Header does; a broken one is kept
                t = stamp_or_none(data)
                if t is not None:
                    self._on_clock_ns(t)
            self.counts[topic] += 1
            if self.store:
                self.msgs[topic].append((now, data))
            if self.sink is not None:
                self.sink(topic, type_str, data, now)
        return cb

    def _on_clock_ns(self, t):
        if t > self.clock_ns:
            self.clock_ns = t
            self.clock_wall = time.monotonic()
            if self.first_clock_wall is None:
                self.first_clock_wall = self.clock_wall

    def decoded(self, topic):
        """[(recv_ns, msg)] for a topic (absolute name); a message that does not decode (a
        broken buffer someone published: the listener keeps what it heard) is left out."""
        cls = get_message(self.types[topic])
        out = []
        for t, b in self.msgs.get(topic, []):
            try:
                out.append((t, deserialize_message(b, cls)))
            except Exception:  # noqa: BLE001 - rclpy raises RuntimeError or RCLError here
                continue
        return out

    def raw(self, topic):
        """``[(recv_ns, cdr bytes)]`` of a topic (absolute name) received so far."""
        return self.msgs.get(topic, [])

    def messages(self, topic) -> DecodedMessages:
        """The messages of a topic (absolute name) received so far, each decoded when it is
        first read (:class:`DecodedMessages`)."""
        return DecodedMessages(topic, [b for _, b in self.msgs.get(topic, [])],
                               get_message(self.types[topic]))


class DecodedMessages(Sequence):
    """A topic's messages up to one moment, decoded on first read and kept: ``len``, an index
    or a slice cost only what they read. rclpy decodes ~10^4 Odometry messages a second, and
    a long flight's 500 Hz odometry holds 10^5 or more. A message that does not decode (a
    broken buffer someone published) raises ValueError naming the topic and its index."""

    def __init__(self, topic: str, raw: list, cls):
        self.topic, self._raw, self._cls = topic, raw, cls
        self._done = {}

    def __len__(self):
        return len(self._raw)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self._raw)))]
        k = i + len(self._raw) if i < 0 else i
        if not 0 <= k < len(self._raw):
            raise IndexError(f"{self.topic}: message {i} of {len(self._raw)}")
        if k not in self._done:
            try:
                self._done[k] = deserialize_message(self._raw[k], self._cls)
            except Exception as exc:  # noqa: BLE001 - rclpy raises RuntimeError or RCLError
                raise ValueError(f"{self.topic}: message {k} does not decode as "
                                 f"{self._cls.__name__}: {exc}") from None
        return self._done[k]

    def __repr__(self):
        return f"<{len(self)} messages of {self.topic}>"


def read_inertia_mass(data):
    """Serialized geometry_msgs/InertiaStamped -> (t_ns, (m,))."""
    h = convert._header(data)
    if h is None:
        from geometry_msgs.msg import InertiaStamped

        msg = convert._fallback(data, InertiaStamped)
        return convert.stamp_to_ns(msg.header.stamp), (msg.inertia.m,)
    tab, t_ns, off = h
    return t_ns, tab["3d"].unpack_from(data, convert._align(off, 8))[:1]


def read_pose(data):
    """Serialized nav_msgs/Odometry -> (t_ns, (x, y, z, roll, pitch, yaw))."""
    t_ns, pos, q, _, _ = convert.read_odometry(data)
    return t_ns, (*pos, *euler_from_quaternion(*q))


def read_attitude(data):
    """Serialized geometry_msgs/QuaternionStamped -> (t_ns, (roll, pitch, yaw))."""
    t_ns, q = convert.read_quaternion(data)
    return t_ns, euler_from_quaternion(*q)


def read_reference_position(data):
    """Serialized trajectory_msgs/MultiDOFJointTrajectory -> (t_ns, the translation of its first
    point's first transform), or None when it has none."""
    try:
        t_ns, ref = convert.read_reference(data)
        return t_ns, tuple(ref.pos_m)
    except ValueError:  # no point, or a rotation that is not a unit quaternion: read it all
        from trajectory_msgs.msg import MultiDOFJointTrajectory

        m = convert._fallback(data, MultiDOFJointTrajectory)
        if not m.points or not m.points[0].transforms:
            return None
        tr = m.points[0].transforms[0].translation
        return convert.stamp_to_ns(m.header.stamp), (tr.x, tr.y, tr.z)


#: How each signal of the trace is read from its serialized message (no rclpy objects: the
#: struct readers of quad_common.ros.convert are ~30x faster than deserializing).
READERS = {
    "pose": read_pose,
    "ref": read_reference_position,
    "att": read_attitude,
    "mass": read_inertia_mass,
    "mass_est": read_inertia_mass,
    "thrust": lambda d: (lambda t, v: (t, (v[2],)))(*convert.read_vector3(d)),
    "torque": lambda d: (lambda t, f, tq: (t, tuple(tq)))(*convert.read_wrench(d)),
    "s": convert.read_vector3,
    "dh": convert.read_vector3,
    "eso": convert.read_vector3,
}


def _by_stamp(items, read):
    """{stamp: values} of serialized messages, the first of each stamp; a message that does
    not read (a broken buffer someone published: the listener keeps what it heard) is left
    out."""
    out = {}
    for _, data in items:
        try:
            got = read(data)
        except Exception:  # noqa: BLE001 - struct.error, ValueError, rclpy's errors
            continue
        if got is not None and got[0] not in out:
            out[got[0]] = got[1]
    return out


def build_trace(mon, namespace: str, outer_period_ns: int, end_ns: int, lacking=None):
    """Rows at every outer tick t < end_ns for which every signal arrived, as trace columns.

    ``mon`` is anything with ``raw(topic) -> [(time_ns, cdr bytes)]`` (absolute topic names):
    this module's :class:`Monitor`, or a bag source (quad_sitl.bagtools). Rows are matched by
    header stamp (the first message of each stamp counts); returns ``(columns, missing)``,
    ``missing`` being the number of outer ticks left out. ``lacking``, a dict, gets for each
    signal a row needs the number of those ticks it was absent at.
    """
    ns = lambda name: interface.resolve(namespace, name)  # noqa: E731
    q = interface

    def table(signal, *topics):
        """The signal from the first of ``topics`` that has messages."""
        for name in topics:
            items = mon.raw(ns(name))
            if items:
                return _by_stamp(items, READERS[signal])
        return {}

    # the plant's true state (ground_truth/odom, outer rate), else the vehicle's odom
    odom = table("pose", q.GROUND_TRUTH, q.ODOM)
    ref = table("ref", q.REFERENCE)
    att = table("att", q.ATTITUDE_SETPOINT)
    thr = table("thrust", q.THRUST_SETPOINT)
    # torques commanded (wrench_cmd, inner rate) when it was heard, else applied (outer rate)
    wr = table("torque", q.WRENCH_CMD, q.WRENCH_APPLIED)
    # the true mass, when the vehicle reports it (payload/inertia; NaN for a bridge without it)
    mass = table("mass", q.PAYLOAD_INERTIA)
    mhat = table("mass_est", q.INERTIA_ESTIMATE)
    s = table("s", q.SLIDING_SURFACE)
    dh = table("dh", q.FORCE_DISTURBANCE_ESTIMATE)
    eso = table("eso", q.ESO_DISTURBANCE)
    rows, missing = [], 0
    nan3 = (float("nan"),) * 3
    for t in range(0, end_ns, outer_period_ns):
        try:
            p, r, a = odom[t], ref[t], att[t]
            row = (t * 1e-9, *p[0:3], *r, *p[3:6], *a, mass.get(t, nan3[:1])[0],
                   mhat[t][0], thr[t][0], *wr[t], *nan3, *s.get(t, nan3), *dh.get(t, nan3),
                   *eso.get(t, nan3))
        except KeyError:
            missing += 1
            if lacking is not None:
                for name, tab in (("pose", odom), ("reference", ref), ("attitude_setpoint", att),
                                  ("thrust_setpoint", thr), ("mass_estimate", mhat),
                                  ("torque", wr)):
                    if t not in tab:
                        lacking[name] = lacking.get(name, 0) + 1
            continue
        rows.append(row)
    cols = TRACE_COLUMNS + EXTRA_COLUMNS
    arr = np.asarray(rows, dtype=float).reshape(-1, len(cols))
    return {c: arr[:, i] for i, c in enumerate(cols)}, missing


def _decoder(source):
    """``decoded(topic) -> [(time_ns, msg)]`` of a Monitor, a bag source, or a callable."""
    return source if callable(source) else source.decoded


def event_times(mon, namespace: str, fallback):
    """Payload event times from ``payload/event`` ("t=30.000 s ..."), else ``fallback``.

    ``mon``: a Monitor, a bag source (quad_sitl.bagtools) or a callable
    ``decoded(topic) -> [(time_ns, msg)]``.
    """
    out = []
    for _, m in _decoder(mon)(interface.resolve(namespace, interface.PAYLOAD_EVENT)):
        head = m.data.split(" ", 1)[0]
        if head.startswith("t="):
            try:
                out.append(float(head[2:]))
            except ValueError:
                pass
    return sorted(set(out)) if out else list(fallback)
