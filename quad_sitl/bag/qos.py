"""QoS profiles in the form rosbag2 (Jazzy, metadata version 9) stores them.

A profile is a plain ``dict`` with, in this order::

    history: keep_last | keep_all | system_default | unknown
    depth: int
    reliability: reliable | best_effort | system_default | best_available | unknown
    durability: volatile | transient_local | system_default | best_available | unknown
    deadline: {sec: int, nsec: int}
    lifespan: {sec: int, nsec: int}
    liveliness: automatic | manual_by_topic | system_default | best_available | unknown
    liveliness_lease_duration: {sec: int, nsec: int}
    avoid_ros_namespace_conventions: bool

Where it is stored (rosbag2 Jazzy, ``rosbag2_storage/yaml.hpp`` and ``qos.cpp``,
``rosbag2_storage_mcap/src/mcap_storage.cpp``):

* ``metadata.yaml`` version 9: ``offered_qos_profiles`` is a YAML **list** of these maps
  (versions 4-8 stored a YAML *string* with integer enum values);
* MCAP channel metadata ``offered_qos_profiles``: the same list dumped to a YAML **string**
  (``serialize_rclcpp_qos_vector``), which is what this module's :func:`qos_profiles_to_yaml`
  returns.

Durations are ``{sec, nsec}``; "infinite" (what DDS reports for an unset deadline, lifespan or
lease duration) is ``{sec: 9223372036, nsec: 854775807}``, i.e. ``2**63 - 1`` nanoseconds;
``{sec: 0, nsec: 0}`` means "unspecified / default".
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import yaml

from .msgdefs import BagError

__all__ = [
    "DURABILITY_VALUES",
    "HISTORY_VALUES",
    "INFINITE_DURATION_NS",
    "LIVELINESS_VALUES",
    "QOS_KEYS",
    "RELIABILITY_VALUES",
    "default_qos_profile",
    "duration_from_ns",
    "duration_to_ns",
    "dump_yaml",
    "load_qos_overrides",
    "make_qos_profile",
    "normalize_qos_profile",
    "playback_qos_profile",
    "qos_from_rclpy",
    "qos_profiles_from_yaml",
    "qos_profiles_to_yaml",
    "qos_to_rclpy",
]

#: Key order used by rosbag2 when it writes a profile.
QOS_KEYS = (
    "history",
    "depth",
    "reliability",
    "durability",
    "deadline",
    "lifespan",
    "liveliness",
    "liveliness_lease_duration",
    "avoid_ros_namespace_conventions",
)

#: "Infinite" duration in nanoseconds (RMW_DURATION_INFINITE).
INFINITE_DURATION_NS = 2**63 - 1

# Allowed names (rmw_qos_*_policy_to_str plus rosbag2's "unknown"), mapped from the integer
# enum values that metadata versions <= 8 used (rmw_qos_profile_t).
HISTORY_VALUES = {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}
RELIABILITY_VALUES = {
    0: "system_default",
    1: "reliable",
    2: "best_effort",
    3: "unknown",
    4: "best_available",
}
DURABILITY_VALUES = {
    0: "system_default",
    1: "transient_local",
    2: "volatile",
    3: "unknown",
    4: "best_available",
}
LIVELINESS_VALUES = {
    0: "system_default",
    1: "automatic",
    2: "manual_by_node",  # deprecated in rmw, still accepted when reading old bags
    3: "manual_by_topic",
    4: "unknown",
    5: "best_available",
}
_POLICIES = {
    "history": HISTORY_VALUES,
    "reliability": RELIABILITY_VALUES,
    "durability": DURABILITY_VALUES,
    "liveliness": LIVELINESS_VALUES,
}
_DURATIONS = ("deadline", "lifespan", "liveliness_lease_duration")
_NS_PER_S = 1_000_000_000


def duration_from_ns(nanoseconds: int) -> dict[str, int]:
    """Convert a duration in nanoseconds to rosbag2's ``{sec, nsec}`` map."""
    nanoseconds = int(nanoseconds)
    if nanoseconds < 0:
        raise BagError(f"QoS duration must not be negative, got {nanoseconds} ns")
    return {"sec": nanoseconds // _NS_PER_S, "nsec": nanoseconds % _NS_PER_S}


def duration_to_ns(duration: Mapping[str, int]) -> int:
    """Convert a ``{sec, nsec}`` map to nanoseconds (saturating at 2**63 - 1)."""
    total = int(duration["sec"]) * _NS_PER_S + int(duration["nsec"])
    return min(total, INFINITE_DURATION_NS)


def _policy(key: str, value: Any) -> str:
    names = _POLICIES[key]
    if isinstance(value, bool):
        raise BagError(f"invalid QoS {key}: {value!r}")
    if isinstance(value, int):
        if value not in names:
            raise BagError(f"invalid QoS {key}: {value!r}")
        return names[value]
    if hasattr(value, "name") and not isinstance(value, str):  # an enum, e.g. rclpy's
        value = value.name
    text = str(value).strip().lower()
    if text not in names.values():
        allowed = ", ".join(sorted(set(names.values())))
        raise BagError(f"invalid QoS {key}: {value!r} (expected one of {allowed})")
    return text


#: The "infinite" durations Foxy-era RMWs reported (rosbag2_storage/src/qos.cpp); read as
#: RMW_DURATION_INFINITE, as rosbag2 does, so that such bags play on any RMW.
_FOXY_INFINITE = {(0x7FFFFFFF, 0xFFFFFFFF), (0x7FFFFFFF, 0x7FFFFFFF)}


def _duration(key: str, value: Any) -> dict[str, int]:
    if isinstance(value, Mapping):
        try:
            sec, nsec = int(value["sec"]), int(value["nsec"])
        except (KeyError, TypeError, ValueError):
            raise BagError(f"invalid QoS {key}: {value!r} (expected {{sec, nsec}})") from None
        if sec < 0 or nsec < 0:
            raise BagError(f"invalid QoS {key}: {value!r} (negative)")
        if (sec, nsec) in _FOXY_INFINITE:
            return duration_from_ns(INFINITE_DURATION_NS)
        return {"sec": sec, "nsec": nsec}
    if isinstance(value, bool) or not isinstance(value, int):
        raise BagError(f"invalid QoS {key}: {value!r} (expected {{sec, nsec}} or int ns)")
    return duration_from_ns(value)


def make_qos_profile(
    *,
    history: str | int = "keep_last",
    depth: int = 10,
    reliability: str | int = "reliable",
    durability: str | int = "volatile",
    deadline: Mapping[str, int] | int = INFINITE_DURATION_NS,
    lifespan: Mapping[str, int] | int = INFINITE_DURATION_NS,
    liveliness: str | int = "automatic",
    liveliness_lease_duration: Mapping[str, int] | int = INFINITE_DURATION_NS,
    avoid_ros_namespace_conventions: bool = False,
) -> dict[str, Any]:
    """Build a validated profile dict; durations are ``{sec, nsec}`` or int nanoseconds.

    The defaults describe an ordinary rclpy publisher (keep_last 10, reliable, volatile)
    with the durations as DDS reports them when unset (infinite).
    """
    return normalize_qos_profile(
        {
            "history": history,
            "depth": depth,
            "reliability": reliability,
            "durability": durability,
            "deadline": deadline,
            "lifespan": lifespan,
            "liveliness": liveliness,
            "liveliness_lease_duration": liveliness_lease_duration,
            "avoid_ros_namespace_conventions": avoid_ros_namespace_conventions,
        }
    )


def default_qos_profile() -> dict[str, Any]:
    """The profile a :class:`BagWriter` topic gets when none is given (see make_qos_profile)."""
    return make_qos_profile()


def normalize_qos_profile(profile: Mapping[str, Any]) -> dict[str, Any]:
    """Validate a profile and return it in rosbag2 v9 form (string policies, key order).

    Accepts integer policy values (metadata versions <= 8), enum members, and durations as
    ``{sec, nsec}`` or int nanoseconds. Missing keys take the :func:`make_qos_profile`
    defaults; unknown keys are an error.

    Raises:
        BagError: a value is invalid.
    """
    if not isinstance(profile, Mapping):
        raise BagError(f"invalid QoS profile {profile!r}: expected a mapping")
    unknown = set(profile) - set(QOS_KEYS)
    if unknown:
        raise BagError(f"invalid QoS profile: unknown key(s) {', '.join(sorted(map(str, unknown)))}"
                       f" (accepted: {', '.join(QOS_KEYS)})")
    defaults = {
        "history": "keep_last",
        "depth": 10,
        "reliability": "reliable",
        "durability": "volatile",
        "deadline": INFINITE_DURATION_NS,
        "lifespan": INFINITE_DURATION_NS,
        "liveliness": "automatic",
        "liveliness_lease_duration": INFINITE_DURATION_NS,
        "avoid_ros_namespace_conventions": False,
    }
    merged = {**defaults, **profile}
    depth = merged["depth"]
    if isinstance(depth, bool) or not isinstance(depth, int) or depth < 0:
        raise BagError(f"invalid QoS depth: {depth!r}")
    avoid = merged["avoid_ros_namespace_conventions"]
    if not isinstance(avoid, bool):
        raise BagError(f"invalid QoS avoid_ros_namespace_conventions: {avoid!r}")
    out: dict[str, Any] = {}
    for key in QOS_KEYS:
        if key in _POLICIES:
            out[key] = _policy(key, merged[key])
        elif key in _DURATIONS:
            out[key] = _duration(key, merged[key])
        else:
            out[key] = merged[key]
    return out


class _ListIndentDumper(yaml.SafeDumper):
    """Indent block sequences under their key, the way yaml-cpp (rosbag2) does."""

    def increase_indent(self, flow: bool = False, indentless: bool = False):
        del indentless  # always indent, like yaml-cpp
        return super().increase_indent(flow, False)


def dump_yaml(data: Any) -> str:
    """Dump ``data`` as block YAML in insertion order (shared with the writer)."""
    return yaml.dump(
        data,
        Dumper=_ListIndentDumper,
        default_flow_style=False,
        sort_keys=False,
        allow_unicode=True,
        width=10**9,
    )


def qos_profiles_to_yaml(profiles: Iterable[Mapping[str, Any]]) -> str:
    """Serialize profiles to the YAML string rosbag2 puts in MCAP channel metadata.

    An empty list gives ``[]`` (what yaml-cpp emits for an empty sequence).
    """
    normalized = [normalize_qos_profile(p) for p in profiles]
    if not normalized:
        return "[]"
    return dump_yaml(normalized).rstrip("\n")


def qos_profiles_from_yaml(value: str | Iterable[Mapping[str, Any]] | None) -> list[dict]:
    """Parse ``offered_qos_profiles`` from any rosbag2 version.

    Accepts the v9 list of maps, the YAML string of versions 4-8 or of MCAP channel metadata
    (integer or string policies), and ''/None (no profiles).

    Raises:
        BagError: not valid YAML, or not a list of valid profiles.
    """
    if value is None:
        return []
    if isinstance(value, str):
        if not value.strip():
            return []
        try:
            value = yaml.safe_load(value)
        except yaml.YAMLError as exc:
            first = " ".join(str(exc).split())
            raise BagError(f"invalid offered_qos_profiles YAML: {first}") from None
        if value is None:
            return []
    if isinstance(value, Mapping) or not isinstance(value, Iterable):
        raise BagError(f"invalid offered_qos_profiles: expected a list, got {value!r}")
    return [normalize_qos_profile(item) for item in value]


def _compatible_part(p: Mapping[str, Any]) -> tuple:
    return tuple(repr(p[k]) for k in ("reliability", "durability", "deadline", "liveliness",
                                      "liveliness_lease_duration"))


def playback_qos_profile(profiles: Iterable[Mapping[str, Any]]) -> tuple[dict[str, Any], str]:
    """The profile ``play`` offers for a topic recorded with ``profiles``, as rosbag2 does.

    rosbag2_storage ``Rosbag2QoS::adapt_offer_to_recorded_offers``: no profile -> the default
    (keep_last 10, reliable, volatile); all profiles equal in the policies that decide
    compatibility (reliability, durability, deadline, liveliness, lease duration) -> the first
    one with the default history (keep_last 10: history and depth are local, and versions <= 8
    stored ``history: 3`` (unknown) with ``depth: 0``, which no RMW accepts); a mix -> the
    default, with a warning. A policy recorded as ``unknown`` is offered as ``system_default``
    (rclpy refuses ``unknown``; rosbag2 would fail to create that publisher).

    Returns:
        ``(profile, warning)``; ``warning`` is '' unless the offers were mixed.
    """
    normalized = [normalize_qos_profile(p) for p in profiles]
    if not normalized:
        return default_qos_profile(), ""
    warning = ""
    if all(_compatible_part(p) == _compatible_part(normalized[0]) for p in normalized[1:]):
        out = dict(normalized[0])
        out["history"], out["depth"] = "keep_last", 10
    else:
        out = default_qos_profile()
        warning = ("not all recorded publishers offered the same QoS; offering the default "
                   "(reliable, volatile, keep_last 10) as ros2 bag play does")
    for key in ("reliability", "durability", "liveliness"):
        if out[key] == "unknown":
            out[key] = "system_default"
    return out, warning


def load_qos_overrides(path: Any) -> dict[str, dict[str, Any]]:
    """Read a ``--qos-profile-overrides-path`` file (rosbag2's format) -> {topic: profile}.

    The file maps topic names to profiles with the keys of :data:`QOS_KEYS` (policies as
    names, e.g. ``reliability: best_effort``, or as the integers of metadata versions <= 8;
    durations ``{sec, nsec}``, ``{0, 0}`` = unspecified); missing keys take the defaults.

    Raises:
        BagError: unreadable file, not YAML, not a map of maps, an unknown key or a bad value
            (one line naming the file and the topic).
    """
    from pathlib import Path

    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise BagError(f"cannot read QoS overrides file {p}: {exc.__class__.__name__}: "
                       f"{getattr(exc, 'strerror', None) or exc}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        first = " ".join(str(exc).split())
        raise BagError(f"QoS overrides file {p} is not valid YAML: {first}") from None
    if data is None:
        return {}
    if not isinstance(data, Mapping):
        raise BagError(f"QoS overrides file {p}: expected a map of topic name -> QoS profile "
                       f"(keys {', '.join(QOS_KEYS)}), got {type(data).__name__}")
    out = {}
    for topic, profile in data.items():
        if not isinstance(profile, Mapping):
            raise BagError(f"QoS overrides file {p}: {topic}: expected a map with keys "
                           f"{', '.join(QOS_KEYS)}, got {profile!r}")
        try:
            out[str(topic)] = normalize_qos_profile(profile)
        except BagError as exc:
            raise BagError(f"QoS overrides file {p}: topic {topic}: {exc}") from None
    return out


def qos_from_rclpy(profile: Any) -> dict[str, Any]:
    """Convert an ``rclpy.qos.QoSProfile`` to a profile dict.

    rclpy durations of 0 ns ("unspecified") stay ``{sec: 0, nsec: 0}``, exactly as rosbag2
    would store them.
    """
    return normalize_qos_profile(
        {
            "history": profile.history,
            "depth": int(profile.depth),
            "reliability": profile.reliability,
            "durability": profile.durability,
            "deadline": int(profile.deadline.nanoseconds),
            "lifespan": int(profile.lifespan.nanoseconds),
            "liveliness": profile.liveliness,
            "liveliness_lease_duration": int(profile.liveliness_lease_duration.nanoseconds),
            "avoid_ros_namespace_conventions": bool(profile.avoid_ros_namespace_conventions),
        }
    )


def qos_to_rclpy(profile: Mapping[str, Any]) -> Any:
    """Convert a profile dict to an ``rclpy.qos.QoSProfile`` (imports rclpy lazily).

    Raises:
        BagError: rclpy is not importable or a policy has no rclpy equivalent.
    """
    try:
        from rclpy.duration import Duration
        from rclpy.qos import (
            DurabilityPolicy,
            HistoryPolicy,
            LivelinessPolicy,
            QoSProfile,
            ReliabilityPolicy,
        )
    except ImportError as exc:
        raise BagError(f"qos_to_rclpy needs rclpy: {exc}") from None
    p = normalize_qos_profile(profile)
    try:
        return QoSProfile(
            history=HistoryPolicy[p["history"].upper()],
            depth=p["depth"],
            reliability=ReliabilityPolicy[p["reliability"].upper()],
            durability=DurabilityPolicy[p["durability"].upper()],
            deadline=Duration(nanoseconds=duration_to_ns(p["deadline"])),
            lifespan=Duration(nanoseconds=duration_to_ns(p["lifespan"])),
            liveliness=LivelinessPolicy[p["liveliness"].upper()],
            liveliness_lease_duration=Duration(
                nanoseconds=duration_to_ns(p["liveliness_lease_duration"])
            ),
            avoid_ros_namespace_conventions=p["avoid_ros_namespace_conventions"],
        )
    except KeyError as exc:
        raise BagError(f"QoS value {exc} has no rclpy equivalent") from None
