"""Which process is the vehicle: ``--vehicle NAME`` of the launcher.

``NAME`` is, in this order:

1. a built-in vehicle: ``sim`` (our RK4 plant, ``quad_sim_node.node``, the default), ``mujoco``
   (the same node with MuJoCo physics, ``quad_sim_node.mujoco_node``) or ``template`` (the
   minimal bridge of docs/interfaces.md, ``quad_sim_node.bridge_template``; realtime) or
   ``attitude`` (our plant with its own PX4-style attitude + rate loop,
   ``quad_sim_node.attitude_node``: an attitude-level vehicle);
2. an entry point of the group ``quad_control.vehicles`` of any installed distribution, e.g. in
   your setup.py ``entry_points={"quad_control.vehicles": ["px4 = my_bridge.node:main"]}``; the
   process runs ``main()`` of that module (``module:function``) or the module itself
   (``module``);
3. a path to an executable (or a ``.py`` file, run with this Python), or a command on ``PATH``.

Whatever it is, it is started as the node ``quad_sim_node`` of the vehicle namespace with the
launcher's usual arguments (``--ros-args -r __ns:=NS -r __node:=quad_sim_node --params-file
params.yaml``), and must keep the vehicle-bridge contract (docs/interfaces.md, "Vehicle bridge";
quad_common.ros.contract, the table the launcher waits by). Of the parameters it is given,
``mode``, ``duration_s`` and ``expected_{odom,clock}_subscribers`` are the lockstep start
handshake and end of run, which a lockstep vehicle honours; ``scenario`` and ``step_timeout_s``
are our sim node's, which a bridge may ignore; ``--vehicle-param KEY=VALUE`` adds its own.

**What it accepts** (the capability handshake; quad_common.ros.contract.INTERFACES): ``wrench``
(``wrench_cmd``) or ``attitude`` (``attitude_setpoint`` + ``thrust_setpoint``; the launcher then
starts no attitude controller, waits for the vehicle to subscribe the setpoints and not for
``wrench_cmd``). A built-in vehicle declares it here (:data:`ACCEPTS`); for any other it is
``--vehicle-accepts`` (default ``wrench``), and a built-in refuses a contradicting one.
"""

from __future__ import annotations

import os
import shutil
import sys
from importlib.metadata import entry_points

from quad_common.params import ParamError
from quad_sitl.launch.specs import SIM_MODULES, NodeSpec

#: the node name every vehicle process gets (parameter file key, log file name, RT priority)
VEHICLE_NODE = "quad_sim_node"
ENTRY_POINT_GROUP = "quad_control.vehicles"
BUILTIN = {
    "sim": "quad_sim_node.node",
    "mujoco": "quad_sim_node.mujoco_node",
    "template": "quad_sim_node.bridge_template",  # the minimal bridge (realtime only)
    "attitude": "quad_sim_node.attitude_node",  # attitude-level: its own attitude loop
}
#: the command interface each built-in vehicle accepts (the rest: wrench)
ACCEPTS = {"attitude": "attitude"}
INTERFACES = ("wrench", "attitude")  #: = quad_common.ros.contract.INTERFACES (no rclpy here)
#: vehicles that publish every vehicle-side topic of the contract (the simulators); for any
#: other vehicle the launcher waits for the contract's required part only (:func:`optional_topics`)
FULL = SIM_MODULES


def is_ours(spec: NodeSpec) -> bool:
    """One of this package's simulators (they publish every vehicle-side topic)."""
    return spec.module in FULL and spec.argv is None


def optional_topics(spec: NodeSpec, mode: str = "lockstep", flags=()) -> tuple:
    """The vehicle-side topics the launcher must not wait for with this vehicle in ``mode``:
    for ours none, for any other what the contract does not require in that mode
    (quad_common.ros.contract, imported here: it needs rclpy, the CLI starts without it)."""
    from quad_common.ros import contract

    return () if is_ours(spec) else contract.not_required(mode, flags)


def is_attitude_level(spec: NodeSpec) -> bool:
    """The vehicle takes attitude + thrust setpoints (no attitude controller is started)."""
    return getattr(spec, "accepts", "wrench") == "attitude"


def _entry_points():
    try:
        return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}
    except Exception:  # noqa: BLE001 - a broken distribution must not stop the launcher
        return {}


def known() -> list[str]:
    """Names ``--vehicle`` accepts besides paths: the built-ins and the registered ones."""
    return sorted(set(BUILTIN) | set(_entry_points()))


def resolve(name: str | None, accepts: str | None = None) -> NodeSpec:
    """The :class:`NodeSpec` of the vehicle ``name`` (None: ``sim``) accepting ``accepts``
    (None: what it declares, else wrench); ParamError if unknown or contradicting."""
    spec = _resolve(name)
    if accepts is not None and accepts not in INTERFACES:
        raise ParamError(f"--vehicle-accepts {accepts}: not one of {', '.join(INTERFACES)}")
    declared = ACCEPTS.get((name or "sim").strip())
    if declared is not None or (name or "sim").strip() in BUILTIN:
        declared = declared or "wrench"
        if accepts is not None and accepts != declared:
            raise ParamError(f"--vehicle-accepts {accepts}: the vehicle {name or 'sim'} accepts "
                             f"{declared}")
        spec.accepts = declared
    else:
        spec.accepts = accepts or "wrench"
    return spec


def _resolve(name: str | None) -> NodeSpec:
    name = (name or "sim").strip()
    if name in BUILTIN:
        return NodeSpec(VEHICLE_NODE, BUILTIN[name])
    eps = _entry_points()
    if name in eps:
        value = eps[name].value
        module, _, attr = value.partition(":")
        module, attr = module.strip(), attr.strip()
        if not attr:
            return NodeSpec(VEHICLE_NODE, module)
        code = f"import sys; from {module} import {attr} as m; sys.exit(m())"
        return NodeSpec(VEHICLE_NODE, module, argv=[sys.executable, "-c", code])
    path = name if os.sep in name else shutil.which(name)
    if path and os.path.isfile(path):
        path = os.path.abspath(path)
        if path.endswith(".py"):
            return NodeSpec(VEHICLE_NODE, "", argv=[sys.executable, path])
        if os.access(path, os.X_OK):
            return NodeSpec(VEHICLE_NODE, "", argv=[path])
        raise ParamError(f"--vehicle {name}: {path} is not executable")
    raise ParamError(f"--vehicle {name}: not a known vehicle ({', '.join(known())}), an entry "
                     f"point of '{ENTRY_POINT_GROUP}', nor an executable file")
