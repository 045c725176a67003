"""Trials: cells of a spec, the factors of (spec, cell, seed), and batches of them flown at once.

A cell is one controller on one condition: a matrix cell (controller x scenario x level) or an
escalation step (controller x level of the escalated factor). Its trials are seeds 0..S-1.
Everything random about trial i of a cell comes from numpy SeedSequences of entropy ``spec.seed``
and spawn key ``(crc32(condition), i, crc32(what))`` — ``what`` a factor's name, ``wind`` or
``sensor`` — so a trial is reproducible from (spec, cell, seed) alone. The condition of a cell is
its scenario and level (not its controller, nor an escalation's level): every controller, and
every level of an escalation, flies the same sampled vehicles (common random numbers).

:func:`fly` flies a list of trials of one cell as batches of the in-process core
(:func:`quad_sitl.sim.run` with ``batch=N``): every factor is an (N,) array of the vehicle,
payload, wind, sensor or initial state, except the payload event times, whose step is the
structure of the run (trials are grouped by it).
"""

from __future__ import annotations

import dataclasses
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from quad_sim_node.core import plant
from quad_sim_node.core.disturbances import Disturbances, MemberWind
from quad_sim_node.core.world import PayloadEvent
from quad_sitl import metrics as metrics_mod
from quad_sitl import scenario as scenario_mod
from quad_sitl import sim
from quad_sitl.campaign.spec import FACTORS, Dist, Spec, SpecError, _merge, scenario_data

SENSOR_FACTORS = ("pos_noise_m", "vel_noise_m_s", "att_noise_rad", "rate_noise_rad_s",
                  "pos_bias_m", "att_bias_rad", "rate_bias_rad_s", "sensor_delay_s")
SENSOR_FIELD = {"pos_noise_m": "pos_noise_m", "vel_noise_m_s": "vel_noise_m_s",
                "att_noise_rad": "att_noise_rad", "rate_noise_rad_s": "rate_noise_rad_s",
                "pos_bias_m": "pos_bias_m", "att_bias_rad": "att_bias_rad",
                "rate_bias_rad_s": "rate_bias_rad_s", "sensor_delay_s": "delay_s"}
MAX_EVENTS = 4  #: per-event columns kept (ev0.. ev3)


def crc(text: str) -> int:
    return zlib.crc32(text.encode())


@dataclass(frozen=True)
class Cell:
    key: str  #: unique name, e.g. "matrix|asmc/adrc|paper|windy" or "esc|wind|se3/se3|3"
    group: str  #: "matrix" or the escalation's name
    controller: str
    scenario: str
    level: str  #: the matrix level's name, or the escalation level's text
    condition: str  #: the seeding key (scenario and level, without controller)
    seeds: int
    factors: tuple  #: ((name, Dist), ...)
    scenario_overrides: dict
    esc_index: int = -1  #: the escalation level's index (-1: a matrix cell)
    esc_value: float = float("nan")  #: the escalated factor's level (its first component)
    delay_failure_m: float | None = None  #: a delay-margin cell: failure = flight error above


def _stem(name: str) -> str:
    return Path(name).stem


def cells(spec: Spec) -> list[Cell]:
    """Every cell of the spec, in a fixed order."""
    out = []
    for sc in spec.scenarios:
        for lname, lv in spec.levels.items():
            facs = {**spec.factors, **lv["factors"]}
            for ctrl in spec.controllers:
                out.append(Cell(f"matrix|{ctrl}|{_stem(sc)}|{lname}", "matrix", ctrl, sc, lname,
                                f"{_stem(sc)}|{lname}", spec.seeds, tuple(sorted(facs.items())),
                                lv["scenario"]))
    for esc in spec.escalations:
        for ctrl in spec.controllers:
            for i, v in enumerate(esc.levels):
                d = Dist("constant", {"value": list(v) if isinstance(v, tuple) else [v]})
                facs = {**spec.factors, esc.factor: d}
                first = v[0] if isinstance(v, tuple) else v
                out.append(Cell(f"esc|{esc.name}|{ctrl}|{i}", esc.name, ctrl, spec.base,
                                f"{v}", f"esc|{esc.name}", esc.seeds,
                                tuple(sorted(facs.items())), {}, i, float(first),
                                esc.failure_m if esc.delay_margin else None))
    return out


def _seq(spec_seed, cond, i, what):
    return np.random.SeedSequence(spec_seed, spawn_key=(crc(cond), i, crc(what)))


def draw(dist: Dist, size: int, rng: np.random.Generator):
    """One value of ``dist`` (a float, or a list of ``size`` floats)."""
    a = dist.args

    def b(v):
        return np.asarray(v * size if len(v) == 1 else v, dtype=float)

    if dist.kind == "constant":
        v = b(a["value"])
    elif dist.kind == "uniform":
        v = rng.uniform(b(a["low"]), b(a["high"]))
    elif dist.kind == "normal":
        v = rng.normal(b(a["mean"]), b(a["std"]))
    elif dist.kind == "lognormal":
        v = np.exp(rng.normal(b(a["mean"]), b(a["sigma"])))
    else:
        vals = a["values"]
        v = b(vals[int(rng.integers(len(vals)))])
    return v


def sample(spec_seed: int, cell: Cell, i: int) -> dict:
    """The factor values and seeds of trial ``i`` of ``cell``."""
    out = {"seed_entropy": spec_seed, "seed_spawn_key": f"{crc(cell.condition)},{i}"}
    for name, dist in cell.factors:
        fac = FACTORS[name]
        rng = np.random.default_rng(_seq(spec_seed, cell.condition, i, name))
        v = np.clip(draw(dist, fac.size, rng), fac.lo, fac.hi)
        out[name] = float(v[0]) if fac.size == 1 else [float(x) for x in v]
    for what in ("wind", "sensor"):
        st = _seq(spec_seed, cell.condition, i, what).generate_state(1)[0]
        out[f"{what}_seed"] = int(st & 0x7FFFFFFF)
    return out


def structure_key(sc, s: dict):
    """What a batch cannot vary: the physics step of every payload event."""
    shift = s.get("event_time_shift_s", 0.0)
    return tuple(sc.rates.steps(max(ev.t_s + shift, 0.0)) for ev in sc.events)


class ScaledPlant:
    """The RK4 plant whose actuators apply ``scale`` times the commanded wrench (an actuator
    effectiveness error the controllers do not know; ``thrust_scale``)."""

    def __init__(self, scale):
        self.scale = scale

    def step(self, state, thrust_n, tau_nm, dt_s, vehicle, disturbances):
        s = self.scale
        return plant.step(state, thrust_n * s, tuple(t * s for t in tau_nm), dt_s, vehicle,
                          disturbances)

    change_payload = staticmethod(plant.change_payload)


def _col(samples, name, default, comp=None):
    vals = []
    for s in samples:
        v = s.get(name, default)
        vals.append(v if comp is None or not isinstance(v, list) else v[comp])
    return np.asarray(vals, dtype=float)


def batch_scenario(sc, samples: list[dict]):
    """The scenario with every factor of ``samples`` as (N,) arrays; (scenario, x0, physics)."""
    n = len(samples)
    have = set(samples[0])
    w = sc.world
    veh = w.vehicle
    if "inertia_scale" in have:
        k = _col(samples, "inertia_scale", 1.0)
        veh = dataclasses.replace(veh, ixx_kg_m2=veh.ixx_kg_m2 * k, iyy_kg_m2=veh.iyy_kg_m2 * k,
                                  izz_kg_m2=veh.izz_kg_m2 * k)
    if "rotor_time_constant_s" in have:
        veh = dataclasses.replace(veh, motor_time_constant_s=_col(samples,
                                                                  "rotor_time_constant_s", 0.0))
    ratio = _col(samples, "payload_ratio", 1.0)
    size = _col(samples, "event_size_scale", 1.0)
    com = [_col(samples, "com_offset_m", 0.0, c) for c in range(3)] \
        if "com_offset_m" in have else None
    off = w.payload.offset_b_m
    payload = dataclasses.replace(w.payload, initial_kg=w.payload.initial_kg * ratio,
                                  offset_b_m=tuple(o + c for o, c in zip(off, com)) if com
                                  else off)
    shift = samples[0].get("event_time_shift_s", 0.0)  # one structure per batch
    events = tuple(PayloadEvent(max(ev.t_s + shift, 0.0), ev.delta_kg * ratio * size,
                                tuple(o + c for o, c in zip(ev.offset_b_m, com)) if com
                                else ev.offset_b_m) for ev in w.events)
    wind_p = w.wind
    dist = w.disturbances
    if wind_p.active or {"wind_mean_m_s", "gust_sigma_m_s"} & have:
        mean = tuple(_col(samples, "wind_mean_m_s", wind_p.mean_m_s[c], c) if
                     "wind_mean_m_s" in have else wind_p.mean_m_s[c] for c in range(3))
        sig = tuple(_col(samples, "gust_sigma_m_s", wind_p.sigma_m_s[c], c) if
                    "gust_sigma_m_s" in have else wind_p.sigma_m_s[c] for c in range(3))
        wind_p = dataclasses.replace(wind_p, mean_m_s=mean, sigma_m_s=sig,
                                     seed=_col(samples, "wind_seed", 0).astype(np.int64))
        dist = Disturbances(dist.force_terms, dist.torque_terms, MemberWind(wind_p))
    sens = w.sensors
    if not sens.ideal or set(SENSOR_FACTORS) & have:
        repl = {"seed": _col(samples, "sensor_seed", 0).astype(np.int64)}
        for name in SENSOR_FACTORS:
            if name in have:
                f = SENSOR_FIELD[name]
                cur = getattr(sens, f)
                if isinstance(cur, tuple):
                    repl[f] = tuple(_col(samples, name, 0.0, c) for c in range(3))
                else:
                    repl[f] = _col(samples, name, 0.0)
        sens = dataclasses.replace(sens, **repl)
    world = dataclasses.replace(w, vehicle=veh, payload=payload, events=events,
                                disturbances=dist, sensors=sens, wind=wind_p)
    x0 = None
    if "initial_position_m" in have or "initial_yaw_rad" in have:
        x0 = [np.zeros(n) for _ in range(12)]
        if "initial_position_m" in have:
            x0[0:3] = [_col(samples, "initial_position_m", 0.0, c) for c in range(3)]
        if "initial_yaw_rad" in have:
            x0[8] = _col(samples, "initial_yaw_rad", 0.0)
    physics = ScaledPlant(_col(samples, "thrust_scale", 1.0)) if "thrust_scale" in have \
        else None
    return dataclasses.replace(sc, world=world), x0, physics


#: factors a scenario file cannot say (the graph's vehicle takes no initial state and applies
#: the commanded wrench as it is): their trials cannot be flown through the graph
NOT_IN_SCENARIO = ("thrust_scale", "initial_position_m", "initial_yaw_rad")


def _f(v):
    """A (1,) array (or a number) as a plain float."""
    return float(np.asarray(v, dtype=float).reshape(-1)[0])


def trial_overrides(spec: Spec, cell: Cell, i: int) -> dict:
    """Trial ``i`` of ``cell`` as scenario overrides over the cell's scenario file: the spec's
    and the level's overrides, the controller, and every factor where a scenario keeps it
    (vehicle inertia and rotor lag, payload and events, wind and its seed, odometry and its
    seed), each value computed by :func:`batch_scenario` itself (a batch of one), so that the
    file flies the trial's vehicle to the bit. SpecError (one line) for a factor of
    :data:`NOT_IN_SCENARIO`."""
    bad = [n for n, _ in cell.factors if n in NOT_IN_SCENARIO]
    if bad:
        raise SpecError([f"{cell.key} seed {i}: the factors {', '.join(bad)} cannot be written "
                         "in a scenario file"])
    data = scenario_data(spec, cell.scenario, cell.scenario_overrides, cell.controller)
    sc = scenario_mod.from_dict(data, source=cell.scenario)
    s = sample(spec.seed, cell, i)
    bsc, _, _ = batch_scenario(sc, [s])
    w = bsc.world
    have = set(s)
    over = _merge(spec.scenario_overrides, cell.scenario_overrides)
    over["controller"] = cell.controller
    veh = {}
    if "inertia_scale" in have:
        veh.update({k: _f(getattr(w.vehicle, k)) for k in ("ixx_kg_m2", "iyy_kg_m2",
                                                             "izz_kg_m2")})
    if "rotor_time_constant_s" in have:
        veh["motor_time_constant_s"] = _f(w.vehicle.motor_time_constant_s)
    if veh:
        over["vehicle"] = {**over.get("vehicle", {}), **veh}
    over["payload"] = {"initial_kg": _f(w.payload.initial_kg),
                       "offset_b_m": [_f(c) for c in w.payload.offset_b_m],
                       "events": [{"t_s": _f(e.t_s), "delta_kg": _f(e.delta_kg),
                                   "offset_b_m": [_f(c) for c in e.offset_b_m]}
                                  for e in w.events]}
    if w.wind is not sc.world.wind:
        wind = {"mean_m_s": [_f(c) for c in w.wind.mean_m_s],
                "sigma_m_s": [_f(c) for c in w.wind.sigma_m_s], "seed": int(s["wind_seed"])}
        dist = dict(over.get("disturbances", {}))
        dist["wind"] = {**dist.get("wind", {}), **wind}
        over["disturbances"] = dist
    if w.sensors is not sc.world.sensors:
        sens = {"seed": int(s["sensor_seed"])}
        for name in SENSOR_FACTORS:
            if name in have:
                f = SENSOR_FIELD[name]
                v = getattr(w.sensors, f)
                sens[f] = [_f(c) for c in v] if isinstance(v, tuple) else _f(v)
        over["sensors"] = {**over.get("sensors", {}), **sens}
    return over


def _mean(x):
    """Mean over time of a (T, N) array, member by member in the same order whatever N (a
    contiguous row per member: numpy's pairwise sum; axis 0 of (T, N) would sum row-wise)."""
    return np.ascontiguousarray(x.T).mean(axis=1)


def trial_metrics(tr, sc, n) -> dict:
    """Per-member metrics of a batch trace (arrays of N)."""
    d = tr.data
    t = np.asarray(d["t_s"])
    ev_t = [e.t_s for e in sc.events]
    mp = sc.metrics
    mask = metrics_mod.steady_mask(t, ev_t, mp.steady_start_s, mp.exclude_after_event_s)
    e = np.stack([np.asarray(d[f"{a}_m"]) - np.asarray(d[f"{a}_ref_m"]) for a in "xyz"])
    att = np.stack([metrics_mod._wrap(np.asarray(d[f"{a}_rad"]) - np.asarray(d[f"{a}_ref_rad"]))
                    for a in ("roll", "pitch", "yaw")])
    norm = np.sqrt(np.sum(e * e, axis=0))  # (T, N)
    finite = np.all(np.isfinite(e), axis=(0, 1)) & np.all(np.isfinite(att), axis=(0, 1))
    nan = np.full(n, np.nan)
    out = {"diverged": ~finite}
    if mask.any():
        es = np.abs(e[:, mask])
        for j, a in enumerate("xyz"):
            out[f"max_error_{a}_m"] = es[j].max(axis=0)
            out[f"rms_error_{a}_m"] = np.sqrt(_mean(e[j][mask] ** 2))
        out["max_error_m"] = es.max(axis=(0, 1))
        out["rms_error_m"] = np.sqrt(_mean(norm[mask] ** 2))
        out["max_attitude_deg"] = np.degrees(np.abs(att[:, mask]).max(axis=(0, 1)))
    else:
        for a in "xyz":
            out[f"max_error_{a}_m"] = out[f"rms_error_{a}_m"] = nan
        out["max_error_m"] = out["rms_error_m"] = out["max_attitude_deg"] = nan
    out["flight_max_error_m"] = np.where(finite, np.nanmax(np.where(np.isfinite(norm), norm,
                                                                    np.inf), axis=0), np.inf)
    m = np.asarray(d["mass_kg"])
    mh = np.asarray(d["mass_est_kg"])
    ends = ev_t[1:] + [np.inf]
    for j in range(MAX_EVENTS):
        if j >= len(ev_t):
            break
        te, tn = ev_t[j], ends[j]
        win = (t >= te) & (t < te + mp.exclude_after_event_s)
        seg = (t >= te) & (t < tn)
        calm = seg & ~win
        out[f"ev{j}_t_s"] = np.full(n, te)
        out[f"ev{j}_excursion_m"] = norm[win].max(axis=0) if win.any() else nan
        out[f"ev{j}_mass_error_kg"] = _mean(np.abs(mh - m)[calm]) if calm.any() \
            else nan
        ok = np.abs(mh - m) <= mp.settle_band * np.abs(m)
        out[f"ev{j}_settle_s"] = metrics_mod._settle_time(t[seg], ok[seg], te) if seg.any() \
            else nan
    return out


def success(res: dict, criteria: dict, delay_failure_m=None):
    ok = np.ones_like(res["diverged"], dtype=bool)
    if delay_failure_m is not None:  # AdaptiveQuadBench: failure = position error above 1 m
        return ok & ~res["diverged"] & (res["flight_max_error_m"] <= delay_failure_m)
    if criteria.get("no_divergence", True):
        ok &= ~res["diverged"]
    if "max_error_m" in criteria:
        ok &= res["max_error_m"] <= criteria["max_error_m"]
    if "max_attitude_deg" in criteria:
        ok &= res["max_attitude_deg"] <= criteria["max_attitude_deg"]
    if "max_flight_error_m" in criteria:
        ok &= res["flight_max_error_m"] <= criteria["max_flight_error_m"]
    return ok


KEEP = {"rms_error_m": ("rms_error_m", "rms_error_x_m", "rms_error_y_m", "rms_error_z_m"),
        "max_error_m": ("max_error_m", "max_error_x_m", "max_error_y_m", "max_error_z_m"),
        "max_attitude_deg": ("max_attitude_deg",), "flight_max_error_m": ("flight_max_error_m",),
        "excursion_m": ("ev{j}_excursion_m",), "mass_error_kg": ("ev{j}_mass_error_kg",),
        "settle_s": ("ev{j}_settle_s",)}


def family(cell: Cell) -> str:
    """Cells whose trials may share a batch: one scenario, controller, scenario overrides and
    set of factors (an escalation's levels, the seeds of a cell)."""
    import json

    return "|".join((cell.scenario, cell.controller, json.dumps(cell.scenario_overrides,
                                                               sort_keys=True),
                     ",".join(n for n, _ in cell.factors)))


#: the channels of a kept trace (float32, the outer rate): time, position and its reference,
#: attitude and its reference, the true and the estimated total mass
TRACE_CHANNELS = ("t_s", "x_m", "y_m", "z_m", "x_ref_m", "y_ref_m", "z_ref_m", "roll_rad",
                  "pitch_rad", "yaw_rad", "roll_ref_rad", "pitch_ref_rad", "yaw_ref_rad",
                  "mass_kg", "mass_est_kg")


def trace_name(cell_key: str, seed: int) -> str:
    """The file name of a trial's trace: its cell's key made a file name, and its seed,
    e.g. ``matrix_asmc-adrc_paper_windy_s000003.npz``."""
    slug = "".join(c if c.isalnum() or c in "._" else "-" if c == "/" else "_"
                   for c in cell_key)
    return f"{slug}_s{seed:06d}.npz"


def member_trace(data, b: int) -> dict:
    """Member ``b``'s channels (:data:`TRACE_CHANNELS`) of a batch trace, as float32 arrays."""
    out = {}
    for k in TRACE_CHANNELS:
        v = np.asarray(data[k])
        out[k] = (v[:, b] if v.ndim == 2 else v).astype(np.float32)
    return out


def fly(spec: Spec, trials: list, duration_s=None, data=None, traces=None,
        keep_traces=False) -> list[dict]:
    """Fly ``trials`` [(cell, seed), ...] of one :func:`family`; one row (a dict) per trial, in
    their order. ``data``: the family's merged scenario mapping (default: from its files).
    ``traces``: a dict to receive ``{trace_name: member_trace}`` of every failed trial (of
    every trial with ``keep_traces``)."""
    cell0 = trials[0][0]
    if data is None:
        data = scenario_data(spec, cell0.scenario, cell0.scenario_overrides, cell0.controller)
    sc = scenario_mod.from_dict(data, source=cell0.scenario)
    samples = [sample(spec.seed, cell, i) for cell, i in trials]
    groups = {}
    for j, s in enumerate(samples):
        groups.setdefault(structure_key(sc, s), []).append(j)
    rows = [None] * len(trials)
    keep = {"diverged"}
    for m in spec.metrics:
        for c in KEEP[m]:
            keep |= {c.format(j=j) for j in range(MAX_EVENTS)}
    for idx in groups.values():
        group = [samples[j] for j in idx]
        bsc, x0, physics = batch_scenario(sc, group)
        with np.errstate(all="ignore"):
            tr = sim.run(bsc, batch=len(group), duration_s=duration_s, x0=x0, physics=physics)
            res = trial_metrics(tr, bsc, len(group))
        for b, j in enumerate(idx):
            cell, seed = trials[j]
            r1 = {k: v[b:b + 1] for k, v in res.items()}
            ok = bool(success(r1, spec.success, cell.delay_failure_m)[0])
            s = samples[j]
            row = {"cell": cell.key, "group": cell.group, "controller": cell.controller,
                   "scenario": _stem(cell.scenario), "level": cell.level,
                   "esc_index": cell.esc_index, "esc_value": cell.esc_value, "seed": seed,
                   "seed_entropy": s["seed_entropy"], "seed_spawn_key": s["seed_spawn_key"],
                   "wind_seed": s["wind_seed"], "sensor_seed": s["sensor_seed"],
                   "success": ok}
            for name, _ in cell.factors:
                v = s[name]
                if isinstance(v, list):
                    for c, a in zip(v, "xyz"):
                        row[f"f_{name}_{a}"] = c
                else:
                    row[f"f_{name}"] = v
            for k, v in res.items():
                if k in keep or k.endswith("_t_s"):
                    row[k] = bool(v[b]) if k == "diverged" else float(v[b])
            rows[j] = row
            if traces is not None and (keep_traces or not ok):
                traces[trace_name(cell.key, seed)] = {
                    "cell": np.array(cell.key), "seed": np.array(seed),
                    **member_trace(tr.data, b)}
    return rows
