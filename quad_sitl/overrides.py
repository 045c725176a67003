"""The gain-override grammar of ``replay-check --set`` and ``sweep --grid``.

An item is ``KEY=V1,V2,...``. ``KEY`` names a field of the scenario's controller parameters,
``asmc.FIELD`` or ``adrc.FIELD``; for a vector field the values go to every component unless
components are named, ``asmc.k[2]`` or ``asmc.lambda_[0,1]``. Bad input raises one
:class:`~quad_common.params.ParamError` line naming the item.
"""

from __future__ import annotations

import dataclasses
import re

from quad_common.params import ParamError, check_value

_KEY = re.compile(r"^(asmc|adrc)\.([a-z_0-9]+)(?:\[([0-9, ]+)\])?$")


def parse_item(item: str, flag: str = "--set", form: str = "KEY=VALUE"):
    """``'asmc.k[0,1]=2,4'`` -> ``('asmc.k[0,1]', (2.0, 4.0))``; ``flag`` and ``form`` name the
    option and its syntax in the error."""
    if "=" not in item:
        raise ParamError(f"{flag} {item!r}: expected {form}")
    key, text = (x.strip() for x in item.split("=", 1))
    try:
        values = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise ParamError(f"{flag} {item!r}: values must be numbers") from None
    return key, values


def parse_grid_item(text: str):
    """A ``--grid`` item: ``'asmc.k[0,1]=2,4,6'`` -> ``('asmc.k[0,1]', (2.0, 4.0, 6.0))``."""
    key, values = parse_item(text, "--grid", "KEY=V1,V2,...")
    if not values:
        raise ParamError(f"--grid {text!r}: no values")
    return key, values


def resolve_key(params: dict, key: str, flag: str = "--set"):
    """``(section, name, components, field)`` of ``key`` in ``params`` ({"asmc": AsmcParams,
    "adrc": AdrcParams}); ``components`` is None for a scalar field, else the indices named
    (every one when none is)."""
    m = _KEY.match(key)
    if not m:
        raise ParamError(f"{flag} {key!r}: expected asmc.FIELD or adrc.FIELD, with [i,j] for "
                         "components of a vector")
    section, name, comps = m.groups()
    fields = {f.name: f for f in dataclasses.fields(params[section])}
    if name not in fields:
        raise ParamError(f"{flag} {section}.{name}: unknown key (allowed: {', '.join(fields)})")
    current = getattr(params[section], name)
    if not isinstance(current, tuple):
        if comps is not None:
            raise ParamError(f"{flag} {key!r}: {section}.{name} has no components")
        return section, name, None, fields[name]
    idx = (tuple(range(len(current))) if comps is None
           else tuple(int(c) for c in comps.split(",") if c.strip()))
    if not idx or any(i >= len(current) for i in idx):
        raise ParamError(f"{flag} {key!r}: {section}.{name} has components 0 to "
                         f"{len(current) - 1}")
    return section, name, idx, fields[name]


def apply_overrides(asmc_p, adrc_p, items):
    """``['asmc.gamma2=0.5', 'adrc.omega_c_rad_s=20,20,15', 'asmc.k[2]=12']`` applied to the
    Params (``--set``); returns ``(asmc_p, adrc_p)``."""
    params = {"asmc": asmc_p, "adrc": adrc_p}
    for item in items or ():
        key, values = parse_item(item)
        section, name, idx, f = resolve_key(params, key)
        p = params[section]
        current = getattr(p, name)
        if idx is not None:
            new = list(current)
            if len(values) == 1:
                values = values * len(idx)
            if len(values) != len(idx):
                raise ParamError(f"--set {item!r}: give 1 or {len(idx)} values for "
                                 f"components {list(idx)} of {len(new)}")
            for i, v in zip(idx, values):
                new[i] = v
            value = tuple(new)
        else:
            if len(values) != 1:
                raise ParamError(f"--set {item!r}: {section}.{name} takes one number")
            value = values[0] if not isinstance(current, int) else int(values[0])
        value = check_value(f"{section}.{name}", value, current, f.metadata)
        try:
            params[section] = dataclasses.replace(p, **{name: value})
        except ValueError as exc:
            raise ParamError(f"--set {item!r}: {exc}") from None
    return params["asmc"], params["adrc"]


def apply_column(params: dict, key: str, column):
    """Set the field ``key`` of ``params`` ({"asmc": ..., "adrc": ...}, changed in place) to the
    array ``column``, one value per batch member (``--grid``); its extremes are range-checked."""
    section, name, idx, f = resolve_key(params, key, "--grid")
    p = params[section]
    current = getattr(p, name)
    for v in (column.min(), column.max()):
        check_value(f"{section}.{name}", float(v) if idx is None else
                    tuple(float(v) for _ in current), current, f.metadata)
    if idx is None:
        value = column
    else:
        new = list(current)
        for i in idx:
            new[i] = column
        value = tuple(new)
    params[section] = dataclasses.replace(p, **{name: value})
