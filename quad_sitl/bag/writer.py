"""Write ROS 2 bags in the folder layout rosbag2 (Jazzy) writes with MCAP storage.

Layout (what ``ros2 bag record -s mcap`` produces)::

    <path>/metadata.yaml        rosbag2_bagfile_information, version 9
    <path>/<basename>_0.mcap     profile "ros2", one ros2msg schema per type, one channel per
                                 topic (cdr), a "rosbag2" metadata record at close

Crash safety (a design choice of this writer; rosbag2 itself only writes metadata.yaml when
it closes the bag):

* the MCAP chunk in progress is finished and flushed to the OS at least every
  ``flush_interval_s`` seconds (and whenever it exceeds ``chunk_size`` bytes), so a process
  that is killed leaves a file that ends after its last complete chunk -- readable by
  :class:`~quad_sitl.bag.reader.BagReader` (reported as ``truncated``) and recoverable with
  ``mcap recover`` / ``ros2 bag reindex``;
* ``metadata.yaml`` is written when the bag is opened, after every ``create_topic`` and after
  every flush (atomically: temporary file + rename), so a crashed recording still has a valid
  metadata file whose counts describe the messages flushed so far;
* :meth:`BagWriter.close` writes the MCAP summary and the final metadata; it is idempotent and
  runs on leaving a ``with`` block, also when the block raises.

Timestamps are integers in nanoseconds (``log_time_ns`` = receive time, as rosbag2's
``recv_timestamp``; ``publish_time_ns`` defaults to it).
"""

from __future__ import annotations

import operator
import os
import threading
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from .msgdefs import BagError, MessageDefinitionSource, normalize_type_name
from .qos import (
    default_qos_profile,
    dump_yaml,
    normalize_qos_profile,
    qos_from_rclpy,
    qos_profiles_to_yaml,
)

__all__ = ["BagWriter", "DEFAULT_CHUNK_SIZE", "METADATA_VERSION", "build_metadata"]

#: rosbag2 metadata version written (Jazzy).
METADATA_VERSION = 9
#: Default uncompressed MCAP chunk size in bytes (rosbag2's MCAP plugin uses 768 KiB).
DEFAULT_CHUNK_SIZE = 768 * 1024
#: ``starting_time`` of a bag without messages (rosbag2 starts from time_point::max()).
_NO_START = 2**63 - 1
_MAX_TIME = 2**64 - 1
_COMPRESSIONS = ("zstd", "lz4", "none")


def _check_compressor(compression: str) -> None:
    """Fail early, before any file is created, if the chunk compressor is not installed."""
    module = {"zstd": "zstandard", "lz4": "lz4.frame"}.get(compression)
    if module is None:
        return
    try:
        __import__(module)
    except ImportError:
        package = module.split(".")[0]
        raise BagError(
            f"compression {compression!r} needs the {package!r} package: "
            f"pip install {package}, or use compression='none'"
        ) from None


def _as_profiles(qos_profiles: Any) -> list[dict[str, Any]]:
    """Accept None, one profile (dict or rclpy QoSProfile) or an iterable of them."""
    if qos_profiles is None:
        return [default_qos_profile()]
    if isinstance(qos_profiles, Mapping) or hasattr(qos_profiles, "reliability"):
        qos_profiles = [qos_profiles]
    if isinstance(qos_profiles, (str, bytes)) or not isinstance(qos_profiles, Iterable):
        raise BagError(f"invalid qos_profiles {qos_profiles!r}: expected a list of profiles")
    out = []
    for profile in qos_profiles:
        if isinstance(profile, Mapping):
            out.append(normalize_qos_profile(profile))
        elif hasattr(profile, "reliability") and hasattr(profile, "deadline"):
            out.append(qos_from_rclpy(profile))
        else:
            raise BagError(f"invalid QoS profile {profile!r}")
    return out


def build_metadata(
    *,
    file_name: str,
    topics: Iterable[Mapping[str, Any]],
    message_count: int,
    start_ns: int | None,
    end_ns: int | None,
    ros_distro: str = "jazzy",
    custom_data: Mapping[str, str] | None = None,
) -> dict[str, Any]:
    """Return the ``rosbag2_bagfile_information`` map (version 9), keys in rosbag2's order.

    Args:
        file_name: the single MCAP file name, relative to the bag folder.
        topics: maps with ``name, type, offered_qos_profiles (list), type_description_hash,
            message_count``.
        message_count: total number of messages.
        start_ns: earliest log time in nanoseconds (None if no messages).
        end_ns: latest log time in nanoseconds (None if no messages).
        ros_distro: value of ``ros_distro``.
        custom_data: ``custom_data`` (string to string); written as null when empty.
    """
    if start_ns is None or end_ns is None:
        start, duration = _NO_START, 0
    else:
        start, duration = start_ns, max(0, end_ns - start_ns)
    return {
        "version": METADATA_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": message_count,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t["name"],
                    "type": t["type"],
                    "serialization_format": "cdr",
                    "offered_qos_profiles": list(t["offered_qos_profiles"]),
                    "type_description_hash": t["type_description_hash"],
                },
                "message_count": t["message_count"],
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [
            {
                "path": file_name,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": duration},
                "message_count": message_count,
            }
        ],
        "custom_data": dict(custom_data) if custom_data else None,
        "ros_distro": ros_distro,
    }


class BagWriter:
    """Write a rosbag2 (Jazzy) MCAP bag folder from already serialized (CDR) messages.

    Args:
        path: the bag folder to create. It must not exist (an existing empty folder is
            accepted). The MCAP file is ``<path>/<basename>_0.mcap``.
        chunk_size: uncompressed MCAP chunk size in bytes after which a chunk is written.
        compression: MCAP chunk compression, ``'zstd'`` (needs the ``zstandard`` package),
            ``'lz4'`` (needs ``lz4``) or ``'none'``.
        flush_interval_s: finish and flush the current chunk and rewrite metadata.yaml at
            least this often, in seconds of wall-clock time (checked on every write); 0
            flushes after every message; None only flushes on full chunks and at close.
        fsync: also ``os.fsync`` the files on every flush (survives power loss, slower).
        ros_distro: value written as ``ros_distro``.
        custom_data: ``custom_data`` map (str to str) of metadata.yaml.

    Raises:
        BagError: the folder exists and is not empty, bad arguments, missing compressor.

    Example::

        with BagWriter("/tmp/run1") as bag:
            bag.create_topic("/odom", "nav_msgs/msg/Odometry")
            bag.write("/odom", serialize_message(msg), log_time_ns)
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        compression: str = "zstd",
        flush_interval_s: float | None = 1.0,
        fsync: bool = False,
        ros_distro: str = "jazzy",
        custom_data: Mapping[str, str] | None = None,
    ) -> None:
        try:
            from mcap.writer import CompressionType, Writer
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise BagError(f"BagWriter needs the 'mcap' package: {exc}") from None

        compression = str(compression).lower()
        if compression not in _COMPRESSIONS:
            raise BagError(f"unknown compression {compression!r}: use one of {_COMPRESSIONS}")
        _check_compressor(compression)
        if not isinstance(chunk_size, int) or chunk_size <= 0:
            raise BagError(f"chunk_size must be a positive number of bytes, got {chunk_size!r}")
        if flush_interval_s is not None and flush_interval_s < 0:
            raise BagError(f"flush_interval_s must be >= 0 or None, got {flush_interval_s!r}")
        if custom_data is not None:
            bad = {k: v for k, v in custom_data.items() if not isinstance(v, str)}
            if bad or not all(isinstance(k, str) for k in custom_data):
                raise BagError(f"custom_data must map str to str, got {dict(custom_data)!r}")

        self._path = Path(path)
        if self._path.exists():
            if not self._path.is_dir():
                raise BagError(f"bag path exists and is not a folder: {self._path}")
            if any(self._path.iterdir()):
                raise BagError(f"bag folder already exists and is not empty: {self._path}")
        name = self._path.resolve().name or "bag"
        self._file_name = f"{name}_0.mcap"
        self._mcap_path = self._path / self._file_name
        self._metadata_path = self._path / "metadata.yaml"
        self._flush_interval_s = flush_interval_s
        self._fsync = fsync
        self._ros_distro = ros_distro
        self._custom_data = dict(custom_data or {})
        self._definitions = MessageDefinitionSource()
        self._lock = threading.RLock()
        self._topics: dict[str, dict[str, Any]] = {}
        self._schema_ids: dict[str, int] = {}
        self._message_count = 0
        self._start_ns: int | None = None
        self._end_ns: int | None = None
        self._closed = False

        self._path.mkdir(parents=True, exist_ok=True)
        self._stream = open(self._mcap_path, "xb")  # closed in close()
        kind = {
            "zstd": CompressionType.ZSTD,
            "lz4": CompressionType.LZ4,
            "none": CompressionType.NONE,
        }[compression]
        self._mcap = Writer(self._stream, chunk_size=chunk_size, compression=kind, enable_crcs=True)
        self._mcap.start(profile="ros2", library="quad_sitl.bag (mcap python)")
        self._stream.flush()
        self._last_flush = time.monotonic()
        self._write_metadata_file()

    # -- properties ------------------------------------------------------------------------

    @property
    def path(self) -> Path:
        """The bag folder."""
        return self._path

    @property
    def mcap_path(self) -> Path:
        """The MCAP file inside the bag folder."""
        return self._mcap_path

    @property
    def message_count(self) -> int:
        """Number of messages written so far."""
        return self._message_count

    @property
    def topic_message_counts(self) -> dict[str, int]:
        """Messages written so far, per topic name."""
        with self._lock:
            return {name: t["message_count"] for name, t in self._topics.items()}

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has run."""
        return self._closed

    # -- writing ---------------------------------------------------------------------------

    def create_topic(
        self,
        name: str,
        type: str,  # the rosbag2 field name; shadows the builtin inside this method
        qos_profiles: Any = None,
        *,
        definition: str | None = None,
        type_hash: str | None = None,
    ) -> None:
        """Declare a topic before writing to it.

        Args:
            name: topic name, e.g. ``/odom``.
            type: message type ``pkg/msg/Name`` (``pkg/Name`` accepted).
            qos_profiles: offered QoS: a list of profile dicts or ``rclpy.qos.QoSProfile``
                objects (or one of them); None gives one :func:`default_qos_profile`.
            definition: ros2msg schema text to store instead of the one built from the
                installed ``.msg`` files (for types that are not installed).
            type_hash: RIHS01 hash to store instead of the installed one.

        Creating the same topic again with the same type is a no-op (as in rosbag2).

        Raises:
            BagError: closed bag, bad name, unknown message type, same topic with other type.
        """
        if not isinstance(name, str) or not name or any(c.isspace() for c in name):
            raise BagError(f"invalid topic name {name!r}")
        parts = str(type).strip().split("/")
        if len(parts) == 3 and parts[1] in ("srv", "action") and all(parts):
            # a service-event (pkg/srv/Name_Event) or action topic, as rosbag2 records them
            if definition is None:
                raise BagError(f"unknown message type {type!r} for topic {name}: a {parts[1]} "
                               "type (e.g. of a service-event topic) needs definition=")
            full_type = "/".join(parts)
        else:
            package, short = normalize_type_name(type)
            full_type = f"{package}/msg/{short}"
        profiles = _as_profiles(qos_profiles)
        with self._lock:
            self._check_open()
            existing = self._topics.get(name)
            if existing is not None:
                if existing["type"] != full_type:
                    raise BagError(
                        f"topic {name} already exists with type {existing['type']}, not {full_type}"
                    )
                return
            if definition is None:
                msgdef = self._definitions.get(full_type)
                text, digest = msgdef.text, msgdef.type_hash
            else:
                text, digest = definition, ""
            if type_hash is not None:
                digest = type_hash
            schema_id = self._schema_ids.get(full_type)
            if schema_id is None:
                schema_id = self._mcap.register_schema(
                    name=full_type, encoding="ros2msg", data=text.encode("utf-8")
                )
                self._schema_ids[full_type] = schema_id
            channel_id = self._mcap.register_channel(
                topic=name,
                message_encoding="cdr",
                schema_id=schema_id,
                metadata={
                    "offered_qos_profiles": qos_profiles_to_yaml(profiles),
                    "topic_type_hash": digest,
                },
            )
            self._topics[name] = {
                "name": name,
                "type": full_type,
                "offered_qos_profiles": profiles,
                "type_description_hash": digest,
                "message_count": 0,
                "channel_id": channel_id,
            }
            self._write_metadata_file()

    def write(
        self,
        topic: str,
        cdr_bytes: bytes | bytearray | memoryview,
        log_time_ns: int,
        publish_time_ns: int | None = None,
    ) -> None:
        """Append one serialized message.

        Args:
            topic: a topic declared with :meth:`create_topic`.
            cdr_bytes: the CDR serialization (``rclpy.serialization.serialize_message``).
            log_time_ns: receive time in nanoseconds (any epoch; usually Unix time or sim
                time). Messages need not be in time order.
            publish_time_ns: publish time in nanoseconds; defaults to ``log_time_ns``.

        Raises:
            BagError: closed bag, unknown topic, bad data or timestamps.
        """
        if not isinstance(cdr_bytes, (bytes, bytearray, memoryview)):
            raise BagError(f"message data must be bytes, got {type(cdr_bytes).__name__}")
        log_time = self._timestamp(log_time_ns, "log_time_ns")
        publish_time = (
            log_time
            if publish_time_ns is None
            else self._timestamp(publish_time_ns, "publish_time_ns")
        )
        data = bytes(cdr_bytes)
        with self._lock:
            self._check_open()
            info = self._topics.get(topic)
            if info is None:
                raise BagError(f"unknown topic {topic!r}: call create_topic() first")
            self._mcap.add_message(
                channel_id=info["channel_id"],
                log_time=log_time,
                data=data,
                publish_time=publish_time,
            )
            info["message_count"] += 1
            self._message_count += 1
            if self._start_ns is None or log_time < self._start_ns:
                self._start_ns = log_time
            if self._end_ns is None or log_time > self._end_ns:
                self._end_ns = log_time
            interval = self._flush_interval_s
            if interval is not None and time.monotonic() - self._last_flush >= interval:
                self._flush_locked()

    def flush(self) -> None:
        """Finish the current chunk, flush it to the OS and rewrite metadata.yaml."""
        with self._lock:
            self._check_open()
            self._flush_locked()

    def close(self) -> None:
        """Write the MCAP summary and the final metadata.yaml. Safe to call twice."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            try:
                self._mcap.add_metadata(
                    "rosbag2", {"serialized_metadata": dump_yaml(self._metadata()).rstrip("\n")}
                )
                self._mcap.finish()
                self._stream.flush()
                if self._fsync:
                    os.fsync(self._stream.fileno())
            finally:
                self._stream.close()
            self._write_metadata_file()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    # -- internals -------------------------------------------------------------------------

    @staticmethod
    def _timestamp(value: Any, what: str) -> int:
        try:
            stamp = operator.index(value)
        except TypeError:
            raise BagError(
                f"{what} must be an integer number of nanoseconds, got {value!r}"
            ) from None
        if not 0 <= stamp <= _MAX_TIME:
            raise BagError(f"{what} out of range [0, 2**64): {stamp}")
        return stamp

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f"bag {self._path} is closed")

    def _flush_locked(self) -> None:
        self._mcap.flush()
        self._stream.flush()
        if self._fsync:
            os.fsync(self._stream.fileno())
        self._last_flush = time.monotonic()
        self._write_metadata_file()

    def _metadata(self) -> dict[str, Any]:
        return build_metadata(
            file_name=self._file_name,
            topics=self._topics.values(),
            message_count=self._message_count,
            start_ns=self._start_ns,
            end_ns=self._end_ns,
            ros_distro=self._ros_distro,
            custom_data=self._custom_data,
        )

    def _write_metadata_file(self) -> None:
        text = dump_yaml({"rosbag2_bagfile_information": self._metadata()})
        tmp = self._metadata_path.with_name("metadata.yaml.tmp")
        with open(tmp, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            if self._fsync:
                os.fsync(handle.fileno())
        os.replace(tmp, self._metadata_path)
