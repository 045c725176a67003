"""``quad-sitl info BAG``: what ``ros2 bag info`` prints, from the bag folder alone.

:func:`bag_info` gathers it as a plain dict (files, bag size, storage id, ROS distro, metadata
version, duration, start/end, message count, compression, per topic the type, count,
serialization format and offered QoS; service-event topics listed apart as ``ros2 bag info``
does); :func:`format_info` lays it out like ``ros2 bag info``. Counts are what the MCAP files
hold (their statistics, or a scan), else metadata.yaml's.
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path

from quad_sitl.bagtools.source import open_bag

SERVICE_EVENT_SUFFIX = "/_service_event"


def is_service_event(name: str, type_name: str) -> bool:
    """A rosbag2 service-event topic (``<service>/_service_event``, ``pkg/srv/Name_Event``)."""
    return name.endswith(SERVICE_EVENT_SUFFIX) or "/srv/" in type_name


def _size(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def _human(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024.0
    return f"{n} B"  # pragma: no cover


def _stamp(ns: int) -> str:
    t = _dt.datetime.fromtimestamp(ns // 1_000_000_000, tz=_dt.UTC)
    sec, frac = divmod(ns, 1_000_000_000)
    return f"{t:%b %d %Y %H:%M:%S}.{frac:09d} UTC ({sec}.{frac:09d})"


def _qos_text(profile: dict) -> str:
    def dur(d):
        ns = d["sec"] * 1_000_000_000 + d["nsec"]
        return "infinite" if ns >= 2**63 - 1 else ("unspecified" if ns == 0 else f"{ns * 1e-9:g}s")

    hist = profile["history"] + (f" {profile['depth']}" if profile["history"] == "keep_last"
                                 else f" (depth {profile['depth']})")
    text = f"{hist}, {profile['reliability']}, {profile['durability']}, " \
           f"liveliness {profile['liveliness']}"
    extra = [f"{k} {dur(profile[k])}" for k in ("deadline", "lifespan",
                                                 "liveliness_lease_duration")
             if dur(profile[k]) not in ("infinite", "unspecified")]
    return text + (", " + ", ".join(extra) if extra else "")


def bag_info(bag) -> dict:
    """The facts of a bag folder as a dict (see the module docstring).

    Raises:
        BagError: not a bag, a corrupt metadata.yaml or MCAP file (one line).
    """
    reader = open_bag(bag)
    meta = reader.metadata
    start = (meta.get("starting_time") or {}).get("nanoseconds_since_epoch")
    duration = (meta.get("duration") or {}).get("nanoseconds")
    if not isinstance(start, int) or not isinstance(duration, int):
        times = [m.log_time_ns for m in reader.messages()]
        start = min(times) if times else 0
        duration = (max(times) - start) if times else 0
    topics, services = [], []
    for t in reader.topics:
        row = {"name": t.name, "type": t.type, "count": int(t.message_count),
               "serialization_format": t.serialization_format,
               "offered_qos_profiles": list(t.offered_qos_profiles),
               "type_description_hash": t.type_description_hash}
        (services if is_service_event(t.name, t.type) else topics).append(row)
    return {
        "path": str(reader.path),
        "version": meta.get("version"),
        "files": [str(p) for p in meta["relative_file_paths"]],
        "bag_size": _size(reader.path),
        "storage_identifier": meta.get("storage_identifier"),
        "ros_distro": reader.ros_distro,
        "duration_ns": int(duration),
        "start_ns": int(start),
        "end_ns": int(start) + int(duration),
        "message_count": int(reader.message_count),
        "compression_format": reader.compression_format,
        "compression_mode": reader.compression_mode,
        "topics": topics,
        "services": services,
        "truncated": bool(reader.truncated),
        "problems": list(reader.problems),
        "custom_data": dict(meta.get("custom_data") or {}),
    }


def format_info(info: dict) -> str:
    """``ros2 bag info``'s layout of :func:`bag_info`'s dict (plus the QoS of each topic)."""
    pad = " " * 19

    def field(label, value):
        head = label + ":"
        return f"{head:<19}{value}" if len(head) < 19 else f"{head} {value}"

    lines = [field("Files", info["files"][0] if info["files"] else "")]
    lines += [pad + f for f in info["files"][1:]]
    lines += [
        field("Bag size", _human(info["bag_size"])),
        field("Storage id", info["storage_identifier"]),
        field("ROS Distro", info["ros_distro"] or "(not recorded)"),
        field("Metadata version", info["version"]),
        field("Duration", "{}.{:09d}s".format(*divmod(info["duration_ns"], 1_000_000_000))),
        field("Start", _stamp(info["start_ns"])),
        field("End", _stamp(info["end_ns"])),
        field("Messages", info["message_count"]),
        field("Compression", f"{info['compression_format']} ({info['compression_mode']} mode)"
              if info["compression_mode"] else "none (MCAP chunks may be compressed)"),
    ]
    if info["truncated"]:
        lines.append(field("Truncated", "; ".join(info["problems"])))

    def rows(entries, label, count_label):
        out = []
        for i, t in enumerate(entries):
            head = field(label, "") if i == 0 else pad
            out.append(f"{head}{label.split()[0]}: {t['name']} | Type: {t['type']} | "
                       f"{count_label}: {t['count']} | Serialization Format: "
                       f"{t['serialization_format']}")
            for p in t["offered_qos_profiles"]:
                out.append(f"{pad}    QoS: {_qos_text(p)}")
            if not t["offered_qos_profiles"]:
                out.append(f"{pad}    QoS: (none recorded)")
        if not entries:
            out.append(field(label, ""))
        return out

    lines += rows(info["topics"], "Topic information", "Count")
    lines.append(field("Service", len(info["services"])))
    lines += rows(info["services"], "Service information", "Event Count")
    return "\n".join(lines)


def main_info(bag, *, stream=None) -> int:
    """Print :func:`format_info` of ``bag``; returns the exit code (0)."""
    import sys

    print(format_info(bag_info(bag)), file=stream or sys.stdout)
    return 0
