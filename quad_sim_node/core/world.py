"""The vehicle's view of a scenario: the vehicle, its payload schedule, the disturbances and the
sensors, validated from the scenario file's sections (quad_common.scenario_file).

The simulator node and the in-process runner fly a :class:`World`; the tooling's full
``quad_sitl.scenario.Scenario`` carries the same fields next to the controllers' and the
trajectory's, parsed by this module. Unknown keys, wrong types and out-of-range values raise
ParamError naming the key and the allowed range; a schedule that releases more than is carried,
or goes above the maximum take-off mass, is refused likewise.

Sections (see config/scenarios/paper.yaml)::

    vehicle: {...VehicleParams fields...}      # on top of config/vehicle.yaml's values
    payload: {initial_kg: 3.0, offset_b_m: [0, 0, 0], events: [{t_s: 30, delta_kg: -1.5}, ...]}
    disturbances: {force: [term, ...], torque: [term, ...], wind: {...WindParams fields...}}
    sensors: {...SensorParams fields...}       # odometry noise, bias, delay (default: ideal)
"""

from __future__ import annotations

from dataclasses import dataclass, field

from quad_common import scenario_file
from quad_common.params import ParamError, from_mapping, spec
from quad_common.timegrid import Rates
from quad_sim_node.core.disturbances import Disturbances, Term, Wind, WindParams
from quad_sim_node.core.sensors import SensorParams
from quad_sim_node.core.vehicle import VehicleParams

#: the scenario sections this module reads
SECTIONS = ("vehicle", "payload", "disturbances", "sensors")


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
class World:
    """What the vehicle needs of a scenario."""

    name: str
    duration_s: float
    rates: Rates
    vehicle: VehicleParams
    payload: PayloadParams
    events: tuple[PayloadEvent, ...]
    disturbances: Disturbances
    sensors: SensorParams = field(default_factory=SensorParams)
    wind: WindParams = field(default_factory=WindParams)
    source: str = ""


def _terms(items, where):
    if items is None:
        return ()
    if not isinstance(items, list):
        raise ParamError(f"{where}: expected a list of terms")
    return tuple(from_mapping(Term, it, f"{where}[{i}]") for i, it in enumerate(items))


def vehicle_params(data: dict) -> VehicleParams:
    """The ``vehicle`` section over config/vehicle.yaml's values."""
    base = from_mapping(VehicleParams, scenario_file.load_yaml(
        scenario_file.config_dir() / "vehicle.yaml").get("vehicle"),
        "config/vehicle.yaml:vehicle")
    return from_mapping(VehicleParams, data.get("vehicle"), "vehicle", base=base)


def payload_schedule(data: dict) -> tuple[PayloadParams, tuple[PayloadEvent, ...]]:
    """The ``payload`` section: what is carried at take-off and the events, sorted by time."""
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
    return payload, tuple(events)


def disturbances(data: dict) -> tuple[Disturbances, WindParams]:
    dist = data.get("disturbances") or {}
    if not isinstance(dist, dict) or set(dist) - {"force", "torque", "wind"}:
        raise ParamError("disturbances: expected {force: [terms], torque: [terms], wind: {...}}")
    wind = from_mapping(WindParams, dist.get("wind"), "disturbances.wind")
    return Disturbances(_terms(dist.get("force"), "disturbances.force"),
                        _terms(dist.get("torque"), "disturbances.torque"),
                        Wind(wind) if wind.active else None), wind


def check_masses(vehicle: VehicleParams, payload: PayloadParams, events) -> None:
    """ParamError if the schedule ever releases more than is carried or exceeds the MTOW."""
    m = vehicle.mass_kg + payload.initial_kg
    mtow = vehicle.max_takeoff_mass_kg
    if m > mtow:
        raise ParamError(f"payload.initial_kg: total mass {m:g} kg exceeds "
                         f"vehicle.max_takeoff_mass_kg {mtow:g} kg")
    carried = payload.initial_kg
    for i, ev in enumerate(events):
        carried += ev.delta_kg
        if carried < -1e-9:
            raise ParamError(f"payload.events[{i}]: releases {-ev.delta_kg:g} kg at t={ev.t_s:g} s "
                             f"but only {carried - ev.delta_kg:g} kg is carried")
        if vehicle.mass_kg + carried > mtow + 1e-9:
            raise ParamError(f"payload.events[{i}]: total mass {vehicle.mass_kg + carried:g} kg "
                             f"at t={ev.t_s:g} s exceeds vehicle.max_takeoff_mass_kg {mtow:g} kg")


def from_dict(data: dict, source: str = "<dict>") -> World:
    """The vehicle's sections of a scenario mapping, validated (other sections are not read)."""
    vehicle = vehicle_params(data)
    rates = scenario_file.rates(data)
    payload, events = payload_schedule(data)
    duration = scenario_file.duration_s(data)
    dist, wind = disturbances(data)
    sensors = from_mapping(SensorParams, data.get("sensors"), "sensors")
    check_masses(vehicle, payload, events)
    return World(name=scenario_file.name_of(data, source), duration_s=duration, rates=rates,
                 vehicle=vehicle, payload=payload, events=events, disturbances=dist,
                 sensors=sensors, wind=wind, source=source)


def load(name_or_path=None, overrides: dict | None = None) -> World:
    """Read a scenario file (or a shipped scenario's name) for the vehicle."""
    data, path = scenario_file.load_mapping(name_or_path, overrides)
    return from_dict(data, source=str(path))
