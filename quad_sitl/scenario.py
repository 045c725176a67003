"""Scenarios as data: a YAML file names the vehicle, payload schedule, disturbances, trajectory,
rates and gains. This is the tooling's whole view; the vehicle reads its part through
quad_sim_node.core.world, the trajectory node its part through quad_control.core.trajectory.
Unknown keys, wrong types and out-of-range values raise :class:`ParamError` naming the key and
the allowed range.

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

from dataclasses import dataclass, field

from quad_common import scenario_file
from quad_common.params import ParamError, from_mapping, spec
from quad_common.scenario_file import config_dir, resolve
from quad_common.timegrid import Rates
from quad_control.core.adrc import AdrcParams
from quad_control.core.asmc import AsmcParams
from quad_control.core.trajectory import Helix, Trajectory, from_spec
from quad_sim_node.core import world as world_mod
from quad_sim_node.core.disturbances import Disturbances, WindParams
from quad_sim_node.core.sensors import SensorParams
from quad_sim_node.core.vehicle import VehicleParams
from quad_sim_node.core.world import PayloadEvent, PayloadParams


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


def load(name_or_path=None, overrides: dict | None = None) -> Scenario:
    """Read and validate a scenario file (see the module docstring); ``base:`` merges a parent."""
    data, path = scenario_file.load_mapping(name_or_path, overrides)
    return from_dict(data, source=str(path))


def from_dict(data: dict, source: str = "<dict>") -> Scenario:
    """Validate a scenario given as a mapping (the YAML's content)."""
    unknown = sorted(set(data) - set(_TOP_KEYS))
    if unknown:
        raise ParamError(f"{unknown[0]}: unknown key (allowed: {', '.join(_TOP_KEYS[:-1])})")
    world = world_mod.from_dict(data, source)
    traj_spec = data.get("trajectory") or {"type": "helix"}
    trajectory = from_spec(dict(traj_spec))
    asmc_p = from_mapping(AsmcParams, data.get("asmc"), "asmc")
    adrc_p = from_mapping(AdrcParams, data.get("adrc"), "adrc")
    metrics = from_mapping(MetricsParams, data.get("metrics"), "metrics")
    ff = data.get("feedforward_payload", False)
    if not isinstance(ff, bool):
        raise ParamError(f"feedforward_payload: {ff!r} is not a boolean")
    return Scenario(
        name=world.name, description=str(data.get("description", "")),
        duration_s=world.duration_s, rates=world.rates, vehicle=world.vehicle,
        payload=world.payload, events=world.events, disturbances=world.disturbances,
        trajectory=trajectory, trajectory_spec=dict(traj_spec), asmc=asmc_p, adrc=adrc_p,
        metrics=metrics, source=source, feedforward_payload=ff, sensors=world.sensors,
        wind=world.wind, raw=data)


__all__ = ["Scenario", "Rates", "PayloadEvent", "PayloadParams", "MetricsParams", "load",
           "from_dict", "resolve", "config_dir", "ParamError", "Helix"]
