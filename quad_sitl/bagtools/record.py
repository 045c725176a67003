"""The recorder behind ``quad-sitl run --record``: listener messages -> a rosbag2 MCAP bag folder.

The launcher's listener (quad_sitl.launch.monitor.Monitor) subscribes to every topic of the
contract as serialized messages and passes each one to ``Recorder.sink(topic, type, cdr,
recv_ns)``. The sink does three cheap things on the listener's thread -- pick the log time, put
``(topic, cdr, log_time)`` on a bounded queue, count -- and a writer thread moves the queue into a
:class:`quad_sitl.bag.BagWriter`. So a slow disk or a compression burst delays the file, not the
listener (which would otherwise fall behind its DDS queues and lose messages without anybody
noticing). If the queue is full the message is *dropped and counted*: the counts are printed at
the end of the run and stored in the bag's ``custom_data`` (``quad_sitl.dropped``).

Log time (docs/bags.md):

* lockstep: sim time. A message whose type starts with a header (``std_msgs/Header``) or is a
  ``rosgraph_msgs/Clock`` is logged at its own stamp; every other message (``std_msgs/Float64``,
  ``std_msgs/String``) at the latest sim time the recorder has seen on ``/clock`` or ``odom`` (the
  simulator's own time, one inner tick resolution -- finer than /clock, which runs at 20 Hz). A
  header stamp more than ``STAMP_WINDOW_NS`` away from that sim time is not sim time (the
  simulator's diagnostics are stamped with the wall clock) and is replaced by it too.
* realtime: the receive time, wall clock (``time.time_ns()``), as ``ros2 bag record`` does.

Crash safety is BagWriter's: the chunk in progress is finished and metadata.yaml rewritten at
least every ``flush_interval_s`` (1 s), so a killed recorder leaves a bag that reads up to its last
flush; :meth:`Recorder.close` writes the MCAP summary and the final metadata.
"""

from __future__ import annotations

import collections
import json
import threading
import time
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

from quad_common.ros import interface
from quad_common.ros.convert import stamp_or_none
from quad_sitl.bag import BagError, BagWriter, get_message_class, qos_from_rclpy

#: A header stamp further than this from the current sim time is not sim time.
STAMP_WINDOW_NS = 10_000_000_000
#: Messages the writer thread may lag behind before the recorder drops (and counts) messages.
DEFAULT_MAX_QUEUE = 200_000

LOG_TIME_LOCKSTEP = ("sim time: header stamp (or Clock.clock); types without a header: latest "
                     "sim time seen on /clock or odom")
LOG_TIME_REALTIME = "receive time, wall clock"


def default_bag_path(scenario_name: str, root="bags") -> Path:
    """``bags/<scenario>-<YYYYmmdd-HHMMSS>`` (a ``-2``, ``-3``... suffix if it exists)."""
    base = Path(root) / f"{scenario_name}-{datetime.now().strftime('%Y%m%d-%H%M%S')}"
    path, n = base, 1
    while path.exists():
        n += 1
        path = base.with_name(f"{base.name}-{n}")
    return path


def select_topics(namespace: str, names=None, mode: str = "lockstep"):
    """The contract topics to record as ``[(absolute name, type, QoS)]``, the QoS the one their
    publishers offer in ``mode`` (interface.offered: in realtime the control streams are best
    effort, keep last 1).

    ``names``: None or empty for all of quad_common.ros.interface.TOPICS, else names relative to
    the namespace (``odom``, ``asmc/sliding_surface``) or absolute (``/clock``, ``/quad/odom``).

    Raises:
        BagError: a name that is not a topic of the contract.
    """
    table = [(interface.resolve(namespace, n), t, q) for n, t, q in interface.offered(mode)]
    if not names:
        return table
    by_name = {full: (full, t, q) for full, t, q in table}
    out = []
    for name in names:
        full = name if name.startswith("/") else interface.resolve(namespace, name)
        if full not in by_name:
            known = ", ".join(sorted(by_name))
            raise BagError(f"--record-topics: {name!r} is not a topic of the interface "
                           f"(one of {known})")
        if by_name[full] not in out:
            out.append(by_name[full])
    return out


def optional_topics() -> tuple:
    """The optional vehicle outputs a full recording keeps (interface.OPTIONAL_TOPICS: /tf,
    /tf_static, paths, the vehicle marker), relative names; none when tf2_msgs is not built
    (said once: quad_common.ros.tf.warn_tf_off)."""
    from quad_common.ros.tf import warn_tf_off

    return interface.OPTIONAL_TOPICS if warn_tf_off() else ()


def stamped_type(type_str: str) -> bool:
    """Does the CDR of this type start with a Time (a std_msgs/Header, or a Clock)?"""
    cls = get_message_class(type_str)
    fields = list(cls.get_fields_and_field_types().items())
    return bool(fields) and fields[0][1] in ("std_msgs/Header", "builtin_interfaces/Time")


class _Writer(BagWriter):
    """BagWriter whose ``custom_data`` can be completed before close (run summary)."""

    def update_custom_data(self, values: dict) -> None:
        with self._lock:
            self._custom_data.update({str(k): str(v) for k, v in values.items()})


@dataclass
class RecordStats:
    path: Path
    counts: dict = field(default_factory=dict)  #: topic -> messages written
    dropped: dict = field(default_factory=dict)  #: topic -> messages dropped (queue full)
    ignored: int = 0  #: messages of topics not selected
    max_backlog: int = 0  #: largest writer-queue length seen

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    @property
    def total_dropped(self) -> int:
        return sum(self.dropped.values())


class Recorder:
    """Write what a listener receives to a bag folder; ``sink`` is the listener's callback.

    Args:
        path: the bag folder to create (must not exist, or be empty).
        topics: ``[(absolute name, type, rclpy QoS)]`` to record (see :func:`select_topics`);
            messages of other topics given to the sink are ignored.
        mode: ``lockstep`` (sim-time log times) or ``realtime`` (wall-clock receive times).
        sim_topics: topics whose stamps are the simulator's time (default /clock and */odom).
        custom_data: strings for metadata.yaml's ``custom_data``.
        max_queue: writer backlog (messages) beyond which messages are dropped and counted.
    """

    def __init__(self, path, topics, *, mode="lockstep", sim_topics=None, custom_data=None,
                 max_queue=DEFAULT_MAX_QUEUE, compression="zstd", flush_interval_s=1.0):
        if mode not in ("lockstep", "realtime"):
            raise BagError(f"unknown mode {mode!r}")
        self.path = Path(path)
        self.mode = mode
        self.max_queue = int(max_queue)
        data = {"quad_sitl.mode": mode,
                "quad_sitl.log_time": LOG_TIME_LOCKSTEP if mode == "lockstep"
                else LOG_TIME_REALTIME}
        data.update({str(k): str(v) for k, v in (custom_data or {}).items()})
        self._writer = _Writer(self.path, custom_data=data, compression=compression,
                               flush_interval_s=flush_interval_s)
        self._stamped = {}
        self._sim = set()
        for name, type_str, qos in topics:
            self._writer.create_topic(name, type_str, [qos_from_rclpy(qos)])
            self._stamped[name] = stamped_type(type_str)
            if name == interface.CLOCK or name.rsplit("/", 1)[-1] == interface.ODOM:
                self._sim.add(name)
        if sim_topics is not None:
            self._sim = set(sim_topics)
        self._queue = collections.deque()
        self._dropped = collections.defaultdict(int)
        self._ignored = 0
        self._max_backlog = 0
        self._sim_ns = -1
        self._latest = {}  # stamped topic -> latest stamp seen (lockstep)
        #: after wait_final_tick timed out: topic -> seconds of its end still missing
        self.missing_final_tick = {}
        self._last_msg = time.monotonic()
        self._stop = threading.Event()
        self._error = None
        self._closed = False
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._drain, name="bag-writer", daemon=True)
        self._thread.start()

    # -- the listener's side ------------------------------------------------------------------
    def log_time(self, topic: str, data: bytes, recv_ns: int) -> int:
        """The log time of one message (see the module docstring)."""
        if self.mode != "lockstep":
            return recv_ns
        t = stamp_or_none(data) if self._stamped[topic] else None
        if t is not None:
            if t > self._latest.get(topic, -1):
                self._latest[topic] = t
            if topic in self._sim and t > self._sim_ns:
                self._sim_ns = t
            now = max(self._sim_ns, 0)
            if abs(t - now) <= STAMP_WINDOW_NS and t >= 0:
                return t
            return now
        return max(self._sim_ns, 0)

    def sink(self, topic: str, type_str: str, data: bytes, recv_ns: int) -> None:
        """The listener's per-message callback (cheap: no I/O, no deserialization)."""
        if topic not in self._stamped:
            self._ignored += 1
            return
        if self._closed or len(self._queue) >= self.max_queue:
            self._dropped[topic] += 1
            return
        self._queue.append((topic, bytes(data), self.log_time(topic, data, recv_ns)))
        if topic != interface.DIAGNOSTICS:
            self._last_msg = time.monotonic()

    def lagging(self, end_ns: int) -> dict:
        """Stamped topics (not /diagnostics) whose latest stamp is still before ``end_ns``;
        ``wrench_applied`` ends one outer tick earlier (``self.final_slack_ns``): stamped with
        the command it answers, and the final tick's command is never integrated."""
        return {t: s for t, s in self._latest.items()
                if s < end_ns - (self.final_slack_ns if t.endswith("/" + interface.WRENCH_APPLIED)
                                 else 0) and t != interface.DIAGNOSTICS}

    final_slack_ns = 0  #: set by the launcher to the outer period (see :meth:`lagging`)

    def wait_final_tick(self, end_ns: int, timeout_s: float = 5.0, quiet_s: float = 0.3) -> bool:
        """Lockstep end of run, before the graph is stopped: wait until every stamped topic has
        reached the final tick ``end_ns`` and nothing new came for ``quiet_s`` (the headerless
        ones), at most ``timeout_s``. Messages still in flight on a busy machine (a reliable
        writer re-sends what a reader missed) thus reach the bag instead of being cut off."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if not self.lagging(end_ns) and time.monotonic() - self._last_msg >= quiet_s:
                return True
            time.sleep(0.02)
        self.missing_final_tick = {t: (end_ns - s) * 1e-9 for t, s in self.lagging(end_ns).items()}
        return not self.missing_final_tick

    # -- the writer thread ----------------------------------------------------------------------
    def _drain(self):
        q, w = self._queue, self._writer
        while True:
            n = len(q)
            if n > self._max_backlog:
                self._max_backlog = n
            if not n:
                if self._stop.is_set():
                    return
                time.sleep(0.005)
                continue
            try:
                for _ in range(n):
                    topic, data, t = q.popleft()
                    w.write(topic, data, log_time_ns=t)
            except Exception as exc:  # noqa: BLE001 - reported by close(), the run goes on
                self._error = exc
                while q:
                    self._dropped[q.popleft()[0]] += 1
                self._closed = True
                return

    # -- the end ----------------------------------------------------------------------------------
    @property
    def backlog(self) -> int:
        return len(self._queue)

    def stats(self) -> RecordStats:
        return RecordStats(self.path, dict(self._writer.topic_message_counts),
                           {k: v for k, v in self._dropped.items() if v}, self._ignored,
                           self._max_backlog)

    def close(self, summary: dict | None = None) -> RecordStats:
        """Write what is queued, the run summary (``custom_data``) and the MCAP summary.

        Idempotent; returns the :class:`RecordStats`. Raises BagError if the writer failed.
        """
        with self._lock:
            if self._stop.is_set():
                return self.stats()
            self._stop.set()
            self._thread.join()
            self._closed = True
            st = self.stats()
            extra = {"quad_sitl.dropped": json.dumps(st.dropped, sort_keys=True),
                     "quad_sitl.max_writer_backlog": str(st.max_backlog)}
            extra.update({str(k): str(v) for k, v in (summary or {}).items()})
            try:
                self._writer.update_custom_data(extra)
            finally:
                self._writer.close()
            if self._error is not None:
                raise BagError(f"bag writer failed: {self._error}")
            return st
