"""Reference trajectories: position (m), velocity (m/s), acceleration (m/s^2), yaw (rad) at any t.

World frame ENU. Every trajectory starts at rest at its start point (default the origin) and is
C^2 in position (position, velocity and acceleration continuous): a take-off segment made of quintic
polynomials joins the main path at ``join_s`` matching its position, velocity and acceleration.

The paper's helix: X_d = 2 sin(0.2 t), Y_d = 2 cos(0.2 t), Z_d = 2 + 0.05 t, psi_d = 0; from
``join_s`` (15 s) on the reference equals that formula in absolute time. The take-off is vertical
first: Z leaves the ground at t = 0, X and Y follow from ``lateral_start_s`` (5 s).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from quad_common.params import ParamError
from quad_common.reference import Reference, Vec3


def quintic(p0, v0, a0, p1, v1, a1, duration_s):
    """Coefficients c0..c5 of the quintic with the given boundary values over [0, duration]."""
    T = duration_s
    c0, c1, c2 = p0, v0, 0.5 * a0
    d = p1 - (c0 + c1 * T + c2 * T * T)
    dv = v1 - (c1 + 2.0 * c2 * T)
    da = a1 - 2.0 * c2
    c3 = (10.0 * d - 4.0 * dv * T + 0.5 * da * T * T) / T**3
    c4 = (-15.0 * d + 7.0 * dv * T - da * T * T) / T**4
    c5 = (6.0 * d - 3.0 * dv * T + 0.5 * da * T * T) / T**5
    return (c0, c1, c2, c3, c4, c5)


def eval_quintic(c, t):
    """(p, v, a) of the quintic at t (t measured from the segment start)."""
    c0, c1, c2, c3, c4, c5 = c
    p = c0 + t * (c1 + t * (c2 + t * (c3 + t * (c4 + t * c5))))
    v = c1 + t * (2 * c2 + t * (3 * c3 + t * (4 * c4 + t * 5 * c5)))
    a = 2 * c2 + t * (6 * c3 + t * (12 * c4 + t * 20 * c5))
    return p, v, a


class Trajectory:
    """Base: ``sample(t_s) -> Reference``."""

    def sample(self, t_s: float) -> Reference:  # pragma: no cover - interface
        raise NotImplementedError


@dataclass(frozen=True)
class Hover(Trajectory):
    """Hold a point (after a quintic climb from ``start`` over ``climb_s``)."""

    position_m: Vec3 = (0.0, 0.0, 2.0)
    yaw_rad: float = 0.0
    climb_s: float = 5.0
    start_m: Vec3 = (0.0, 0.0, 0.0)

    def sample(self, t_s):
        if t_s >= self.climb_s:
            return Reference(tuple(self.position_m), (0.0,) * 3, (0.0,) * 3, self.yaw_rad)
        pva = [eval_quintic(quintic(s, 0, 0, p, 0, 0, self.climb_s), max(t_s, 0.0))
               for s, p in zip(self.start_m, self.position_m)]
        return Reference(*(tuple(x[k] for x in pva) for k in range(3)), self.yaw_rad)


@dataclass(frozen=True)
class Waypoints(Trajectory):
    """Hold each waypoint from its time on; move between them by quintics of ``transition_s``.

    ``points``: sequence of (t_s, (x, y, z), yaw_rad), sorted by time; before the first time the
    vehicle holds ``start_m``.
    """

    points: tuple = ((0.0, (0.0, 0.0, 2.0), 0.0),)
    transition_s: float = 3.0
    start_m: Vec3 = (0.0, 0.0, 0.0)

    def sample(self, t_s):
        prev_pos, prev_yaw = tuple(self.start_m), 0.0
        for t_wp, pos, yaw in self.points:
            if t_s < t_wp:
                break
            if t_s < t_wp + self.transition_s:
                tau = t_s - t_wp
                pva = [eval_quintic(quintic(a, 0, 0, b, 0, 0, self.transition_s), tau)
                       for a, b in zip(prev_pos, pos)]
                y = eval_quintic(quintic(prev_yaw, 0, 0, yaw, 0, 0, self.transition_s), tau)
                return Reference(*(tuple(x[k] for x in pva) for k in range(3)), y[0], y[1])
            prev_pos, prev_yaw = tuple(pos), yaw
        return Reference(prev_pos, (0.0,) * 3, (0.0,) * 3, prev_yaw)


class _Joined(Trajectory):
    """A main path ``_main(t)`` joined at ``join_s`` by a vertical-then-lateral quintic take-off."""

    join_s: float
    lateral_start_s: float
    start_m: Vec3

    def _main(self, t_s) -> Reference:  # pragma: no cover - interface
        raise NotImplementedError

    def _takeoff(self):
        cached = getattr(self, "_coeffs", None)
        if cached is None:
            target = self._main(self.join_s)
            starts = (self.lateral_start_s, self.lateral_start_s, 0.0)
            cached = tuple(
                (t0, quintic(self.start_m[i], 0.0, 0.0, target.pos_m[i], target.vel_m_s[i],
                             target.acc_m_s2[i], self.join_s - t0))
                for i, t0 in enumerate(starts)
            )
            object.__setattr__(self, "_coeffs", cached)
        return cached

    def sample(self, t_s):
        if t_s >= self.join_s:
            return self._main(t_s)
        p, v, a = [], [], []
        for i, (t0, c) in enumerate(self._takeoff()):
            if t_s < t0:
                pi, vi, ai = self.start_m[i], 0.0, 0.0
            else:
                pi, vi, ai = eval_quintic(c, t_s - t0)
            p.append(pi)
            v.append(vi)
            a.append(ai)
        yaw = self._main(self.join_s).yaw_rad
        return Reference(tuple(p), tuple(v), tuple(a), yaw)


@dataclass(frozen=True)
class Helix(_Joined):
    """X = r sin(w t), Y = r cos(w t), Z = z0 + vz t.

    The paper: r = 2 m, w = 0.2 rad/s, z0 = 2 m, vz = 0.05 m/s.
    """

    radius_m: float = 2.0
    omega_rad_s: float = 0.2
    z0_m: float = 2.0
    climb_rate_m_s: float = 0.05
    yaw_rad: float = 0.0
    join_s: float = 15.0
    lateral_start_s: float = 5.0
    start_m: Vec3 = (0.0, 0.0, 0.0)

    def _main(self, t_s):
        r, w = self.radius_m, self.omega_rad_s
        s, c = math.sin(w * t_s), math.cos(w * t_s)
        return Reference(
            (r * s, r * c, self.z0_m + self.climb_rate_m_s * t_s),
            (r * w * c, -r * w * s, self.climb_rate_m_s),
            (-r * w * w * s, -r * w * w * c, 0.0),
            self.yaw_rad,
        )


@dataclass(frozen=True)
class FigureEight(_Joined):
    """X = a sin(w t), Y = b sin(2 w t) / 2, Z = z0: a lemniscate-like figure eight."""

    a_m: float = 2.0
    b_m: float = 2.0
    omega_rad_s: float = 0.3
    z0_m: float = 2.0
    yaw_rad: float = 0.0
    join_s: float = 15.0
    lateral_start_s: float = 5.0
    start_m: Vec3 = (0.0, 0.0, 0.0)

    def _main(self, t_s):
        w, a, b = self.omega_rad_s, self.a_m, self.b_m
        s1, c1 = math.sin(w * t_s), math.cos(w * t_s)
        s2, c2 = math.sin(2 * w * t_s), math.cos(2 * w * t_s)
        return Reference(
            (a * s1, 0.5 * b * s2, self.z0_m),
            (a * w * c1, b * w * c2, 0.0),
            (-a * w * w * s1, -2.0 * b * w * w * s2, 0.0),
            self.yaw_rad,
        )


TRAJECTORIES = {"helix": Helix, "hover": Hover, "waypoints": Waypoints, "figure_eight": FigureEight}


def from_spec(data, where: str = "trajectory") -> Trajectory:
    """The trajectory of a scenario's ``trajectory`` section (``{type: helix, ...fields}``);
    ParamError naming a bad key or value."""
    if data is None:
        data = {"type": "helix"}
    if not isinstance(data, dict) or "type" not in data:
        raise ParamError(f"{where}.type: missing (one of {sorted(TRAJECTORIES)})")
    kind = data["type"]
    if kind not in TRAJECTORIES:
        raise ParamError(f"{where}.type: {kind!r} is not one of {sorted(TRAJECTORIES)}")
    rest = {k: v for k, v in data.items() if k != "type"}
    cls = TRAJECTORIES[kind]
    if cls is Waypoints and "points" in rest:
        pts = []
        for i, p in enumerate(rest.pop("points")):
            ev = p if isinstance(p, dict) else {}
            unknown = set(ev) - {"t_s", "position_m", "yaw_rad"}
            if unknown or "t_s" not in ev or "position_m" not in ev:
                raise ParamError(f"{where}.points[{i}]: needs t_s, position_m (and yaw_rad)")
            pts.append((float(ev["t_s"]), tuple(float(x) for x in ev["position_m"]),
                        float(ev.get("yaw_rad", 0.0))))
        rest["points"] = tuple(sorted(pts))
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for k, v in rest.items():
        if k not in fields:
            raise ParamError(f"{where}.{k}: unknown key (allowed: type, {', '.join(fields)})")
        if isinstance(v, list) and k != "points":
            rest[k] = tuple(float(x) for x in v)
        elif isinstance(v, bool) or (k != "points" and not isinstance(v, (int, float, tuple))):
            raise ParamError(f"{where}.{k}: {v!r} is not a number")
    return cls(**rest)
