"""Input validation for every subscribed message: plain functions, no ROS.

Each ``check_*`` function returns ``None`` for a message that may be used, or a short reason
(one line, naming the field and the limit) for one that must be rejected. A node that gets a
reason drops the message, keeps its last good state, counts the rejection
(:class:`Rejections`) and reports it (throttled log and /diagnostics). The rules
(docs/interfaces.md, "Validation"):

* every number finite (no NaN, no inf);
* |position| components <= ``max_abs_position_m``, |velocity| <= ``max_abs_velocity_m_s``,
  |body rate| <= ``max_abs_rate_rad_s``, |acceleration| <= ``max_abs_acceleration_m_s2``;
* a quaternion's norm within ``quaternion_norm_tolerance`` of 1;
* thrust in [0, ``max_thrust_n``], |torque| <= ``max_abs_torque_nm``;
* ``header.frame_id`` (and ``child_frame_id``) the documented frame;
* a stamp not older than the stream's last accepted stamp (an equal stamp is a lockstep re-send
  and is accepted).

Frames and units: positions and linear velocities as the message carries them (odometry: world
position in m, body twist in m/s and rad/s); the checks are per component and frame-free.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from quad_common.params import spec


@dataclass(frozen=True)
class ValidationParams:
    """Limits beyond which a message is absurd and rejected (ROS parameters of every node)."""

    max_abs_position_m: float = spec(1000.0, 1.0, 1e7, "m", "largest |x|, |y|, |z| accepted")
    max_abs_velocity_m_s: float = spec(100.0, 0.1, 1e5, "m/s", "largest |v| component accepted")
    max_abs_acceleration_m_s2: float = spec(100.0, 0.1, 1e5, "m/s^2",
                                            "largest |a| component accepted (references)")
    max_abs_rate_rad_s: float = spec(50.0, 0.1, 1e4, "rad/s",
                                     "largest |body rate| component accepted")
    quaternion_norm_tolerance: float = spec(1e-3, 1e-12, 0.5, "",
                                            "accepted | |q| - 1 | (quaternions are normalised)")
    max_thrust_n: float = spec(1000.0, 0.1, 1e6, "N", "largest thrust accepted")
    max_abs_torque_nm: float = spec(100.0, 0.01, 1e5, "N m", "largest |torque| component accepted")


def _finite(values) -> bool:
    return all(math.isfinite(v) for v in values)


def check_finite(what: str, values) -> str | None:
    for i, v in enumerate(values):
        if not math.isfinite(v):
            return f"{what}[{i}] is {v!r} (not finite)"
    return None


def check_bounded(what: str, values, limit: float, unit: str) -> str | None:
    """Finite, and every component within +-limit."""
    bad = check_finite(what, values)
    if bad:
        return bad
    for i, v in enumerate(values):
        if abs(v) > limit:
            return f"|{what}[{i}]| = {abs(v):.6g} {unit} exceeds {limit:g} {unit}"
    return None


def check_quaternion(what: str, q_wxyz, p: ValidationParams) -> str | None:
    bad = check_finite(what, q_wxyz)
    if bad:
        return bad
    n = math.sqrt(sum(v * v for v in q_wxyz))
    if not abs(n - 1.0) <= p.quaternion_norm_tolerance:
        return f"{what} norm {n:.6g} is not 1 (tolerance {p.quaternion_norm_tolerance:g})"
    return None


def check_frame(what: str, got: str, expected: str) -> str | None:
    if got != expected:
        return f"{what} is {got!r}, expected {expected!r}"
    return None


def check_stamp(t_ns: int, last_ns: int | None) -> str | None:
    """A stamp older than the last accepted one of the same stream is rejected."""
    if last_ns is not None and t_ns < last_ns:
        return (f"stamp went backwards: t={t_ns * 1e-9:.6f} s after "
                f"t={last_ns * 1e-9:.6f} s")
    return None


def first(*reasons) -> str | None:
    """The first reason that is not None (checks evaluated lazily if given as callables)."""
    for r in reasons:
        r = r() if callable(r) else r
        if r:
            return r
    return None


def check_odometry(position, quat_wxyz, linear, angular, p: ValidationParams) -> str | None:
    """nav_msgs/Odometry content: world position (m), orientation, body twist."""
    return first(lambda: check_bounded("position", position, p.max_abs_position_m, "m"),
                 lambda: check_quaternion("orientation", quat_wxyz, p),
                 lambda: check_bounded("linear velocity", linear, p.max_abs_velocity_m_s, "m/s"),
                 lambda: check_bounded("angular velocity", angular, p.max_abs_rate_rad_s,
                                       "rad/s"))


def check_reference(pos_m, vel_m_s, acc_m_s2, yaw_rad, yaw_rate_rad_s,
                    p: ValidationParams) -> str | None:
    return first(lambda: check_bounded("position", pos_m, p.max_abs_position_m, "m"),
                 lambda: check_bounded("velocity", vel_m_s, p.max_abs_velocity_m_s, "m/s"),
                 lambda: check_bounded("acceleration", acc_m_s2, p.max_abs_acceleration_m_s2,
                                       "m/s^2"),
                 lambda: check_finite("yaw", (yaw_rad,)),
                 lambda: check_bounded("yaw rate", (yaw_rate_rad_s,), p.max_abs_rate_rad_s,
                                       "rad/s"))


def check_thrust(thrust_n: float, p: ValidationParams) -> str | None:
    bad = check_finite("thrust", (thrust_n,))
    if bad:
        return bad
    if not 0.0 <= thrust_n <= p.max_thrust_n:
        return f"thrust {thrust_n:.6g} N is outside [0, {p.max_thrust_n:g}] N"
    return None


def check_wrench(force_n, torque_nm, p: ValidationParams) -> str | None:
    """A body wrench command: finite, force.z a thrust in range, torques bounded."""
    return first(lambda: check_finite("force", force_n),
                 lambda: check_thrust(force_n[2], p),
                 lambda: check_bounded("torque", torque_nm, p.max_abs_torque_nm, "N m"))


def check_mass(what: str, mass_kg: float) -> str | None:
    if not math.isfinite(mass_kg) or mass_kg <= 0.0:
        return f"{what} {mass_kg!r} kg is not finite and > 0"
    return None


def payload_change_error(carried_kg: float, delta_kg: float, empty_mass_kg: float,
                         max_takeoff_mass_kg: float) -> str | None:
    """Why a payload change of ``delta_kg`` (+ pick up, - release) may not happen, or None.

    Refused: a non-finite change, releasing more than is carried (the total mass would drop
    below the empty vehicle's, or to <= 0), or a total above the maximum take-off mass.
    """
    if not math.isfinite(delta_kg):
        return f"payload change {delta_kg!r} kg is not finite"
    payload = carried_kg + delta_kg
    total = empty_mass_kg + payload
    if payload < -1e-9:
        return (f"releases {-delta_kg:g} kg but only {carried_kg:g} kg is carried "
                f"(total would be {total:g} kg, below the empty vehicle's {empty_mass_kg:g} kg)")
    if total <= 0.0:
        return f"total mass would be {total:g} kg (not > 0)"
    if total > max_takeoff_mass_kg + 1e-9:
        return (f"total mass would be {total:g} kg, above the maximum take-off mass "
                f"{max_takeoff_mass_kg:g} kg")
    return None


@dataclass
class Rejections:
    """Counts of rejected messages per topic, and the latest reason (for /diagnostics)."""

    by_topic: dict = field(default_factory=dict)
    last_reason: str = ""

    def add(self, topic: str, reason: str) -> None:
        self.by_topic[topic] = self.by_topic.get(topic, 0) + 1
        self.last_reason = f"{topic}: {reason}"

    @property
    def total(self) -> int:
        return sum(self.by_topic.values())

    def values(self) -> dict:
        """Diagnostics key/values: ``rejected_messages`` and ``rejected/<topic>``."""
        out = {"rejected_messages": self.total}
        for t, n in sorted(self.by_topic.items()):
            out[f"rejected/{t}"] = n
        if self.last_reason:
            out["last_rejection"] = self.last_reason
        return out
