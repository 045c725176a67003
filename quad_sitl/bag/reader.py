"""Read ROS 2 bags written by rosbag2 (MCAP storage), by rosbags, or by :class:`BagWriter`.

``BagReader(path)`` reads ``<path>/metadata.yaml`` and indexes every MCAP file it lists:

* a complete file is indexed from its MCAP summary (chunk indexes, channels, statistics);
* a file without a usable summary -- typically the file of a killed recording, which ends
  after its last complete chunk or in the middle of one -- is scanned record by record up to
  the first incomplete record. The reader then sets :attr:`BagReader.truncated`, lists the
  reasons in :attr:`BagReader.problems` and emits a :class:`BagTruncatedWarning`; the messages
  of every complete chunk are readable.

Damage that is not a cut-off end (a complete chunk whose data does not decompress, fails its
CRC or does not parse) raises :class:`BagError` with a one-line message naming the file and
byte offset.

:meth:`BagReader.messages` yields :class:`BagMessage` tuples in log-time order (ties in file
order) across all files; times are integers in nanoseconds.
"""

from __future__ import annotations

import heapq
import importlib
import io
import os
import struct
import warnings
import zlib
from collections.abc import Iterable, Iterator
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path, PurePath
from typing import Any, NamedTuple

import yaml

from .msgdefs import BagError, normalize_type_name
from .qos import qos_profiles_from_yaml

__all__ = [
    "BagMessage",
    "BagReader",
    "BagTruncatedWarning",
    "TopicInfo",
    "deserialize_message",
    "get_message_class",
]

_MAGIC = b"\x89MCAP0\r\n"
#: rosbag2 metadata versions this reader knows (rosbag2_storage/yaml.hpp; 4-9 are tested).
MIN_VERSION, MAX_VERSION = 1, 9
_RECORD_PREFIX = 9  # opcode (1 byte) + record length (8 bytes)
_FOOTER_BODY = 20
_OP_HEADER = 0x01
_OP_FOOTER = 0x02
_OP_SCHEMA = 0x03
_OP_CHANNEL = 0x04
_OP_MESSAGE = 0x05
_OP_CHUNK = 0x06
_OP_CHUNK_INDEX = 0x08
_OP_STATISTICS = 0x0B
_OP_METADATA = 0x0C
_OP_DATA_END = 0x0F


_PREFIX = struct.Struct("<BQ")
_CHUNK_HEAD = struct.Struct("<QQQII")  # start, end, uncompressed size and crc, compression len
_U64 = struct.Struct("<Q")
_MSG_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time


class _Msg(NamedTuple):
    """A Message record read from a chunk (the fields of mcap.records.Message used here)."""

    channel_id: int
    log_time: int
    publish_time: int
    data: Any


class BagTruncatedWarning(UserWarning):
    """A bag file ends early (killed writer); only the complete part is read."""


class TopicInfo(NamedTuple):
    """One topic of a bag.

    Attributes:
        name: topic name.
        type: ``pkg/msg/Name``.
        serialization_format: ``cdr``.
        offered_qos_profiles: list of QoS profile dicts (see :mod:`quad_sitl.bag.qos`).
        type_description_hash: ``RIHS01_...`` or ''.
        message_count: messages readable from the files (metadata.yaml's count if the
            files carry no statistics).
    """

    name: str
    type: str
    serialization_format: str
    offered_qos_profiles: list
    type_description_hash: str
    message_count: int


class BagMessage(NamedTuple):
    """One message: topic, type ``pkg/msg/Name``, CDR bytes, times in nanoseconds."""

    topic: str
    type: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int

    def deserialize(self) -> Any:
        """Deserialize with rclpy (see :func:`deserialize_message`)."""
        return deserialize_message(self.data, self.type)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def get_message_class(type_name: str) -> type:
    """Import the rclpy message class of ``pkg/msg/Name``.

    Uses ``rosidl_runtime_py.utilities.get_message`` when installed, else ``importlib``.

    Raises:
        BagError: the type cannot be imported.
    """
    parts = type_name.strip().split("/") if isinstance(type_name, str) else []
    if len(parts) == 3 and parts[1] in ("srv", "action") and all(parts):
        # service-event (pkg/srv/Name_Event) and action feedback/status topics
        try:
            return getattr(importlib.import_module(f"{parts[0]}.{parts[1]}"), parts[2])
        except (ImportError, AttributeError, ValueError) as exc:
            raise BagError(f"cannot import message type {type_name}: {_one_line(exc)}") from None
    package, name = normalize_type_name(type_name)
    try:
        from rosidl_runtime_py.utilities import get_message
    except ImportError:
        get_message = None
    try:
        if get_message is not None:
            return get_message(f"{package}/msg/{name}")
        return getattr(importlib.import_module(f"{package}.msg"), name)
    except (ImportError, AttributeError, ValueError) as exc:
        raise BagError(
            f"cannot import message type {package}/msg/{name}: {_one_line(exc)}"
        ) from None


def deserialize_message(data: bytes, msg_type: str | type) -> Any:
    """Deserialize CDR bytes into an rclpy message (imports rclpy lazily).

    Args:
        data: CDR bytes as stored in the bag.
        msg_type: ``pkg/msg/Name`` or the message class.

    Raises:
        BagError: rclpy missing, unknown type, or bytes that do not deserialize.
    """
    try:
        from rclpy.serialization import deserialize_message as rclpy_deserialize
    except ImportError as exc:
        raise BagError(f"deserializing needs rclpy: {_one_line(exc)}") from None
    cls = get_message_class(msg_type) if isinstance(msg_type, str) else msg_type
    try:
        return rclpy_deserialize(bytes(data), cls)
    except Exception as exc:  # rclpy raises various types for bad CDR
        raise BagError(f"cannot deserialize {cls.__name__}: {_one_line(exc)}") from None


@dataclass
class _ChunkRef:
    offset: int  # byte offset of the chunk record (its opcode)
    start_ns: int
    channel_ids: frozenset | None  # channels with messages in the chunk, if known


@dataclass
class _FileIndex:
    path: Path
    schemas: dict = field(default_factory=dict)
    channels: dict = field(default_factory=dict)
    chunks: list = field(default_factory=list)
    loose: list = field(default_factory=list)  # (offset, Message) outside chunks
    counts: dict | None = None  # channel id -> message count
    truncated: bool = False
    problems: list = field(default_factory=list)
    blob: bytes | None = None  # the decompressed file (rosbag2 compression_mode file)

    def open(self) -> Any:
        return io.BytesIO(self.blob) if self.blob is not None else open(self.path, "rb")


def _records(buffer: bytes, base: int, where: str) -> Iterator[tuple[int, int, bytes]]:
    """Yield ``(offset, opcode, body)`` of the complete records in ``buffer``."""
    pos = 0
    while pos < len(buffer):
        if len(buffer) - pos < _RECORD_PREFIX:
            raise BagError(f"corrupt MCAP {where} at byte {base + pos}: record header cut off")
        opcode = buffer[pos]
        length = int.from_bytes(buffer[pos + 1 : pos + _RECORD_PREFIX], "little")
        end = pos + _RECORD_PREFIX + length
        if end > len(buffer):
            raise BagError(f"corrupt MCAP {where} at byte {base + pos}: record exceeds section")
        yield base + pos, opcode, buffer[pos + _RECORD_PREFIX : end]
        pos = end


def _parse(cls: Any, body: bytes, *args: Any) -> Any:
    from mcap.data_stream import ReadDataStream

    return cls.read(ReadDataStream(io.BytesIO(body)), *args)


class BagReader:
    """Read a rosbag2 bag folder with MCAP storage.

    Args:
        path: the bag folder (the one holding ``metadata.yaml``).
        validate_crcs: check chunk CRCs where the writer stored them.

    Attributes:
        path: the bag folder.
        metadata: the ``rosbag2_bagfile_information`` map of metadata.yaml.
        truncated: True if some file ends early (see :class:`BagTruncatedWarning`).
        problems: one line per defect found while indexing (empty for a sound bag).

    Raises:
        BagError: not a folder, no metadata.yaml, unparsable YAML, storage other than mcap,
            missing or non-MCAP files, corrupt records.
    """

    def __init__(self, path: str | os.PathLike[str], *, validate_crcs: bool = True) -> None:
        self.path = Path(path)
        self._validate_crcs = validate_crcs
        self._channel_cache: dict[tuple[int, int], tuple[str, str]] = {}
        self.metadata = self._read_metadata()
        self._files = [self._index_file(p) for p in self._file_paths()]
        self.problems: list[str] = [p for f in self._files for p in f.problems]
        self.truncated = any(f.truncated for f in self._files)
        self._topics = self._collect_topics()
        if self.truncated:
            warnings.warn(
                f"bag {self.path} is truncated ({'; '.join(self.problems)}); "
                f"reading the {self.message_count} complete messages",
                BagTruncatedWarning,
                stacklevel=2,
            )

    # -- metadata ----------------------------------------------------------------------------

    def _read_metadata(self) -> dict:
        if not self.path.exists():
            raise BagError(f"bag not found: {self.path}")
        if not self.path.is_dir():
            hint = " (pass the folder that holds metadata.yaml)" if self.path.suffix else ""
            raise BagError(f"not a bag folder: {self.path} is a file{hint}")
        meta_path = self.path / "metadata.yaml"
        if not meta_path.is_file():
            raise BagError(f"not a rosbag2 bag: {self.path} has no metadata.yaml")
        try:
            document = yaml.safe_load(meta_path.read_text(encoding="utf-8"))
        except (yaml.YAMLError, UnicodeDecodeError) as exc:
            raise BagError(f"cannot parse {meta_path}: {_one_line(exc)}") from None
        except OSError as exc:
            raise BagError(f"cannot read {meta_path}: {_one_line(exc)}") from None
        info = document.get("rosbag2_bagfile_information") if isinstance(document, dict) else None
        if not isinstance(info, dict):
            raise BagError(f"invalid {meta_path}: no 'rosbag2_bagfile_information' map")
        for key in ("version", "storage_identifier", "relative_file_paths"):
            if key not in info:
                raise BagError(f"invalid {meta_path}: missing key {key!r}")
        version = info["version"]
        if isinstance(version, bool) or not isinstance(version, int) or version < 1:
            raise BagError(f"invalid {meta_path}: version {version!r} is not a rosbag2 metadata "
                           f"version (an integer; {MIN_VERSION} to {MAX_VERSION} are read)")
        if version > MAX_VERSION:
            warnings.warn(f"{meta_path}: metadata version {version} is newer than {MAX_VERSION}, "
                          "the newest this reader knows; reading it as version "
                          f"{MAX_VERSION}", UserWarning, stacklevel=3)
        storage = info["storage_identifier"]
        if storage != "mcap":
            raise BagError(
                f"unsupported storage {storage!r} in {meta_path}: only 'mcap' bags are readable"
            )
        mode = str(info.get("compression_mode") or "").strip().lower()
        fmt = str(info.get("compression_format") or "").strip().lower()
        if mode in ("none",):
            mode = ""
        if mode not in ("", "file", "message"):
            raise BagError(f"unsupported rosbag2 compression_mode {mode!r} in {meta_path} "
                           "(accepted: '', none, file, message)")
        if mode and fmt != "zstd":
            raise BagError(f"unsupported rosbag2 compression_format {fmt!r} in {meta_path} "
                           "(accepted with compression_mode file or message: zstd)")
        self.compression_mode, self.compression_format = mode, (fmt if mode else "")
        if not isinstance(info["relative_file_paths"], list) or not isinstance(
            info.get("topics_with_message_count") or [], list
        ):
            raise BagError(f"invalid {meta_path}: file and topic lists must be YAML lists")
        for key in ("duration", "starting_time"):
            value = info.get(key)
            inner = "nanoseconds" if key == "duration" else "nanoseconds_since_epoch"
            if value is not None and not (isinstance(value, dict)
                                          and isinstance(value.get(inner, 0), int)):
                raise BagError(f"invalid {meta_path}: {key} must be a map {{{inner}: int}}, "
                               f"got {value!r}")
        if "message_count" in info and not isinstance(info["message_count"], int):
            raise BagError(f"invalid {meta_path}: message_count must be an integer")
        return info

    def _file_paths(self) -> list[Path]:
        paths = [self.path / PurePath(str(p)).name for p in self.metadata["relative_file_paths"]]
        missing = [str(p) for p in paths if not p.is_file()]
        if missing:
            raise BagError(f"bag file(s) listed in metadata.yaml are missing: {', '.join(missing)}")
        return paths

    # -- indexing ----------------------------------------------------------------------------

    def _index_file(self, path: Path) -> _FileIndex:
        try:
            return self._index_open_file(path)
        except OSError as exc:
            raise BagError(f"cannot read {path}: {_one_line(exc)}") from None

    def _index_open_file(self, path: Path) -> _FileIndex:
        index = _FileIndex(path=path)
        if self.compression_mode == "file":
            index.blob = _zstd_decompress(path.read_bytes(), f"file {path}")
        with index.open() as handle:
            size = len(index.blob) if index.blob is not None else os.fstat(handle.fileno()).st_size
            head = handle.read(len(_MAGIC))
            if head != _MAGIC:
                if len(head) < len(_MAGIC) and _MAGIC.startswith(head):
                    index.truncated = True
                    index.counts = {}
                    index.problems.append(f"{path.name}: ends before the MCAP header")
                    return index
                raise BagError(f"not an MCAP file (bad magic): {path}")
            reason = self._index_from_summary(handle, size, index)
            if reason is not None:
                self._index_by_scan(handle, size, index)
        return index

    def _index_from_summary(self, handle: Any, size: int, index: _FileIndex) -> str | None:
        """Fill ``index`` from the summary section; return why not, or None on success."""
        from mcap.records import Channel, ChunkIndex, Footer, Schema, Statistics

        footer_at = size - len(_MAGIC) - _RECORD_PREFIX - _FOOTER_BODY
        if footer_at < len(_MAGIC):
            return "too short for a footer"
        handle.seek(size - len(_MAGIC))
        if handle.read(len(_MAGIC)) != _MAGIC:
            return "no footer"
        handle.seek(footer_at)
        prefix = handle.read(_RECORD_PREFIX)
        if prefix[0] != _OP_FOOTER or int.from_bytes(prefix[1:], "little") != _FOOTER_BODY:
            return "no footer"
        footer = _parse(Footer, handle.read(_FOOTER_BODY))
        if footer.summary_start == 0:
            return "no summary"
        if not len(_MAGIC) <= footer.summary_start <= footer_at:
            index.problems.append(f"{index.path.name}: bad summary offset, scanned the file")
            return "bad summary offset"
        handle.seek(footer.summary_start)
        summary = handle.read(footer_at - footer.summary_start)
        if footer.summary_crc and self._validate_crcs:
            crc = zlib.crc32(prefix + _parse_footer_head(footer), zlib.crc32(summary))
            if crc != footer.summary_crc:
                index.problems.append(f"{index.path.name}: summary CRC mismatch, scanned the file")
                return "summary crc"
        chunks: list[_ChunkRef] = []
        statistics = None
        try:
            for _, opcode, body in _records(summary, footer.summary_start, "summary"):
                if opcode == _OP_SCHEMA:
                    schema = _parse(Schema, body)
                    index.schemas[schema.id] = schema
                elif opcode == _OP_CHANNEL:
                    channel = _parse(Channel, body)
                    index.channels[channel.id] = channel
                elif opcode == _OP_CHUNK_INDEX:
                    ci = _parse(ChunkIndex, body)
                    ids = frozenset(ci.message_index_offsets) or None
                    chunks.append(_ChunkRef(ci.chunk_start_offset, ci.message_start_time, ids))
                elif opcode == _OP_STATISTICS:
                    statistics = _parse(Statistics, body)
        except Exception as exc:  # any parse failure of the summary: fall back to a scan
            index.schemas.clear()
            index.channels.clear()
            index.problems.append(f"{index.path.name}: unreadable summary ({_one_line(exc)})")
            return "bad summary"
        referenced = set().union(*(c.channel_ids or () for c in chunks))
        if (not chunks and (statistics is None or statistics.message_count)) or (
            chunks and (not index.channels or referenced - set(index.channels))
        ):
            # no chunk index, or channels missing from the summary: read the data section
            index.schemas.clear()
            index.channels.clear()
            return "incomplete summary"
        index.chunks = chunks
        if statistics is not None:
            index.counts = dict(statistics.channel_message_counts)
        return None

    def _index_by_scan(self, handle: Any, size: int, index: _FileIndex) -> None:
        """Index a file by reading its records in order, stopping at a cut-off record."""
        from mcap.records import Channel, Chunk, Message, Schema

        name = index.path.name
        counts: dict[int, int] = {}
        pos = len(_MAGIC)
        while True:
            if pos >= size:
                index.truncated = True
                index.problems.append(f"{name}: ends at byte {size} without MCAP footer")
                break
            handle.seek(pos)
            prefix = handle.read(_RECORD_PREFIX)
            if len(prefix) < _RECORD_PREFIX:
                index.truncated = True
                index.problems.append(f"{name}: record header at byte {pos} is cut off")
                break
            opcode = prefix[0]
            length = int.from_bytes(prefix[1:], "little")
            end = pos + _RECORD_PREFIX + length
            if opcode == 0:
                index.truncated = True
                index.problems.append(f"{name}: invalid bytes from byte {pos} to the end")
                break
            if end > size:
                index.truncated = True
                index.problems.append(
                    f"{name}: record at byte {pos} is cut off ({size - pos} of {end - pos} bytes)"
                )
                break
            if opcode == _OP_FOOTER:
                break
            if opcode not in (_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK):
                pos = end
                continue
            body = handle.read(length)
            try:
                if opcode == _OP_SCHEMA:
                    schema = _parse(Schema, body)
                    index.schemas[schema.id] = schema
                elif opcode == _OP_CHANNEL:
                    channel = _parse(Channel, body)
                    index.channels[channel.id] = channel
                elif opcode == _OP_MESSAGE:
                    message = _parse(Message, body, length)
                    index.loose.append((pos, message))
                    counts[message.channel_id] = counts.get(message.channel_id, 0) + 1
            except Exception as exc:  # a complete record that does not parse is damage
                raise BagError(
                    f"corrupt MCAP record at byte {pos} of {index.path}: {_one_line(exc)}"
                ) from None
            if opcode == _OP_CHUNK:
                try:
                    chunk = _parse(Chunk, body)
                except Exception as exc:
                    raise BagError(
                        f"corrupt MCAP chunk at byte {pos} of {index.path}: {_one_line(exc)}"
                    ) from None
                ids: set[int] = set()
                start = None
                for record in self._chunk_records(chunk, index.path, pos):
                    if isinstance(record, Schema):
                        index.schemas[record.id] = record
                    elif isinstance(record, Channel):
                        index.channels[record.id] = record
                    elif isinstance(record, Message):
                        ids.add(record.channel_id)
                        counts[record.channel_id] = counts.get(record.channel_id, 0) + 1
                        start = record.log_time if start is None else min(start, record.log_time)
                if start is not None:
                    index.chunks.append(_ChunkRef(pos, start, frozenset(ids)))
            pos = end
        index.counts = counts

    def _chunk_records(self, chunk: Any, path: Path, offset: int) -> list:
        from mcap.stream_reader import breakup_chunk

        try:
            return breakup_chunk(chunk, validate_crc=self._validate_crcs)
        except Exception as exc:  # zstd/lz4/CRC/struct errors all mean a damaged chunk
            raise BagError(
                f"corrupt MCAP chunk at byte {offset} of {path}: {_one_line(exc)}"
            ) from None

    def _chunk_messages(self, handle: Any, index: _FileIndex, ref: _ChunkRef) -> list:
        """The Message records of one chunk as :class:`_Msg` (parsed with struct: several
        times faster than mcap's record classes; what a report of a long bag spends its time
        on). Other records in the chunk (schemas, channels) were indexed before."""
        handle.seek(ref.offset)
        prefix = handle.read(_RECORD_PREFIX)
        length = int.from_bytes(prefix[1:], "little") if len(prefix) == _RECORD_PREFIX else -1
        body = handle.read(length) if length >= 0 else b""
        where = f"MCAP chunk at byte {ref.offset} of {index.path}"
        if prefix[:1] != bytes([_OP_CHUNK]) or len(body) != length:
            raise BagError(f"corrupt MCAP chunk index: no chunk at byte {ref.offset} of "
                           f"{index.path}")
        try:
            _, _, usize, ucrc, clen = _CHUNK_HEAD.unpack_from(body, 0)
            pos = _CHUNK_HEAD.size
            compression = body[pos:pos + clen].decode()
            pos += clen
            (dlen,) = _U64.unpack_from(body, pos)
            pos += 8
            data = body[pos:pos + dlen]
            if len(data) != dlen:
                raise ValueError("chunk data cut off")
            if compression == "zstd":
                import zstandard

                data = zstandard.ZstdDecompressor().decompress(data, max_output_size=usize)
            elif compression == "lz4":
                import lz4.frame

                data = lz4.frame.decompress(data)
            elif compression:
                raise ValueError(f"unknown chunk compression {compression!r}")
        except ImportError as exc:
            raise BagError(f"{where}: cannot decompress ({_one_line(exc)})") from None
        except Exception as exc:  # zstd/lz4/struct errors all mean a damaged chunk
            raise BagError(f"corrupt {where}: {_one_line(exc)}") from None
        if self._validate_crcs and ucrc and zlib.crc32(data) != ucrc:
            raise BagError(f"corrupt {where}: CRC mismatch")
        out = []
        view = memoryview(data)
        pos, end = 0, len(data)
        try:
            while pos < end:
                opcode, rlen = _PREFIX.unpack_from(data, pos)
                body_at = pos + _RECORD_PREFIX
                if body_at + rlen > end:
                    raise ValueError(f"record at {pos} exceeds the chunk")
                if opcode == _OP_MESSAGE:
                    cid, _, log_t, pub_t = _MSG_HEAD.unpack_from(data, body_at)
                    out.append(_Msg(cid, log_t, pub_t, view[body_at + _MSG_HEAD.size:
                                                           body_at + rlen]))
                pos = body_at + rlen
        except (ValueError, struct.error) as exc:
            raise BagError(f"corrupt {where}: {_one_line(exc)}") from None
        return out

    # -- topics ------------------------------------------------------------------------------

    def _collect_topics(self) -> dict[str, TopicInfo]:
        counted = all(f.counts is not None for f in self._files)
        file_counts: dict[str, int] = {}
        channel_topics: dict[str, Any] = {}
        for index in self._files:
            for cid, channel in index.channels.items():
                channel_topics.setdefault(channel.topic, (index, channel))
                if counted:
                    file_counts[channel.topic] = file_counts.get(channel.topic, 0) + (
                        index.counts.get(cid, 0)
                    )
        topics: dict[str, TopicInfo] = {}
        for entry in self.metadata.get("topics_with_message_count") or []:
            try:
                meta = entry["topic_metadata"]
                name = str(meta["name"])
                profiles = qos_profiles_from_yaml(meta.get("offered_qos_profiles"))
                count = int(entry.get("message_count", 0))
                info = TopicInfo(
                    name=name,
                    type=str(meta["type"]),
                    serialization_format=str(meta.get("serialization_format", "cdr")),
                    offered_qos_profiles=profiles,
                    type_description_hash=str(meta.get("type_description_hash", "")),
                    message_count=file_counts.get(name, 0) if counted else count,
                )
            except (KeyError, TypeError, ValueError) as exc:
                raise BagError(
                    f"invalid topic entry in {self.path / 'metadata.yaml'}: {_one_line(exc)}"
                ) from None
            except BagError as exc:  # a QoS profile
                raise BagError(f"invalid topic entry {name!r} in "
                               f"{self.path / 'metadata.yaml'}: {exc}") from None
            topics[name] = info
        for name, (index, channel) in channel_topics.items():
            if name in topics:
                continue
            schema = index.schemas.get(channel.schema_id)
            try:
                profiles = qos_profiles_from_yaml(channel.metadata.get("offered_qos_profiles"))
            except BagError:
                profiles = []
            topics[name] = TopicInfo(
                name=name,
                type=schema.name if schema is not None else "",
                serialization_format=channel.message_encoding,
                offered_qos_profiles=profiles,
                type_description_hash=channel.metadata.get("topic_type_hash", ""),
                message_count=file_counts.get(name, 0),
            )
        return topics

    @property
    def topics(self) -> list[TopicInfo]:
        """All topics (metadata.yaml first, then topics only found in the MCAP files)."""
        return list(self._topics.values())

    def topic(self, name: str) -> TopicInfo:
        """Return one topic's :class:`TopicInfo`.

        Raises:
            BagError: no such topic.
        """
        try:
            return self._topics[name]
        except KeyError:
            raise BagError(f"topic {name!r} is not in bag {self.path}") from None

    @property
    def message_count(self) -> int:
        """Number of readable messages (sum over topics)."""
        return sum(t.message_count for t in self._topics.values())

    @property
    def ros_distro(self) -> str:
        """``ros_distro`` of metadata.yaml ('' if absent)."""
        return str(self.metadata.get("ros_distro") or "")

    # -- messages ----------------------------------------------------------------------------

    def messages(self, topics: Iterable[str] | str | None = None) -> Iterator[BagMessage]:
        """Yield messages in log-time order (file order for equal times).

        Args:
            topics: only these topic names (a name or an iterable); None for all.

        Raises:
            BagError: a requested topic is not in the bag; a damaged chunk.
        """
        wanted = None
        if topics is not None:
            wanted = {topics} if isinstance(topics, str) else set(topics)
            unknown = sorted(wanted - set(self._topics))
            if unknown:
                raise BagError(f"topic(s) not in bag {self.path}: {', '.join(unknown)}")
        return self._iter_messages(wanted)

    def __iter__(self) -> Iterator[BagMessage]:
        return self.messages()

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc_info: object) -> None:
        return None

    def _iter_messages(self, wanted: set[str] | None) -> Iterator[BagMessage]:
        heap: list[tuple] = []
        selected: list[set[int]] = []
        for file_no, index in enumerate(self._files):
            ids = {
                cid for cid, ch in index.channels.items() if wanted is None or ch.topic in wanted
            }
            selected.append(ids)
            for ref in index.chunks:
                if ref.channel_ids is None or ref.channel_ids & ids:
                    heap.append((ref.start_ns, file_no, ref.offset, -1, ref))
            for offset, message in index.loose:
                if message.channel_id in ids:
                    heap.append((message.log_time, file_no, offset, 0, message))
        heapq.heapify(heap)
        with ExitStack() as stack:
            handles: dict[int, Any] = {}
            while heap:
                _, file_no, offset, position, item = heapq.heappop(heap)
                index = self._files[file_no]
                if position >= 0:
                    yield self._bag_message(index, item)
                    continue
                if file_no not in handles:
                    handles[file_no] = stack.enter_context(index.open())
                records = self._chunk_messages(handles[file_no], index, item)
                wanted_ids = selected[file_no]
                for number, record in enumerate(records):
                    if record.channel_id in wanted_ids:
                        heapq.heappush(heap, (record.log_time, file_no, offset, number, record))

    def _channel_topic(self, index: _FileIndex, channel_id: int) -> tuple[str, str]:
        """``(topic, type)`` of a channel of a file (cached: once per channel)."""
        key = (id(index), channel_id)
        got = self._channel_cache.get(key)
        if got is None:
            channel = index.channels.get(channel_id)
            if channel is None:  # pragma: no cover - filtered out before
                raise BagError(f"message on unknown channel {channel_id} in {index.path}")
            info = self._topics.get(channel.topic)
            if info is not None and info.type:
                msg_type = info.type
            else:
                schema = index.schemas.get(channel.schema_id)
                msg_type = schema.name if schema is not None else ""
            got = self._channel_cache[key] = (channel.topic, msg_type)
        return got

    def _bag_message(self, index: _FileIndex, message: Any) -> BagMessage:
        topic, msg_type = self._channel_topic(index, message.channel_id)
        data = bytes(message.data)
        if self.compression_mode == "message":
            data = _zstd_decompress(data, f"a {topic} message in {index.path}")
        return BagMessage(topic, msg_type, data, message.log_time, message.publish_time)

    def deserialize(self, message: BagMessage) -> Any:
        """Deserialize a :class:`BagMessage` with rclpy."""
        return deserialize_message(message.data, message.type)


def _zstd_decompress(data: bytes, what: str) -> bytes:
    """Undo rosbag2's zstd compression (one frame per message or per file)."""
    try:
        import zstandard
    except ImportError:
        raise BagError(f"{what} is zstd-compressed: reading it needs the 'zstandard' "
                       "package (pip install zstandard)") from None
    try:
        reader = zstandard.ZstdDecompressor().stream_reader(io.BytesIO(data),
                                                           read_across_frames=True)
        return reader.read()
    except zstandard.ZstdError as exc:
        raise BagError(f"{what} does not decompress as zstd: {_one_line(exc)}") from None


def _parse_footer_head(footer: Any) -> bytes:
    """The footer fields covered by the summary CRC (summary_start, summary_offset_start)."""
    return footer.summary_start.to_bytes(8, "little") + footer.summary_offset_start.to_bytes(
        8, "little"
    )
