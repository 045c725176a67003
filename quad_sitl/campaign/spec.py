"""The campaign file: what to fly, how often, and what counts as success (docs/campaigns.md).

Layout::

    name: example
    base: paper                 # a scenario name or file (relative to the campaign file)
    scenario: {...}             # overrides merged on the base (e.g. duration_s, metrics)
    seed: 2026                  # root entropy of every trial's numpy SeedSequence
    seeds: 16                   # trials per cell
    chunk_size: 64              # trials per Dask task (results do not depend on it)
    matrix:
      controllers: [asmc/adrc, se3/se3]
      scenarios: [paper]        # default: [base]
      levels:                   # named conditions: scenario overrides and/or factor overrides
        calm: {}
        windy: {factors: {wind_mean_m_s: {dist: constant, value: [3, 0, 0]}}}
    factors:                    # random factors (FACTORS below), drawn per trial
      payload_ratio: {dist: uniform, low: 0.8, high: 1.2}
    success: {max_error_m: 0.3, max_attitude_deg: 20, max_flight_error_m: 5}
    metrics: [rms_error_m, max_error_m, ...]   # default: all of METRICS
    escalations:
      - {name: wind, factor: wind_mean_m_s, levels: [0, 2, 4], threshold: 0.8, seeds: 16}
      - {name: delay, delay_margin: true, seeds: 8}   # 0-0.5 s by 10 ms, failure at 1 m

Every bad key gives one line of :class:`SpecError` (all of them at once).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from quad_common import scenario_file
from quad_common.params import ParamError
from quad_sitl import scenario as scenario_mod


class SpecError(ParamError):
    """Bad campaign file: one line per problem."""

    def __init__(self, lines):
        self.lines = list(lines)
        super().__init__("\n".join(self.lines))


@dataclass(frozen=True)
class Factor:
    name: str
    size: int  #: 1 (scalar) or 3 (x, y, z)
    lo: float
    hi: float
    unit: str
    doc: str
    batched: bool = True  #: False: a structural factor (trials grouped by its value)


_F = [
    Factor("payload_ratio", 1, 0.0, 10.0, "", "multiplies the initial payload and every event"),
    Factor("event_size_scale", 1, 0.0, 10.0, "", "multiplies every payload event's delta"),
    Factor("event_time_shift_s", 1, -1e3, 1e3, "s", "added to every payload event's time "
           "(rounded to the physics step; trials sub-batched by it)", batched=False),
    Factor("com_offset_m", 3, -1.0, 1.0, "m", "added to the payload's body-frame offset"),
    Factor("inertia_scale", 1, 0.05, 20.0, "", "multiplies Ixx, Iyy, Izz of the empty vehicle"),
    Factor("wind_mean_m_s", 3, -50.0, 50.0, "m/s", "mean wind, world frame"),
    Factor("gust_sigma_m_s", 3, 0.0, 20.0, "m/s", "Dryden turbulence intensity per axis"),
    Factor("pos_noise_m", 1, 0.0, 10.0, "m", "odometry position noise (std)"),
    Factor("vel_noise_m_s", 1, 0.0, 10.0, "m/s", "odometry velocity noise (std)"),
    Factor("att_noise_rad", 1, 0.0, 1.0, "rad", "odometry attitude noise (std)"),
    Factor("rate_noise_rad_s", 1, 0.0, 10.0, "rad/s", "odometry body-rate noise (std)"),
    Factor("pos_bias_m", 3, -10.0, 10.0, "m", "odometry position bias"),
    Factor("att_bias_rad", 3, -1.0, 1.0, "rad", "odometry attitude bias"),
    Factor("rate_bias_rad_s", 3, -10.0, 10.0, "rad/s", "odometry body-rate bias"),
    Factor("sensor_delay_s", 1, 0.0, 1.0, "s", "odometry transport delay"),
    Factor("rotor_time_constant_s", 1, 1e-4, 1.0, "s", "first-order rotor lag (> 0)"),
    Factor("thrust_scale", 1, 0.1, 10.0, "", "actuators apply this times the commanded wrench"),
    Factor("initial_position_m", 3, -100.0, 100.0, "m", "initial position"),
    Factor("initial_yaw_rad", 1, -math.pi, math.pi, "rad", "initial yaw"),
]
FACTORS = {f.name: f for f in _F}

DISTRIBUTIONS = {
    "constant": ("value",),
    "uniform": ("low", "high"),
    "normal": ("mean", "std"),
    "lognormal": ("mean", "sigma"),  # of log(x)
    "choice": ("values",),
}

METRICS = ("rms_error_m", "max_error_m", "max_attitude_deg", "flight_max_error_m",
           "excursion_m", "mass_error_kg", "settle_s")
SUCCESS_KEYS = {
    "max_error_m": "steady-state max position error on every axis (m)",
    "max_attitude_deg": "steady-state max attitude error (deg)",
    "max_flight_error_m": "max position error over the whole flight (m)",
    "no_divergence": "every signal finite (true/false)",
}
TOP_KEYS = ("name", "description", "base", "scenario", "seed", "seeds", "chunk_size", "matrix",
            "factors", "success", "metrics", "escalations")
ESC_KEYS = ("name", "factor", "levels", "threshold", "seeds", "delay_margin", "failure_m")
#: AdaptiveQuadBench's delay-margin protocol: 0-0.5 s in 10 ms steps, failure at 1 m
DELAY_LEVELS = tuple(round(0.01 * i, 2) for i in range(51))
DELAY_FAILURE_M = 1.0


@dataclass(frozen=True)
class Dist:
    kind: str
    args: dict

    def support(self):
        a = self.args
        if self.kind == "constant":
            return _flat(a["value"]), _flat(a["value"])
        if self.kind == "uniform":
            return _flat(a["low"]), _flat(a["high"])
        if self.kind == "choice":
            vals = [_flat(v) for v in a["values"]]
            return ([min(c) for c in zip(*vals)], [max(c) for c in zip(*vals)])
        return None  # unbounded: clipped to the factor's range when drawn


def _flat(v):
    return list(v) if isinstance(v, (list, tuple)) else [v]


@dataclass(frozen=True)
class Escalation:
    name: str
    factor: str
    levels: tuple
    threshold: float
    seeds: int
    delay_margin: bool = False
    failure_m: float | None = None  #: the delay margin's failure: flight error above this


@dataclass(frozen=True)
class Spec:
    name: str
    description: str
    source: str
    base: str
    scenario_overrides: dict
    seed: int
    seeds: int
    chunk_size: int
    controllers: tuple
    scenarios: tuple
    levels: dict  #: name -> {"scenario": {...}, "factors": {name: Dist}}
    factors: dict  #: name -> Dist
    success: dict
    metrics: tuple
    escalations: tuple = ()
    raw: dict = field(default_factory=dict, compare=False)


def _is_num(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def parse_dist(where, fac: Factor, d, errors):
    """A {dist: KIND, ...} mapping (or a bare number: constant) -> Dist, or None with errors."""
    if _is_num(d) or isinstance(d, list):
        d = {"dist": "constant", "value": d}
    if not isinstance(d, dict) or "dist" not in d:
        errors.append(f"{where}: expected {{dist: {'|'.join(DISTRIBUTIONS)}, ...}}")
        return None
    kind = d["dist"]
    if kind not in DISTRIBUTIONS:
        errors.append(f"{where}.dist: {kind!r} is not one of {', '.join(DISTRIBUTIONS)}")
        return None
    need = DISTRIBUTIONS[kind]
    extra = sorted(set(d) - {"dist", *need})
    missing = [k for k in need if k not in d]
    if extra:
        errors.append(f"{where}.{extra[0]}: unknown key for {kind} (allowed: {', '.join(need)})")
        return None
    if missing:
        errors.append(f"{where}: {kind} needs {', '.join(need)}")
        return None

    def vec(key, v):
        vals = _flat(v)
        if len(vals) not in (1, fac.size) or not all(_is_num(x) for x in vals):
            errors.append(f"{where}.{key}: expected a number" + (
                " or a list of 3 numbers" if fac.size == 3 else ""))
            return None
        return vals

    args = {}
    if kind == "choice":
        if not isinstance(d["values"], list) or not d["values"]:
            errors.append(f"{where}.values: expected a non-empty list")
            return None
        vals = []
        for v in d["values"]:
            got = vec("values", v)
            if got is None:
                return None
            vals.append(got)
        args["values"] = vals
    else:
        for k in need:
            got = vec(k, d[k])
            if got is None:
                return None
            args[k] = got
    n0 = len(errors)
    if kind == "uniform" and any(lo > hi for lo, hi in zip(_b(args["low"], 3), _b(args["high"],
                                                                                     3))):
        errors.append(f"{where}: impossible distribution: uniform low > high")
    if kind == "normal" and any(s < 0 for s in args["std"]):
        errors.append(f"{where}.std: impossible distribution: std < 0")
    if kind == "lognormal" and any(s < 0 for s in args["sigma"]):
        errors.append(f"{where}.sigma: impossible distribution: sigma < 0")
    if len(errors) > n0:
        return None
    dist = Dist(kind, args)
    sup = dist.support()
    if kind == "normal":
        sup = (args["mean"], args["mean"])
    if kind == "lognormal":
        sup = ([math.exp(m) for m in args["mean"]],) * 2
    if sup is not None:
        for lo, hi in zip(*sup):
            if lo < fac.lo or hi > fac.hi:
                what = "support" if kind != "normal" and kind != "lognormal" else "centre"
                errors.append(f"{where}: impossible distribution: its {what} [{lo:g}, {hi:g}] "
                              f"leaves {fac.name}'s range [{fac.lo:g}, {fac.hi:g}] {fac.unit}"
                              .rstrip())
                return None
    return dist


def _b(v, n):
    return v * n if len(v) == 1 else v


def _factor_map(where, data, errors):
    out = {}
    if data is None:
        return out
    if not isinstance(data, dict):
        errors.append(f"{where}: expected a mapping of factor names")
        return out
    for name, d in data.items():
        if name not in FACTORS:
            errors.append(f"{where}.{name}: unknown factor (allowed: {', '.join(FACTORS)})")
            continue
        dist = parse_dist(f"{where}.{name}", FACTORS[name], d, errors)
        if dist is not None:
            out[name] = dist
    return out


def _posint(where, v, errors, default):
    if v is None:
        return default
    if not isinstance(v, int) or isinstance(v, bool) or v < 1:
        errors.append(f"{where}: {v!r} is not a positive integer")
        return default
    return v


def load(path, overrides: dict | None = None) -> Spec:
    """Read and validate a campaign file; raises SpecError with one line per bad key."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise SpecError([f"{path}: cannot be read ({exc.strerror})"]) from None
    except yaml.YAMLError as exc:
        raise SpecError([f"{path}: not YAML ({str(exc).splitlines()[0]})"]) from None
    if overrides:
        data = {**data, **overrides}
    return from_dict(data, source=str(path))


def from_dict(data, source="<dict>") -> Spec:
    errors = []
    if not isinstance(data, dict):
        raise SpecError([f"{source}: expected a mapping"])
    for k in sorted(set(data) - set(TOP_KEYS)):
        errors.append(f"{k}: unknown key (allowed: {', '.join(TOP_KEYS)})")
    here = Path(source).parent if source != "<dict>" else Path.cwd()
    base = _resolve_base(data.get("base", "paper"), here)
    sc_over = data.get("scenario") or {}
    if not isinstance(sc_over, dict):
        errors.append("scenario: expected a mapping of scenario overrides")
        sc_over = {}
    seed = data.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        errors.append(f"seed: {seed!r} is not a non-negative integer")
        seed = 0
    seeds = _posint("seeds", data.get("seeds"), errors, 8)
    chunk = _posint("chunk_size", data.get("chunk_size"), errors, 64)
    matrix = data.get("matrix") or {}
    if not isinstance(matrix, dict):
        errors.append("matrix: expected {controllers, scenarios, levels}")
        matrix = {}
    for k in sorted(set(matrix) - {"controllers", "scenarios", "levels"}):
        errors.append(f"matrix.{k}: unknown key (allowed: controllers, scenarios, levels)")
    ctrls = []
    for i, c in enumerate(matrix.get("controllers") or ["asmc/adrc"]):
        try:
            ctrls.append(str(scenario_mod.parse_controllers(c, f"matrix.controllers[{i}]")))
        except ParamError as exc:
            errors.append(str(exc))
    scenarios = [str(s) for s in (matrix.get("scenarios") or [base])]
    scenarios = [_resolve_base(s, here) for s in scenarios]
    levels = {}
    raw_levels = matrix.get("levels") or {"nominal": {}}
    if not isinstance(raw_levels, dict):
        errors.append("matrix.levels: expected a mapping NAME: {scenario: ..., factors: ...}")
        raw_levels = {}
    for lname, lv in raw_levels.items():
        lv = lv or {}
        if not isinstance(lv, dict) or set(lv) - {"scenario", "factors"}:
            errors.append(f"matrix.levels.{lname}: expected {{scenario: {{...}}, factors: "
                          "{...}}")
            continue
        levels[str(lname)] = {"scenario": lv.get("scenario") or {},
                              "factors": _factor_map(f"matrix.levels.{lname}.factors",
                                                     lv.get("factors"), errors)}
    factors = _factor_map("factors", data.get("factors"), errors)
    success = data.get("success") or {"max_flight_error_m": 5.0, "no_divergence": True}
    if not isinstance(success, dict):
        errors.append("success: expected a mapping")
        success = {}
    for k, v in success.items():
        if k not in SUCCESS_KEYS:
            errors.append(f"success.{k}: unknown criterion (allowed: {', '.join(SUCCESS_KEYS)})")
        elif k == "no_divergence":
            if not isinstance(v, bool):
                errors.append(f"success.no_divergence: {v!r} is not a boolean")
        elif not _is_num(v) or v <= 0:
            errors.append(f"success.{k}: {v!r} is not a positive number")
    mets = data.get("metrics") or list(METRICS)
    for m in mets:
        if m not in METRICS:
            errors.append(f"metrics: {m!r} is not one of {', '.join(METRICS)}")
    escs = []
    for i, e in enumerate(data.get("escalations") or []):
        where = f"escalations[{i}]"
        if not isinstance(e, dict):
            errors.append(f"{where}: expected a mapping")
            continue
        for k in sorted(set(e) - set(ESC_KEYS)):
            errors.append(f"{where}.{k}: unknown key (allowed: {', '.join(ESC_KEYS)})")
        dm = bool(e.get("delay_margin", False))
        fname = "sensor_delay_s" if dm else e.get("factor")
        if fname not in FACTORS:
            errors.append(f"{where}.factor: {fname!r} is not a factor (allowed: "
                          f"{', '.join(FACTORS)})")
            continue
        fac = FACTORS[fname]
        if dm and "levels" not in e:
            lv = DELAY_LEVELS
        else:
            lv = e.get("levels")
            if not isinstance(lv, list) or not lv:
                errors.append(f"{where}.levels: expected a list of levels")
                continue
            bad = [v for v in lv if parse_dist(f"{where}.levels", fac, v, errors) is None]
            if bad:
                continue
            lv = tuple(tuple(v) if isinstance(v, list) else v for v in lv)
        thr = e.get("threshold", 0.5)
        if not _is_num(thr) or not 0.0 < thr <= 1.0:
            errors.append(f"{where}.threshold: {thr!r} is not in (0, 1]")
            thr = 0.5
        fm = e.get("failure_m", DELAY_FAILURE_M if dm else None)
        if fm is not None and (not _is_num(fm) or fm <= 0):
            errors.append(f"{where}.failure_m: {fm!r} is not a positive number")
        escs.append(Escalation(str(e.get("name", fname)), fname, tuple(lv), float(thr),
                               _posint(f"{where}.seeds", e.get("seeds"), errors, seeds), dm,
                               fm))
    if len({e.name for e in escs}) != len(escs):
        errors.append("escalations: names must be unique")
    if errors:
        raise SpecError(errors)
    spec = Spec(
        name=str(data.get("name", Path(source).stem)), description=str(data.get("description",
                                                                                 "")),
        source=source, base=base, scenario_overrides=sc_over, seed=seed, seeds=seeds,
        chunk_size=chunk, controllers=tuple(ctrls), scenarios=tuple(scenarios), levels=levels,
        factors=factors, success=dict(success), metrics=tuple(mets), escalations=tuple(escs),
        raw=data)
    # every scenario of every cell must load (its own one-line errors)
    for sc in scenarios:
        for lname, lv in levels.items():
            try:
                scenario_data(spec, sc, lv["scenario"])
            except ParamError as exc:
                errors.append(f"matrix.levels.{lname} on {sc}: {exc}")
    if errors:
        raise SpecError(errors)
    return spec


def _resolve_base(name, here: Path) -> str:
    p = here / str(name)
    if p.exists():
        return str(p.resolve())
    return str(name)


def _merge(a: dict, b: dict) -> dict:
    out = dict(a)
    for k, v in b.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def scenario_data(spec: Spec, scenario_name: str, level_overrides: dict | None = None,
                  controller: str | None = None) -> dict:
    """The merged scenario mapping of a cell (validated: loads as a Scenario)."""
    over = _merge(spec.scenario_overrides, level_overrides or {})
    if controller:
        over = {**over, "controller": controller}
    data, path = scenario_file.load_mapping(scenario_name, over)
    scenario_mod.from_dict(data, source=str(path))
    return data
