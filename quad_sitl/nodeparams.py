"""config/nodes/<node>.yaml: each node's ROS parameters for the paper scenario, generated.

One file per node in the ``ros__parameters`` form, so that on a full install
``ros2 run quad_control <node> --ros-args -r __ns:=/quad --params-file config/nodes/<node>.yaml``
flies the paper's gains. The files are not written by hand: :func:`generate` builds each node
class of the launcher's graph (:func:`quad_sitl.launch.graph.node_specs`) in a private rclpy
context, with the parameters the launcher gives it for ``paper``, and writes back every parameter
the node declared, with its value and, as a comment, its description (unit and range). A
parameter a node adds, drops or changes therefore reaches the files by regenerating::

    .venv/bin/python -m quad_sitl.nodeparams

and test/test_nodeparams.py fails until then.

Where the files differ from the launcher's ``<workdir>/params.yaml`` for ``paper``, on purpose:
``scenario`` is the shipped name (``paper``, found in the source tree or the installed share)
instead of an absolute path; ``duration_s`` is 0 (the scenario's own 120 s); and the simulator
waits for the four nodes' ``/clock`` subscribers, not five (the launcher's listener is the fifth).
"""

from __future__ import annotations

import importlib
import inspect
import os
import sys
from pathlib import Path

import yaml

from quad_sitl import scenario as scenario_mod
from quad_sitl.launch import domains
from quad_sitl.launch import graph as graph_mod

SCENARIO = "paper"
MODE = "lockstep"
OUT_DIR = Path(__file__).resolve().parents[1] / "config" / "nodes"
COMMAND = ".venv/bin/python -m quad_sitl.nodeparams"

#: Other processes that take a graph node's place (its spec name) and, when they declare other
#: parameters, get a file of their own under this name (their console script).
VARIANTS = {"mujoco_sim_node": ("quad_sim_node", "quad_sim_node.mujoco_node")}

#: Parameters every rclpy node declares by itself: left out, or described here.
SKIP = {"start_type_description_service"}  # read-only, rcl's own
BUILTIN_DOC = {"use_sim_time": "take time from /clock (the simulator's) instead of the wall clock"}

#: Per-node lines for the file's header (how else the node is run).
NOTES = {
    "asmc_position_node": "Realtime: -p mode:=realtime -p use_sim_time:=false (and no remap).",
    "adrc_attitude_node": "Realtime: -p mode:=realtime -p use_sim_time:=false.",
    "trajectory_node": "Realtime: -p mode:=realtime -p use_sim_time:=false.",
}


def specs(scenario: str = SCENARIO, mode: str = MODE) -> dict:
    """``{file stem: NodeSpec}``: the launcher's nodes for ``scenario`` (the scenario by name,
    the simulator waiting for the graph's own four /clock subscribers) and :data:`VARIANTS`."""
    sc = scenario_mod.load(str(scenario_mod.resolve(scenario)))
    out = {s.name: s for s in graph_mod.node_specs(sc, scenario, mode)}
    for stem, (name, module) in VARIANTS.items():
        vehicle = graph_mod.NodeSpec(name, module)
        out[stem] = graph_mod.node_specs(sc, scenario, mode, vehicle=vehicle)[0]
    return out


def node_class(module: str, name: str):
    """The rclpy Node subclass defined in ``module`` whose NODE_NAME is ``name``, else the one
    Node subclass defined there (a generic node the launcher names)."""
    from rclpy.node import Node

    mod = importlib.import_module(module)
    defined = [c for _, c in inspect.getmembers(mod, inspect.isclass)
               if issubclass(c, Node) and c.__module__ == mod.__name__]
    named = [c for c in defined if getattr(c, "NODE_NAME", None) == name]
    found = named or defined
    if len(found) != 1:
        raise LookupError(f"{module}: {len(found)} Node classes for {name!r}")
    return found[0]


def declared(spec, context) -> list:
    """``[(name, value, description)]`` of every parameter node ``spec`` declares when built
    with ``spec.params``, in declaration order."""
    from rclpy.parameter import Parameter

    overrides = [Parameter(k, value=list(v) if isinstance(v, tuple) else v)
                 for k, v in spec.params.items()]
    node = node_class(spec.module, spec.name)(
        context=context, parameter_overrides=overrides, enable_rosout=False,
        start_parameter_services=False)
    try:
        names = [n for n in node.list_parameters([], 0).names if n not in SKIP]
        values = node.get_parameters(names)
        descs = node.describe_parameters(names)
        return [(n, p.value, d.description or BUILTIN_DOC.get(n, ""))
                for n, p, d in zip(names, values, descs)]
    finally:
        node.destroy_node()


def collect(scenario: str = SCENARIO) -> dict:
    """``{file stem: (NodeSpec, declared(...))}`` for every node, the nodes built in a private
    rclpy context (a domain of its own, discovery on localhost) that nothing else joins; a
    variant declaring exactly what its graph node declares is left out (that file serves it)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    saved = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    ctx = rclpy.context.Context()
    claim = domains.claim()  # a domain id no graph (and no other collect) of this machine holds
    try:
        rclpy.init(context=ctx, domain_id=claim.domain,
                   signal_handler_options=SignalHandlerOptions.NO)
        out = {stem: (spec, declared(spec, ctx)) for stem, spec in specs(scenario).items()}
    finally:
        rclpy.try_shutdown(context=ctx)
        claim.release()
        if saved is None:
            os.environ.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
        else:
            os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = saved
    for stem, (name, _) in VARIANTS.items():
        if out[stem][1] == out[name][1]:
            del out[stem]
    return out


def _yaml_value(v) -> str:
    text = yaml.safe_dump(v, default_flow_style=True, width=10**6).strip()
    return text[:-3].strip() if text.endswith("\n...") else text


def _comment(desc: str, value) -> str:
    # declare_simple gives strings and booleans the range "[-inf, inf]": say nothing then
    if isinstance(value, (str, bool)):
        desc = desc.replace(" ([-inf, inf])", "")
    return desc


def render(stem: str, spec, params: list, scenario: str = SCENARIO, also=()) -> str:
    """The text of config/nodes/<stem>.yaml; ``also``: the variants it serves as well."""
    ros_args = " ".join(["-r __ns:=/quad", *(f"-r {k}:={v}" for k, v in spec.remaps.items())])
    lines = [
        f"# {stem}: the ROS 2 parameters that fly config/scenarios/{scenario}.yaml ({MODE}).",
        f"# Generated from the node's declarations by `{COMMAND}`;",
        "# do not edit (test/test_nodeparams.py compares). Comments: what ([lo, hi] unit).",
        f"#   ros2 run quad_control {stem} --ros-args {ros_args} \\",
        f"#     --params-file config/nodes/{stem}.yaml",
    ]
    if also:
        lines.append(f"# Also for {', '.join(also)} (the same node name and parameters).")
    if stem in NOTES:
        lines.append(f"# {NOTES[stem]}")
    lines += ["/**:", "  ros__parameters:"]
    group = None
    for name, value, desc in params:
        g = name.rpartition(".")[0]
        if g != group and group is not None:
            lines.append("")
        group = g
        comment = _comment(desc, value)
        if comment:
            lines.append(f"    # {comment}")
        lines.append(f"    {name}: {_yaml_value(value)}")
    return "\n".join(lines) + "\n"


def expected(scenario: str = SCENARIO) -> dict:
    """``{file name: text}`` as :func:`generate` would write them."""
    nodes = collect(scenario)
    folded = {}
    for stem, (name, _) in VARIANTS.items():
        if stem not in nodes:
            folded.setdefault(name, []).append(stem)
    return {f"{stem}.yaml": render(stem, spec, params, scenario, folded.get(stem, ()))
            for stem, (spec, params) in nodes.items()}


def generate(out_dir: Path = OUT_DIR, scenario: str = SCENARIO) -> list:
    """Write the files to ``out_dir`` (stale ``*.yaml`` there removed); return those changed."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = expected(scenario)
    changed = []
    for old in out_dir.glob("*.yaml"):
        if old.name not in files:
            old.unlink()
            changed.append(old)
    for name, text in files.items():
        path = out_dir / name
        if not path.exists() or path.read_text() != text:
            path.write_text(text)
            changed.append(path)
    return changed


def main() -> int:
    changed = generate()
    for p in changed:
        print(f"wrote {p}" if p.exists() else f"removed {p}")
    if not changed:
        print(f"{OUT_DIR}: up to date")
    return 0


if __name__ == "__main__":
    sys.exit(main())
