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
    controller: {position: asmc, attitude: adrc}   # quad_control.core.controllers names
    asmc: {...AsmcParams fields...}            # each law's gains in its own section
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
from quad_control.core.controllers import ATTITUDE, POSITION, attitude_law, position_law
from quad_control.core.trajectory import Helix, Trajectory, from_spec
from quad_sim_node.core import world as world_mod
from quad_sim_node.core.world import PayloadEvent, PayloadParams, World


@dataclass(frozen=True)
class MetricsParams:
    steady_start_s: float = spec(15.0, 0.0, 1e6, "s", "steady-state windows start here")
    exclude_after_event_s: float = spec(5.0, 0.0, 1e3, "s", "transient excluded after each event")
    settle_band: float = spec(0.05, 1e-4, 1.0, "", "mass estimate settled within this fraction")


@dataclass(frozen=True)
class Controllers:
    """Which registered position and attitude controllers fly (``controller:`` section)."""

    position: str = "asmc"
    attitude: str = "adrc"

    def __str__(self):
        return f"{self.position}/{self.attitude}"


@dataclass(frozen=True)
class Scenario:
    """A whole scenario: the vehicle's part (:class:`quad_sim_node.core.world.World`, its fields
    read through as attributes: ``vehicle``, ``events``, ``rates`` ...), the trajectory, the
    controllers and their gains, the metrics' windows."""

    world: World
    description: str
    trajectory: Trajectory
    trajectory_spec: dict
    asmc: AsmcParams
    adrc: AdrcParams
    metrics: MetricsParams
    feedforward_payload: bool = False
    raw: dict = field(default_factory=dict, compare=False, repr=False)
    controller: Controllers = field(default_factory=Controllers)
    #: the Params of every other registered law, by its section name (asmc, adrc: fields above)
    gains: dict = field(default_factory=dict, compare=False)

    name = property(lambda self: self.world.name)
    duration_s = property(lambda self: self.world.duration_s)
    rates = property(lambda self: self.world.rates)
    vehicle = property(lambda self: self.world.vehicle)
    payload = property(lambda self: self.world.payload)
    events = property(lambda self: self.world.events)
    disturbances = property(lambda self: self.world.disturbances)
    sensors = property(lambda self: self.world.sensors)
    wind = property(lambda self: self.world.wind)
    source = property(lambda self: self.world.source)

    def params_for(self, section: str):
        """The Params of the law whose scenario section is ``section``."""
        if section == "asmc":
            return self.asmc
        if section == "adrc":
            return self.adrc
        return self.gains[section]

    def laws(self, position_params=None, attitude_params=None):
        """``(position law, its params, attitude law, its params)`` of the scenario's
        controllers; given Params (arrays for a batch) replace the scenario's."""
        return (position_law(self.controller.position),
                position_params or self.position_params,
                attitude_law(self.controller.attitude),
                attitude_params or self.attitude_params)

    @property
    def position_params(self):
        return self.params_for(position_law(self.controller.position).key)

    @property
    def attitude_params(self):
        return self.params_for(attitude_law(self.controller.attitude).key)

    def total_mass_at(self, t_s: float) -> float:
        m = self.vehicle.mass_kg + self.payload.initial_kg
        for ev in self.events:
            if ev.t_s <= t_s:
                m += ev.delta_kg
        return m


_TOP_KEYS = ("name", "description", "duration_s", "rates", "vehicle", "payload", "disturbances",
             "trajectory", "controller", "asmc", "adrc", "metrics", "feedforward_payload",
             "sensors", "base")


def _law_sections() -> dict:
    """Scenario section -> Params class of every registered law but the paper's two."""
    out = {}
    for law in (*POSITION.values(), *ATTITUDE.values()):
        if law.key not in ("asmc", "adrc"):
            out[law.key] = law.params_cls
    return out


def parse_controllers(value, where: str = "controller") -> Controllers:
    """``{position: NAME, attitude: NAME}`` or ``"POSITION[/ATTITUDE]"`` -> Controllers."""
    if value is None:
        return Controllers()
    if isinstance(value, str):
        pos, _, att = value.partition("/")
        value = {"position": pos, **({"attitude": att} if att else {})}
    if not isinstance(value, dict) or set(value) - {"position", "attitude"}:
        raise ParamError(f"{where}: expected {{position: NAME, attitude: NAME}} or "
                         "'POSITION/ATTITUDE'")
    c = Controllers(**{k: str(v) for k, v in value.items()})
    if c.position not in POSITION:
        raise ParamError(f"{where}.position: {c.position!r} is not one of {sorted(POSITION)}")
    if c.attitude not in ATTITUDE:
        raise ParamError(f"{where}.attitude: {c.attitude!r} is not one of {sorted(ATTITUDE)}")
    return c


def load(name_or_path=None, overrides: dict | None = None) -> Scenario:
    """Read and validate a scenario file (see the module docstring); ``base:`` merges a parent."""
    data, path = scenario_file.load_mapping(name_or_path, overrides)
    return from_dict(data, source=str(path))


def from_dict(data: dict, source: str = "<dict>") -> Scenario:
    """Validate a scenario given as a mapping (the YAML's content)."""
    sections = _law_sections()
    allowed = (*_TOP_KEYS, *sections)
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        raise ParamError(f"{unknown[0]}: unknown key (allowed: "
                         f"{', '.join(k for k in allowed if k != 'base')})")
    world = world_mod.from_dict(data, source)
    traj_spec = data.get("trajectory") or {"type": "helix"}
    trajectory = from_spec(dict(traj_spec))
    asmc_p = from_mapping(AsmcParams, data.get("asmc"), "asmc")
    adrc_p = from_mapping(AdrcParams, data.get("adrc"), "adrc")
    metrics = from_mapping(MetricsParams, data.get("metrics"), "metrics")
    controller = parse_controllers(data.get("controller"))
    gains = {key: from_mapping(cls, data.get(key), key) for key, cls in sections.items()}
    ff = data.get("feedforward_payload", False)
    if not isinstance(ff, bool):
        raise ParamError(f"feedforward_payload: {ff!r} is not a boolean")
    if ff and position_law(controller.position).feedforward_mass_change is None:
        raise ParamError(f"feedforward_payload: the {controller.position} position controller "
                         "takes no payload feed-forward (set it false)")
    return Scenario(
        world=world, description=str(data.get("description", "")), trajectory=trajectory,
        trajectory_spec=dict(traj_spec), asmc=asmc_p, adrc=adrc_p, metrics=metrics,
        feedforward_payload=ff, raw=data, controller=controller, gains=gains)


__all__ = ["Scenario", "Controllers", "parse_controllers", "Rates", "PayloadEvent",
           "PayloadParams", "MetricsParams", "load", "from_dict", "resolve", "config_dir",
           "ParamError", "Helix"]
