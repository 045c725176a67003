"""ROS parameters declared from the core Params dataclasses (one declaration, one validation).

Each dataclass field becomes a ROS parameter with the field's name, its default, and a descriptor
whose description carries the unit and allowed range. Values from a ``--params-file`` are
validated at start-up with the same :func:`quad_common.params.check_value` the scenario
loader uses; a bad value raises :class:`ParamError` naming the parameter and the range, and the
node exits with code 2. Later ``ros2 param set`` calls are validated the same way and refused with
that reason.
"""

from __future__ import annotations

import dataclasses
import difflib

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult

from quad_common.params import ParamError, _range_text, check_value


def _ros_default(v):
    return list(v) if isinstance(v, tuple) else v


def declare_dataclass(node, cls, prefix: str = "", defaults=None):
    """Declare every field of ``cls`` on ``node`` and return the validated instance."""
    values = {}
    for f in dataclasses.fields(cls):
        name = prefix + f.name
        default = getattr(defaults, f.name) if defaults is not None else f.default
        md = f.metadata
        desc = ParameterDescriptor(
            description=f"{md.get('doc', '')} ({_range_text(md)})".strip(),
            dynamic_typing=True,
        )
        value = node.declare_parameter(name, _ros_default(default), desc).value
        if isinstance(default, tuple) and value is not None and not isinstance(value, str):
            value = list(value)
        values[f.name] = check_value(name, value, default, md)
    try:
        return cls(**values)
    except ParamError:
        raise
    except ValueError as exc:
        raise ParamError(str(exc)) from None


def declare_simple(node, name, default, lo=None, hi=None, unit="", doc="", choices=None):
    """Declare and validate one parameter that is not part of a core dataclass."""
    md = {"lo": lo, "hi": hi, "unit": unit, "doc": doc, "choices": choices}
    desc = ParameterDescriptor(description=f"{doc} ({_range_text(md)})", dynamic_typing=True)
    value = node.declare_parameter(name, default, desc).value
    return check_value(name, value, default, md)


def declare_mode(node) -> str:
    """The ``mode`` parameter every node has: ``lockstep`` (simulation owns time) or
    ``realtime`` (the wall clock)."""
    return declare_simple(node, "mode", "lockstep", doc="time mode",
                          choices=("lockstep", "realtime"))


def validating_callback(node, cls, prefix, get_current, apply):
    """on-set-parameters callback: validate changes to ``cls`` fields, then ``apply(new)``."""
    fields = {prefix + f.name: f for f in dataclasses.fields(cls)}

    def cb(params):
        current = get_current()
        changes = {}
        for p in params:
            f = fields.get(p.name)
            if f is None:
                continue
            default = getattr(current, f.name)
            try:
                v = p.value
                if isinstance(default, tuple) and v is not None and not isinstance(v, str):
                    v = list(v)
                changes[f.name] = check_value(p.name, v, default, f.metadata)
            except ParamError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        if changes:
            try:
                apply(dataclasses.replace(current, **changes))
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(cb)


#: set by rclpy itself or by ROS tooling, never declared by our nodes
_ROS_OWN = ("use_sim_time", "start_type_description_service")


def unknown_parameters(node) -> str:
    """'' if every parameter given to ``node`` (``--ros-args -p``, ``--params-file``) is one it
    declared; else one line naming the unknown ones, the nearest declared names and where the
    declared ones are listed. rclpy drops an override it was not asked for without a word, so a
    typo (``gamma_2`` for ``gamma2``) would fly the defaults. Checked after the node's
    constructor has declared everything; the overrides have no public accessor in rclpy. A node
    class may name parameters it is given but does not use in ``TOLERATED_PARAMETERS``."""
    given = getattr(node, "_parameter_overrides", {}) or {}
    declared = set(node._parameters) if hasattr(node, "_parameters") else set()
    tolerated = set(getattr(node, "TOLERATED_PARAMETERS", ()))  # given to every node of a kind
    unknown = sorted(n for n in given if n not in declared and n not in _ROS_OWN
                     and n not in tolerated and not n.startswith("qos_overrides."))
    if not unknown:
        return ""
    parts = []
    for name in unknown:
        near = difflib.get_close_matches(name, sorted(declared), n=1)
        parts.append(f"{name!r}" + (f" (did you mean {near[0]!r}?)" if near else ""))
    return (f"unknown parameter{'s' if len(unknown) > 1 else ''} {', '.join(parts)}: "
            f"this node declares {len(declared)} (`ros2 param list`, or config/nodes/"
            f"{node.get_name()}.yaml)")
