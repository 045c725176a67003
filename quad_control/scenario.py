"""Scenarios as data: a YAML file names the vehicle, payload schedule, disturbances, trajectory,
rates and gains. Unknown keys, wrong types and out-of-range values raise :class:`ParamError`
naming the key and the allowed range.

Layout (every section optional except ``trajectory``; see config/scenarios/paper.yaml)::

    name: paper
    duration_s: 120.0
    rates: {physics_hz: 1000, inner_hz: 500, outer_hz: 100}
    vehicle: {...VehicleParams fields...}      # on top of config/vehicle.yaml's values
    payload: {initial_kg: 3.0, offset_b_m: [0, 0, 0], events: [{t_s: 30, delta_kg: -1.5}, ...]}
    disturbances: {force: [term, ...], torque: [term, ...], wind: {...WindParams fields...}}
    sensors: {...SensorParams fields...}       # odometry noise, bias, delay (default: ideal)
    trajectory: {type: helix, ...fields of the trajectory class...}
    asmc: {...AsmcParams fields...}
    adrc: {...AdrcParams fields...}
    metrics: {...MetricsParams fields...}
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from quad_control.core.adrc import AdrcParams
from quad_control.core.asmc import AsmcParams
from quad_control.core.params import ParamError, from_mapping, spec
from quad_control.core.trajectory import TRAJECTORIES, Helix, Trajectory, Waypoints

# The vehicle model lives in quad_sim_node; the scenario only carries its parameters through.
from quad_sim_node.core.disturbances import Disturbances, Term, Wind, WindParams
from quad_sim_node.core.sensors import SensorParams
from quad_sim_node.core.vehicle import VehicleParams

CONFIG_DIR = Path(__file__).resolve().parents[1] / "config"


def config_dir() -> Path:
    """The config/ folder: the source tree's, else the installed share/quad_control/config."""
    if CONFIG_DIR.is_dir():
        return CONFIG_DIR
    try:  # installed with colcon / ament
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory("quad_control")) / "config"
    except Exception:  # noqa: BLE001 - fall back to the source layout
        return CONFIG_DIR


@dataclass(frozen=True)
class Rates:
    physics_hz: int = spec(1000, 10, 100000, "Hz", "plant integration rate (RK4 step)")
    inner_hz: int = spec(500, 1, 100000, "Hz", "attitude loop (ADRC) rate")
    outer_hz: int = spec(100, 1, 100000, "Hz", "position loop (ASMC) rate")

    def __post_init__(self):
        if self.physics_hz % self.inner_hz or self.inner_hz % self.outer_hz:
            raise ParamError(
                f"rates: physics_hz ({self.physics_hz}) must be a multiple of inner_hz "
                f"({self.inner_hz}), and inner_hz a multiple of outer_hz ({self.outer_hz})")


@dataclass(frozen=True)
class PayloadEvent:
    t_s: float = spec(0.0, 0.0, 1e6, "s", "when the payload changes")
    delta_kg: float = spec(0.0, -1000.0, 1000.0, "kg", "mass picked up (>0) or released (<0)")
    offset_b_m: tuple = spec((0.0, 0.0, 0.0), -10.0, 10.0, "m",
                             "payload position in the body frame after the event")


@dataclass(frozen=True)
class PayloadParams:
    initial_kg: float = spec(0.0, 0.0, 1000.0, "kg", "payload carried at take-off")
    offset_b_m: tuple = spec((0.0, 0.0, 0.0), -10.0, 10.0, "m", "payload position, body frame")


@dataclass(frozen=True)
class MetricsParams:
    steady_start_s: float = spec(15.0, 0.0, 1e6, "s", "steady-state windows start here")
    exclude_after_event_s: float = spec(5.0, 0.0, 1e3, "s", "transient excluded after each event")
    settle_band: float = spec(0.05, 1e-4, 1.0, "", "mass estimate settled within this fraction")


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    duration_s: float
    rates: Rates
    vehicle: VehicleParams
    payload: PayloadParams
    events: tuple[PayloadEvent, ...]
    disturbances: Disturbances
    trajectory: Trajectory
    trajectory_spec: dict
    asmc: AsmcParams
    adrc: AdrcParams
    metrics: MetricsParams
    source: str = ""
    feedforward_payload: bool = False
    sensors: SensorParams = field(default_factory=SensorParams)
    wind: WindParams = field(default_factory=WindParams)
    raw: dict = field(default_factory=dict, compare=False, repr=False)

    def total_mass_at(self, t_s: float) -> float:
        m = self.vehicle.mass_kg + self.payload.initial_kg
        for ev in self.events:
            if ev.t_s <= t_s:
                m += ev.delta_kg
        return m


_TOP_KEYS = ("name", "description", "duration_s", "rates", "vehicle", "payload", "disturbances",
             "trajectory", "asmc", "adrc", "metrics", "feedforward_payload", "sensors", "base")


def _terms(items, where):
    if items is None:
        return ()
    if not isinstance(items, list):
        raise ParamError(f"{where}: expected a list of terms")
    return tuple(from_mapping(Term, it, f"{where}[{i}]") for i, it in enumerate(items))


def _trajectory(data, where="trajectory"):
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


def _load_yaml(path: Path):
    try:
        text = path.read_text()
    except OSError as exc:
        raise ParamError(f"{path}: cannot read ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ParamError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise ParamError(f"{path}: expected a mapping at the top level")
    return data


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def resolve(name_or_path: str | os.PathLike | None) -> Path:
    """A scenario path, or a name looked up in config/scenarios/ (``paper`` -> paper.yaml)."""
    if name_or_path is None:
        return config_dir() / "scenarios" / "paper.yaml"
    p = Path(name_or_path)
    if p.exists() or p.suffix in (".yaml", ".yml"):
        return p
    return config_dir() / "scenarios" / f"{name_or_path}.yaml"


def _load_with_base(path: Path, depth: int = 0) -> dict:
    """The file's mapping merged over its ``base:`` (which may have a base of its own)."""
    data = _load_yaml(path)
    if "base" not in data:
        return data
    if depth > 8:
        raise ParamError(f"{path}: base: chain deeper than 8 files (a cycle?)")
    parent = resolve(path.parent / data["base"]) if not Path(data["base"]).is_absolute() \
        else Path(data["base"])
    return _merge(_load_with_base(parent, depth + 1),
                  {k: v for k, v in data.items() if k != "base"})


def load(name_or_path=None, overrides: dict | None = None) -> Scenario:
    """Read and validate a scenario file (see the module docstring); ``base:`` merges a parent."""
    path = resolve(name_or_path)
    data = _load_with_base(path)
    if overrides:
        data = _merge(data, overrides)
    return from_dict(data, source=str(path))


def from_dict(data: dict, source: str = "<dict>") -> Scenario:
    """Validate a scenario given as a mapping (the YAML's content)."""
    unknown = sorted(set(data) - set(_TOP_KEYS))
    if unknown:
        raise ParamError(f"{unknown[0]}: unknown key (allowed: {', '.join(_TOP_KEYS[:-1])})")
    vehicle_base = from_mapping(VehicleParams, _load_yaml(config_dir() / "vehicle.yaml")
                                .get("vehicle"), "config/vehicle.yaml:vehicle")
    vehicle = from_mapping(VehicleParams, data.get("vehicle"), "vehicle", base=vehicle_base)
    rates = from_mapping(Rates, data.get("rates"), "rates")
    pay = dict(data.get("payload") or {})
    events_raw = pay.pop("events", []) or []
    payload = from_mapping(PayloadParams, pay, "payload")
    if not isinstance(events_raw, list):
        raise ParamError("payload.events: expected a list of {t_s, delta_kg}")
    events = []
    offset = payload.offset_b_m
    for i, ev in enumerate(events_raw):
        e = from_mapping(PayloadEvent, {"offset_b_m": list(offset), **(ev or {})},
                         f"payload.events[{i}]")
        offset = e.offset_b_m
        events.append(e)
    events.sort(key=lambda e: e.t_s)
    duration = data.get("duration_s", 120.0)
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not (
            0.0 < duration <= 1e5):
        raise ParamError(f"duration_s: {duration!r} is out of range (0, 100000] s")
    dist = data.get("disturbances") or {}
    if not isinstance(dist, dict) or set(dist) - {"force", "torque", "wind"}:
        raise ParamError("disturbances: expected {force: [terms], torque: [terms], wind: {...}}")
    wind = from_mapping(WindParams, dist.get("wind"), "disturbances.wind")
    disturbances = Disturbances(_terms(dist.get("force"), "disturbances.force"),
                                _terms(dist.get("torque"), "disturbances.torque"),
                                Wind(wind) if wind.active else None)
    sensors = from_mapping(SensorParams, data.get("sensors"), "sensors")
    traj_spec = data.get("trajectory") or {"type": "helix"}
    trajectory = _trajectory(dict(traj_spec))
    asmc_p = from_mapping(AsmcParams, data.get("asmc"), "asmc")
    adrc_p = from_mapping(AdrcParams, data.get("adrc"), "adrc")
    metrics = from_mapping(MetricsParams, data.get("metrics"), "metrics")
    ff = data.get("feedforward_payload", False)
    if not isinstance(ff, bool):
        raise ParamError(f"feedforward_payload: {ff!r} is not a boolean")
    sc = Scenario(
        name=str(data.get("name", Path(source).stem)),
        description=str(data.get("description", "")),
        duration_s=float(duration), rates=rates, vehicle=vehicle, payload=payload,
        events=tuple(events), disturbances=disturbances, trajectory=trajectory,
        trajectory_spec=dict(traj_spec), asmc=asmc_p, adrc=adrc_p, metrics=metrics,
        source=source, feedforward_payload=ff, sensors=sensors, wind=wind, raw=data)
    _check_masses(sc)
    return sc


def _check_masses(sc: Scenario):
    m = sc.vehicle.mass_kg + sc.payload.initial_kg
    mtow = sc.vehicle.max_takeoff_mass_kg
    if m > mtow:
        raise ParamError(f"payload.initial_kg: total mass {m:g} kg exceeds "
                         f"vehicle.max_takeoff_mass_kg {mtow:g} kg")
    payload = sc.payload.initial_kg
    for i, ev in enumerate(sc.events):
        payload += ev.delta_kg
        if payload < -1e-9:
            raise ParamError(f"payload.events[{i}]: releases {-ev.delta_kg:g} kg at t={ev.t_s:g} s "
                             f"but only {payload - ev.delta_kg:g} kg is carried")
        if sc.vehicle.mass_kg + payload > mtow + 1e-9:
            raise ParamError(f"payload.events[{i}]: total mass {sc.vehicle.mass_kg + payload:g} kg "
                             f"at t={ev.t_s:g} s exceeds vehicle.max_takeoff_mass_kg {mtow:g} kg")


__all__ = ["Scenario", "Rates", "PayloadEvent", "PayloadParams", "MetricsParams", "load",
           "from_dict", "resolve", "config_dir", "ParamError", "Helix"]
