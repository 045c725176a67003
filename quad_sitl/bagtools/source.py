"""A bag opened for the tools: clear errors, decoded messages per topic, the recorded scenario.

:func:`open_bag` wraps :class:`quad_sitl.bag.BagReader` so that every kind of bad input ends
in one :class:`~quad_sitl.bag.BagError` line (the CLI prints it and exits 2): a path that does
not exist or is a file, a folder without ``metadata.yaml`` (with a hint when an ``.mcap`` file is
there), a storage other than MCAP, a corrupt chunk, a type that is not installed. A bag whose file
ends early (killed recorder) opens with :attr:`BagSource.truncated` set and
:attr:`BagSource.problems` saying why; what is complete is readable.

:class:`BagSource` offers ``decoded(topic) -> [(log_time_ns, msg)]`` like the launcher's listener,
so quad_sitl.launch.monitor.build_trace builds the same trace from a bag as from a run.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np

from quad_common.ros import interface
from quad_common.ros.convert import peek_stamp_ns
from quad_sitl import scenario as scenario_mod
from quad_sitl.bag import BagError, BagReader, BagTruncatedWarning, get_message_class
from quad_sitl.bagtools.record import stamped_type

#: The interface topics (relative name -> type) the tools decode.
INTERFACE_TYPES = {n: t for n, t, _ in interface.TOPICS}


def open_bag(path) -> BagReader:
    """Open a bag folder; bad input raises BagError with one line (truncation does not)."""
    p = Path(path)
    if p.is_dir() and not (p / "metadata.yaml").exists():
        mcaps = sorted(x.name for x in p.glob("*.mcap"))
        if mcaps:
            raise BagError(f"not a rosbag2 bag: {p} has no metadata.yaml (it holds "
                           f"{', '.join(mcaps)}; `ros2 bag reindex {p} -s mcap` rebuilds it)")
        raise BagError(f"not a rosbag2 bag: {p} has no metadata.yaml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BagTruncatedWarning)
        return BagReader(p)


class BagSource:
    """A bag with its messages decoded per topic (on first use, one pass for all topics).

    Attributes:
        reader: the BagReader.
        path: the bag folder.
        types: topic -> type of every topic in the bag.
        custom: the ``custom_data`` map of metadata.yaml (``{}`` if none).
        truncated, problems: as BagReader's.
    """

    def __init__(self, path, namespace: str | None = None, progress=None):
        self.progress = progress  # progress(messages read, messages to read) during the pass
        self.reader = open_bag(path)
        self.path = Path(path)
        self.types = {t.name: t.type for t in self.reader.topics}
        self.counts = {t.name: t.message_count for t in self.reader.topics}
        self.custom = dict(self.reader.metadata.get("custom_data") or {})
        self.truncated = self.reader.truncated
        self.problems = list(self.reader.problems)
        self.namespace = namespace if namespace is not None else self._find_namespace()
        self.namespace = "/" + self.namespace.strip("/") if self.namespace.strip("/") else "/"
        self._cache: dict[str, list] = {}
        self._raw: dict[str, list] | None = None

    # -- topics -----------------------------------------------------------------------------
    def _find_namespace(self) -> str:
        ns = self.custom.get("quad_sitl.namespace")
        if ns:
            return ns
        odoms = [n for n, t in self.types.items()
                 if n.rsplit("/", 1)[-1] == interface.ODOM and t == INTERFACE_TYPES[interface.ODOM]]
        if len(odoms) > 1:
            raise BagError(f"bag {self.path} has several odometry topics ({', '.join(odoms)}): "
                           "choose one vehicle with --namespace")
        if not odoms:
            return "/quad"
        return odoms[0][: -len(interface.ODOM) - 1] or "/"

    def topic(self, name: str) -> str:
        """Absolute name of a contract topic in this bag's namespace."""
        return interface.resolve(self.namespace, name)

    def interface_topics(self):
        """``{absolute name: type}`` of the contract topics present in the bag.

        Raises:
            BagError: a contract topic recorded with another type, or a type not installed.
        """
        out = {}
        for rel, want in INTERFACE_TYPES.items():
            full = self.topic(rel)
            have = self.types.get(full)
            if have is None:
                continue
            if have != want:
                raise BagError(f"bag {self.path}: topic {full} has type {have}, "
                               f"the interface's is {want}")
            get_message_class(have)
            out[full] = have
        return out

    def require(self, names, what: str):
        """Raise BagError naming the missing ones if any of the contract ``names`` is absent."""
        missing = [self.topic(n) for n in names if self.topic(n) not in self.types]
        if missing:
            raise BagError(f"bag {self.path} has no {', '.join(missing)} ({what} needs it)")

    # -- messages ---------------------------------------------------------------------------
    def _raw_pass(self) -> None:
        """Read the contract topics' CDR bytes once (one pass over the chunks)."""
        if self._raw is not None:
            return
        want = [self.topic(rel) for rel in INTERFACE_TYPES if self.topic(rel) in self.types]
        raw = {t: [] for t in want}
        total = sum(self.counts.get(t, 0) for t in want)
        if want:
            prog, n = self.progress, 0
            for n, m in enumerate(self.reader.messages(want), 1):
                raw[m.topic].append((m.log_time_ns, m.data))
                if prog is not None and not n % 4096:
                    prog(n, max(total, n))
            if prog is not None:
                prog(n, n)
        self._raw = raw

    def raw(self, topic: str):
        """``[(log_time_ns, cdr bytes)]`` of a contract topic (absolute name); [] if absent."""
        self._raw_pass()
        return self._raw.get(topic, [])

    def load(self, topics) -> None:
        """Decode ``topics`` (absolute names; those absent from the bag are skipped)."""
        from rclpy.serialization import deserialize_message

        for t in topics:
            if t in self._cache or t not in self.types:
                continue
            cls = get_message_class(self.types[t])
            out = []
            for log_ns, data in self.raw(t):
                try:
                    out.append((log_ns, deserialize_message(data, cls)))
                except Exception as exc:  # noqa: BLE001 - bad CDR: one line
                    raise BagError(f"bag {self.path}: a {t} message at log time {log_ns} does "
                                   f"not deserialize as {self.types[t]} "
                                   f"({type(exc).__name__})") from None
            self._cache[t] = out

    def decoded(self, topic: str):
        """``[(log_time_ns, msg)]`` of a topic (absolute name) in log-time order; [] if absent."""
        if topic not in self._cache:
            self.load([topic])
        return self._cache.get(topic, [])

    # -- what the recording says about itself -----------------------------------------------
    def scenario(self, override=None):
        """The Scenario of the run: ``override`` (a name or path) if given, else the one stored
        in the bag's custom_data (``quad_sitl.scenario_config``), else None."""
        if override:
            return scenario_mod.load(override)
        raw = self.custom.get("quad_sitl.scenario_config")
        if not raw:
            return None
        try:
            data = json.loads(raw)
        except ValueError:
            raise BagError(f"bag {self.path}: custom_data quad_sitl.scenario_config is not "
                           "JSON") from None
        return scenario_mod.from_dict(data, source=f"{self.path} (recorded scenario)")

    def float_custom(self, key):
        try:
            return float(self.custom[key])
        except (KeyError, ValueError):
            return None

    def stamps(self, topic: str) -> np.ndarray:
        """Header stamps (ns) of a header-stamped contract topic (or /clock), in log order;
        empty for a topic without a header. Read from the CDR bytes, without deserializing."""
        if topic not in self.types or not stamped_type(self.types[topic]):
            return np.zeros(0, dtype=np.int64)
        return np.asarray([peek_stamp_ns(d) for _, d in self.raw(topic)], dtype=np.int64)

    def completeness(self):
        """Per stamped contract topic: ``(name, count, unique stamps, period_ns, gaps, dups)``.

        The period is the most common step between consecutive distinct stamps; ``gaps`` counts
        the grid points between the first and last stamp with no message (messages lost between
        publisher and bag), ``dups`` the messages whose stamp was already seen (re-sent ticks).
        """
        rows = []
        for rel in INTERFACE_TYPES:
            full = self.topic(rel)
            if full not in self.types or rel == interface.DIAGNOSTICS:
                continue
            st = self.stamps(full)
            if st.size == 0:
                continue
            uniq = np.unique(st)
            period, gaps = 0, 0
            if uniq.size > 2:
                steps = np.diff(uniq)
                vals, cnt = np.unique(steps, return_counts=True)
                period = int(vals[np.argmax(cnt)])
                if period > 0:
                    gaps = int(np.sum(steps // period - 1))
            rows.append((full, int(st.size), int(uniq.size), period, gaps,
                         int(st.size - uniq.size)))
        return rows
