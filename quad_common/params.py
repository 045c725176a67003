"""Parameters declared once: type, unit, default, range and description on the dataclass field.

``spec(default, lo, hi, unit, doc)`` builds a dataclass field carrying that metadata;
``from_mapping(cls, data, where)`` builds a Params dataclass from a YAML mapping, rejecting unknown
keys, wrong types, wrong vector lengths and out-of-range values with a :class:`ParamError` naming
the key and the allowed range. The ROS nodes declare their parameters from the same metadata.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import field


class ParamError(ValueError):
    """A parameter or scenario value is wrong; the message names the key and what is allowed."""


def spec(default, lo=None, hi=None, unit="", doc="", choices=None):
    """A dataclass field with its range [lo, hi] (inclusive), unit and description."""
    return field(default=default, metadata={"lo": lo, "hi": hi, "unit": unit, "doc": doc,
                                            "choices": choices})


def _range_text(md):
    if md.get("choices"):
        return f"one of {list(md['choices'])}"
    lo = "-inf" if md.get("lo") is None else repr(md["lo"])
    hi = "inf" if md.get("hi") is None else repr(md["hi"])
    unit = f" {md['unit']}" if md.get("unit") else ""
    return f"[{lo}, {hi}]{unit}"


def check_value(name, value, default, md):
    """Validate one value against its field's default type and metadata; return it normalised."""
    if md.get("choices"):
        if value not in md["choices"]:
            raise ParamError(f"{name}: {value!r} is not {_range_text(md)}")
        return value
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ParamError(f"{name}: {value!r} is not a boolean (true/false)")
        return value
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ParamError(f"{name}: {value!r} is not a string")
        return value
    if isinstance(default, tuple):
        if not isinstance(value, (list, tuple)) or len(value) != len(default):
            raise ParamError(f"{name}: {value!r} must be a list of {len(default)} numbers, "
                             f"each in {_range_text(md)}")
        return tuple(check_value(f"{name}[{i}]", v, default[i], md) for i, v in enumerate(value))
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParamError(f"{name}: {value!r} is not a number in {_range_text(md)}")
    v = float(value) if isinstance(default, float) else value
    if isinstance(default, int) and not isinstance(value, int):
        raise ParamError(f"{name}: {value!r} is not an integer in {_range_text(md)}")
    if isinstance(v, float) and math.isnan(v):
        raise ParamError(f"{name}: NaN is not a number in {_range_text(md)}")
    lo, hi = md.get("lo"), md.get("hi")
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise ParamError(f"{name}: {value!r} is out of range {_range_text(md)}")
    return v


def from_mapping(cls, data, where: str, base=None):
    """Build ``cls`` from a mapping of field values (missing fields keep ``base``'s or defaults)."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ParamError(f"{where}: expected a mapping of keys, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ParamError(f"{where}.{unknown[0]}: unknown key (allowed: {', '.join(fields)})")
    kwargs = {}
    for name, value in data.items():
        f = fields[name]
        default = getattr(base, name) if base is not None else f.default
        kwargs[name] = check_value(f"{where}.{name}", value, default, f.metadata)
    try:
        if base is not None:
            return dataclasses.replace(base, **kwargs)
        return cls(**kwargs)
    except ParamError:
        raise
    except ValueError as exc:
        raise ParamError(f"{where}: {exc}") from None


def describe(cls):
    """Rows (name, default, range text, doc) for documentation and ROS parameter descriptors."""
    return [(f.name, f.default, _range_text(f.metadata), f.metadata.get("doc", ""),
             f.metadata.get("unit", "")) for f in dataclasses.fields(cls)]


def to_mapping(obj):
    """A Params dataclass as a plain YAML-ready dict (tuples as lists)."""
    out = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        out[f.name] = list(v) if isinstance(v, tuple) else v
    return out


def param_values(params):
    """Every numeric value of a Params dataclass, flattened: a batched gain (an (N,) array, as
    the sweep makes them) selects the numpy back-end even when the inputs are floats."""
    out = []
    for f in dataclasses.fields(params):
        v = getattr(params, f.name)
        if isinstance(v, tuple):
            out.extend(v)
        elif not isinstance(v, (bool, str)):
            out.append(v)
    return out
