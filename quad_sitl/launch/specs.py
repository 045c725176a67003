"""What the graph is made of: one :class:`NodeSpec` per node, its parameters derived from the
scenario (:func:`node_specs`), the part of the graph a host runs (:func:`select_nodes`), and the
parameter file in the ``ros__parameters`` form (:func:`params_yaml`), and a scenario with
overrides written as a file every node reads (:func:`derived_scenario`)."""

from __future__ import annotations

import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from quad_common.params import to_mapping
from quad_control.core import controllers
from quad_sitl import scenario as scenario_mod


@dataclass
class NodeSpec:
    name: str  #: node name (also the log file's name)
    module: str  #: python module with a main()
    params: dict = field(default_factory=dict)
    argv: list | None = None  #: full command instead of ``python -m module``
    remaps: dict = field(default_factory=dict)  #: topic remappings (``-r from:=to``)
    #: a vehicle's command interface (quad_common.ros.contract.INTERFACES): ``wrench``
    #: (wrench_cmd, from the attitude controller) or ``attitude`` (attitude + thrust setpoints
    #: from the position controller; no attitude controller is started)
    accepts: str = "wrench"

    def remap_args(self) -> list:
        """``remaps`` as ROS arguments: ``["-r", "from:=to", ...]``."""
        return [a for k, v in self.remaps.items() for a in ("-r", f"{k}:={v}")]


#: The vehicles of this package (our plant, MuJoCo): they publish every vehicle-side topic of the
#: contract, ``odom_outer`` included.
SIM_MODULES = ("quad_sim_node.node", "quad_sim_node.mujoco_node", "quad_sim_node.attitude_node")


def node_specs(sc: scenario_mod.Scenario, scenario_path: str, mode: str, duration_s=None,
               expected_odom_subscribers=2, expected_clock_subscribers=4,
               step_timeout_s=10.0, vehicle: NodeSpec | None = None):
    """The four nodes with their parameters, derived from the scenario (three for an
    attitude-level vehicle, ``vehicle.accepts == "attitude"``: it has its own attitude
    controller, the ADRC is left out and the ASMC's setpoints go to the vehicle).

    In lockstep with one of our vehicles (:data:`SIM_MODULES`) the ASMC's ``odom`` is remapped
    to ``odom_outer`` (the outer-tick odometry only): it is then not woken by the 4 in 5
    messages it does not use, on the critical path of every tick (docs/performance.md)."""
    r = sc.rates
    sim_time = mode == "lockstep"
    pos_law = controllers.position_law(sc.controller.position)
    att_law = controllers.attitude_law(sc.controller.attitude)
    sim = vehicle or NodeSpec("quad_sim_node", "quad_sim_node.node")
    sim.params = {"scenario": scenario_path, "mode": mode,
                  "duration_s": float(duration_s or 0.0),
                  "expected_odom_subscribers": int(expected_odom_subscribers),
                  "expected_clock_subscribers": int(expected_clock_subscribers),
                  "step_timeout_s": float(step_timeout_s),
                  "applied_every_tick": bool(att_law.uses_applied_torque(sc.attitude_params)),
                  **sim.params}
    traj = NodeSpec("trajectory_node", "quad_control.nodes.trajectory_node",
                    {"scenario": scenario_path, "mode": mode, "rate_hz": float(r.outer_hz),
                     "use_sim_time": sim_time})
    asmc = NodeSpec("asmc_position_node", "quad_control.nodes.asmc_position_node",
                    {"controller": pos_law.name, **to_mapping(sc.position_params), "mode": mode,
                     "rate_hz": float(r.outer_hz),
                     "feedforward_payload": bool(sc.feedforward_payload),
                     "use_sim_time": sim_time})
    if mode == "lockstep" and sim.module in SIM_MODULES and sim.argv is None:
        asmc.remaps = {"odom": "odom_outer"}
    adrc = NodeSpec("adrc_attitude_node", "quad_control.nodes.adrc_attitude_node",
                    {"controller": att_law.name, **to_mapping(sc.attitude_params), "mode": mode,
                     "rate_hz": float(r.inner_hz), "setpoint_rate_hz": float(r.outer_hz),
                     "gravity_m_s2": float(pos_law.gravity_m_s2(sc.position_params)),
                     "use_sim_time": sim_time})
    if sim.accepts == "attitude":
        sim.params["applied_every_tick"] = False  # no ESO listens
        return [sim, traj, asmc]
    return [sim, traj, asmc, adrc]


#: ``quad-sitl run --nodes``: the vehicle side of the graph (the first spec of
#: :func:`node_specs`, whichever vehicle it is) and the controller side, which may run on two
#: hosts in realtime mode (README, "Realtime across two hosts"); or node names, comma-separated.
NODE_GROUPS = ("all", "vehicle", "controllers")


def select_nodes(specs, which: str = "all") -> list:
    """The specs ``which`` names: ``all``, ``vehicle``, ``controllers`` or ``name1,name2``;
    ValueError naming what is unknown."""
    which = (which or "all").strip()
    if which == "all":
        return list(specs)
    if which == "vehicle":
        return list(specs[:1])
    if which == "controllers":
        return list(specs[1:])
    names = [n.strip() for n in which.split(",") if n.strip()]
    known = [s.name for s in specs]
    bad = [n for n in names if n not in known]
    if bad or not names:
        raise ValueError(f"--nodes {which!r}: unknown node {', '.join(bad) or '(none)'}; "
                         f"use {', '.join(NODE_GROUPS)} or names from {', '.join(known)}")
    return [s for s in specs if s.name in names]


def params_yaml(specs, namespace: str) -> str:
    """The parameter file of ``specs`` in ``namespace`` (``/NS/node: ros__parameters: ...``)."""
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    doc = {f"{ns}/{s.name}": {"ros__parameters": s.params} for s in specs}
    return yaml.safe_dump(doc, sort_keys=False)


def derived_scenario(path: str, overrides: Mapping, workdir) -> tuple[str, str]:
    """``<workdir>/scenario.yaml``: ``base:`` the scenario file, then ``overrides`` (validated
    first, so that a bad one is one line before anything starts); (its path, the workdir)."""
    name = scenario_mod.load(path, dict(overrides)).name
    wd = Path(workdir or tempfile.mkdtemp(prefix="quad-sitl-"))
    wd.mkdir(parents=True, exist_ok=True)
    out = wd / "scenario.yaml"
    out.write_text(yaml.safe_dump({"base": path, "name": name, **_plain(overrides)},
                                  sort_keys=False))
    return str(out), str(wd)


def _plain(value):
    """Mappings and sequences as YAML-ready dicts and lists."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value
