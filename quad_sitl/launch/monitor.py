"""The launcher's listener: records every topic of the contract as serialized messages and turns
them into the same trace and metrics as the in-process run.

Subscriptions are raw (``raw=True``): a callback only stores bytes and a receive time, so the
listener stays cheap on a 2-core machine; messages are deserialized once, after the run. With
``sink=`` every message is also handed on as it arrives (``quad-sitl run --record`` passes the bag
recorder of quad_sitl.bagtools). :func:`build_trace` and :func:`event_times` take the decoded
messages of a Monitor or of a bag (quad_sitl.bagtools.BagSource), so that ``quad-sitl report``
computes the same trace from a bag.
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
from quad_common.ros import interface
from quad_common.ros.convert import stamp_or_none, stamp_to_ns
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


def _by_stamp(items, fn):
    out = {}
    for _, m in items:
        t = stamp_to_ns(m.header.stamp)
        if t not in out:
            out[t] = fn(m)
    return out


def _decoder(source):
    """``decoded(topic) -> [(time_ns, msg)]`` of a Monitor, a bag source, or a callable."""
    return source if callable(source) else source.decoded


def build_trace(mon, namespace: str, outer_period_ns: int, end_ns: int):
    """Rows at every outer tick t < end_ns for which every signal arrived, as trace columns.

    ``mon`` is anything with ``decoded(topic) -> [(time_ns, msg)]`` (absolute topic names): this
    module's :class:`Monitor`, or a bag source (quad_sitl.bagtools), or such a callable. Rows
    are matched by header stamp (the first message of each stamp counts); returns
    ``(columns, missing)``, ``missing`` being the number of outer ticks left out.
    """
    decoded = _decoder(mon)
    ns = lambda name: interface.resolve(namespace, name)  # noqa: E731
    q = interface

    def eta(o):
        return euler_from_quaternion(o.w, o.x, o.y, o.z)

    def _try(name):
        try:
            return decoded(ns(name))
        except KeyError:  # a bag recorded without that topic
            return []

    # the plant's true state (ground_truth/odom, outer rate), else the vehicle's odom
    odom = _by_stamp(_try(q.GROUND_TRUTH) or decoded(ns(q.ODOM)), lambda m: (
        (m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z),
        eta(m.pose.pose.orientation)))
    ref = _by_stamp(decoded(ns(q.REFERENCE)), lambda m: (
        m.points[0].transforms[0].translation.x, m.points[0].transforms[0].translation.y,
        m.points[0].transforms[0].translation.z))
    att = _by_stamp(decoded(ns(q.ATTITUDE_SETPOINT)), lambda m: eta(m.quaternion))
    thr = _by_stamp(decoded(ns(q.THRUST_SETPOINT)), lambda m: m.vector.z)
    # torques commanded (wrench_cmd, inner rate) when it was heard, else applied (outer rate)
    wr = _by_stamp(_try(q.WRENCH_CMD) or _try(q.WRENCH_APPLIED), lambda m: (
        m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z))
    # the true mass, when the vehicle reports it (payload/inertia; NaN for a bridge without it)
    mass = _by_stamp(_try(q.PAYLOAD_INERTIA), lambda m: m.inertia.m)
    mhat = _by_stamp(decoded(ns(q.INERTIA_ESTIMATE)), lambda m: m.inertia.m)
    vec = lambda m: (m.vector.x, m.vector.y, m.vector.z)  # noqa: E731
    s = _by_stamp(decoded(ns(q.SLIDING_SURFACE)), vec)
    dh = _by_stamp(decoded(ns(q.FORCE_DISTURBANCE_ESTIMATE)), vec)
    eso = _by_stamp(decoded(ns(q.ESO_DISTURBANCE)), vec)
    rows, missing = [], 0
    nan3 = (float("nan"),) * 3
    for t in range(0, end_ns, outer_period_ns):
        try:
            (p, e), r, a = odom[t], ref[t], att[t]
            row = (t * 1e-9, *p, *r, *e, *a, mass.get(t, nan3[0]), mhat[t], thr[t], *wr[t],
                   *nan3, *s.get(t, nan3), *dh.get(t, nan3), *eso.get(t, nan3))
        except KeyError:
            missing += 1
            continue
        rows.append(row)
    cols = TRACE_COLUMNS + EXTRA_COLUMNS
    arr = np.asarray(rows, dtype=float).reshape(-1, len(cols))
    return {c: arr[:, i] for i, c in enumerate(cols)}, missing


def event_times(mon, namespace: str, fallback):
    """Payload event times from ``payload/event`` ("t=30.000 s ..."), else ``fallback``.

    ``mon``: as for :func:`build_trace`.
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
