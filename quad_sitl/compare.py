"""Controller comparison on equal terms (issue 16, items 3-4): the symmetric terms, enforced; the
one tuning procedure every pairing goes through; the metrics every pairing is judged by.

**Symmetric terms** (docs/baselines.md, "Comparison protocol"). :func:`symmetric` takes a
scenario and returns it with every law's shared fields set from the scenario's ``asmc`` and
``adrc`` sections (the paper's controllers define what the vehicle's operator knows):

* initial mass: ``mass_kg`` of se3 / pid = ``asmc.initial_mass_kg``; the PID's hover-thrust
  bounds = the ASMC's projection bounds m_min g, m_max g;
* limits: tilt, thrust floor and cap of every position law = the ASMC's; the torque limit and
  the nominal inertia of every attitude law = the ADRC's;
* sensor data: the INDI filters the applied torque iff the ADRC's ESO is fed it
  (``adrc.use_applied_torque``); every law reads the same odometry (the sim gives it to all);
* reference and payload feed-forward: scenario-wide (``trajectory``, ``feedforward_payload``),
  so every law gets the same reference with position, velocity, acceleration and yaw, and the
  payload feed-forward goes to all laws or to none (every registered position law takes it).

:func:`check_symmetric` raises if a scenario breaks one of these; :func:`load` = load +
:func:`symmetric` + :func:`check_symmetric`.

**Tuning** (:func:`tune`): the same budget of evaluations (default 256) per pairing, flown as
one batched simulation of the nominal scenario (paper, ideal vehicle): candidates drawn
log-uniformly within the ranges of :data:`SPACE` (each law's main gains; x and y share a value)
with a fixed seed, the laws' own defaults as member 0. Objective :func:`objective` (smaller is
better). Every other field keeps the scenario's value.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from quad_common.params import ParamError
from quad_control.core import controllers
from quad_sitl import metrics, sim
from quad_sitl import scenario as scenario_mod

#: the pairings compared (position/attitude)
PAIRINGS = ("asmc/adrc", "se3/se3", "pid/pid", "asmc/indi")

XY, Z, ALL = (0, 1), (2,), None

#: each law's main gains and their search ranges [lo, hi] (log-uniform): (field, components, lo,
#: hi). Physically sane: time constants from ~0.02 s to ~10 s on the position loops, inner-loop
#: bandwidths below ~1/4 of the 500 Hz attitude rate, observer bandwidths with omega_o h <= 0.3.
SPACE = {
    "asmc": (("lambda_", XY, 0.3, 10.0), ("lambda_", Z, 0.5, 20.0),
             ("k", XY, 0.5, 30.0), ("k", Z, 1.0, 60.0),
             ("gamma1", XY, 0.5, 100.0), ("gamma1", Z, 1.0, 1000.0),
             ("gamma2", ALL, 0.05, 5.0)),
    "adrc": (("omega_o_rad_s", XY, 15.0, 150.0), ("omega_o_rad_s", Z, 15.0, 150.0),
             ("omega_c_rad_s", XY, 3.0, 40.0), ("omega_c_rad_s", Z, 3.0, 40.0)),
    "se3_position": (("kx", XY, 0.5, 50.0), ("kx", Z, 1.0, 100.0),
                     ("kv", XY, 0.5, 30.0), ("kv", Z, 1.0, 40.0),
                     ("ki", XY, 0.05, 50.0), ("ki", Z, 0.1, 100.0)),
    "se3_attitude": (("k_r", XY, 20.0, 3000.0), ("k_r", Z, 10.0, 1000.0),
                     ("k_omega", XY, 3.0, 120.0), ("k_omega", Z, 2.0, 80.0),
                     ("k_i", XY, 1.0, 2000.0), ("k_i", Z, 1.0, 500.0)),
    "pid_position": (("kp_pos", XY, 0.2, 10.0), ("kp_pos", Z, 0.2, 10.0),
                     ("kp_vel", XY, 0.5, 20.0), ("kp_vel", Z, 0.5, 30.0),
                     ("ki_vel", XY, 0.05, 20.0), ("ki_vel", Z, 0.05, 40.0)),
    "pid_attitude": (("k_att", XY, 1.0, 30.0), ("k_att", Z, 0.5, 15.0),
                     ("kp_rate", XY, 5.0, 200.0), ("kp_rate", Z, 2.0, 100.0),
                     ("ki_rate", XY, 5.0, 2000.0), ("ki_rate", Z, 1.0, 500.0)),
    "indi": (("k_eta", XY, 20.0, 3000.0), ("k_eta", Z, 10.0, 1000.0),
             ("k_omega", XY, 3.0, 120.0), ("k_omega", Z, 2.0, 80.0)),
}

#: objective weights: J = e_ss + W_EXCURSION e_event + W_ATT att_ss (m, m, deg)
W_EXCURSION = 0.1
W_ATT = 0.001  # 1 mm per degree
DIVERGED_ERROR_M = 2.0  #: a 3-D position error above this after take-off = diverged
DIVERGED_TILT_RAD = 1.2  #: |roll| or |pitch| above this = diverged
RECOVERY_BAND_M = 0.03  #: recovered once the 3-D error stays below this


def pairing_of(text: str) -> tuple:
    c = scenario_mod.parse_controllers(text)
    return c.position, c.attitude


def slug(pairing: str) -> str:
    """``se3/adrc`` -> ``se3_adrc`` (the compare/ scenario file's name)."""
    return pairing.replace("/", "_")


def sections(pairing: str) -> tuple:
    """The scenario sections of the pairing's two laws."""
    pos, att = pairing_of(pairing)
    return controllers.position_law(pos).key, controllers.attitude_law(att).key


# ------------------------------------------------------------------------------ symmetric terms

def shared_fields(sc) -> dict:
    """Section -> {field: value} that every law of ``sc`` must share (module docstring)."""
    a, d = sc.asmc, sc.adrc
    pos = {"max_tilt_rad": a.max_tilt_rad, "min_thrust_n": a.min_thrust_n,
           "max_thrust_n": a.max_thrust_n, "gravity_m_s2": a.gravity_m_s2}
    att = {"inertia_kg_m2": d.inertia_kg_m2, "torque_max_nm": d.torque_max_nm}
    return {
        "se3_position": {**pos, "mass_kg": a.initial_mass_kg},
        "pid_position": {**pos, "mass_kg": a.initial_mass_kg,
                         "hte_min_n": a.mass_min_kg * a.gravity_m_s2,
                         "hte_max_n": a.mass_max_kg * a.gravity_m_s2},
        "se3_attitude": dict(att),
        "pid_attitude": dict(att),
        "indi": {**att, "use_applied_torque": d.use_applied_torque},
    }


def symmetric(sc):
    """``sc`` with every law's shared fields set from its asmc / adrc sections."""
    gains = dict(sc.gains)
    for key, vals in shared_fields(sc).items():
        gains[key] = dataclasses.replace(gains[key], **vals)
    return dataclasses.replace(sc, gains=gains)


def _same(a, b):
    if isinstance(a, tuple) or isinstance(b, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b
    return math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=0.0)


def check_symmetric(sc):
    """ParamError naming the first field in which a law of ``sc`` differs from the shared terms."""
    for key, vals in shared_fields(sc).items():
        p = sc.params_for(key)
        for name, want in vals.items():
            if not _same(getattr(p, name), want):
                raise ParamError(f"{key}.{name}: {getattr(p, name)!r} differs from the shared "
                                 f"term {want!r} (quad_sitl.compare.symmetric)")
    return sc


def load(name_or_path, pairing: str | None = None, overrides: dict | None = None):
    """A scenario with the symmetric terms enforced; ``pairing`` sets ``controller:``."""
    over = dict(overrides or {})
    if pairing is not None:
        over["controller"] = pairing
    return check_symmetric(symmetric(scenario_mod.load(name_or_path, over)))


# ------------------------------------------------------------------------------------ metrics

def _err(data):
    e = np.stack([np.asarray(data[f"{a}_m"]) - np.asarray(data[f"{a}_ref_m"]) for a in "xyz"])
    return np.sqrt(np.sum(e ** 2, axis=0))  # (T,) or (T, N)


def diverged(data, t_from_s: float = 5.0):
    """Per member: a non-finite signal, a 3-D error above DIVERGED_ERROR_M after ``t_from_s``
    or a tilt above DIVERGED_TILT_RAD."""
    t = np.asarray(data["t_s"])
    e = _err(data)
    tilt = np.maximum(np.abs(np.asarray(data["roll_rad"])), np.abs(np.asarray(data["pitch_rad"])))
    late = t >= t_from_s
    bad = ~np.all(np.isfinite(e), axis=0) | ~np.all(np.isfinite(tilt), axis=0)
    with np.errstate(invalid="ignore"):
        bad |= np.any(np.nan_to_num(e[late], nan=np.inf) > DIVERGED_ERROR_M, axis=0)
        bad |= np.any(np.nan_to_num(tilt, nan=np.inf) > DIVERGED_TILT_RAD, axis=0)
    return bad


def _saturation_s(data, pos_p, att_p):
    """Seconds (at the outer-loop samples) with the commanded thrust at a bound or a commanded
    torque component within 0.1 % of its limit."""
    t = np.asarray(data["t_s"])
    dt = float(np.median(np.diff(t)))
    thr = np.asarray(data["thrust_n"])
    sat = (thr >= 0.999 * np.asarray(pos_p.max_thrust_n)) | \
          (thr <= 1.001 * np.asarray(pos_p.min_thrust_n))
    for i, a in enumerate("xyz"):
        lim = np.asarray(att_p.torque_max_nm[i])
        sat |= np.abs(np.asarray(data[f"tau_{a}_nm"])) >= 0.999 * lim
    return np.sum(sat, axis=0) * dt


def evaluate(sc, tr, pos_p=None, att_p=None) -> dict:
    """The comparison metrics of a trace (floats, or lists for a batch)."""
    pos_p = pos_p or sc.position_params
    att_p = att_p or sc.attitude_params
    data = tr.data
    mp = sc.metrics
    ev_t = [e.t_s for e in sc.events]
    res = metrics.compute(data, ev_t, steady_start_s=mp.steady_start_s,
                          exclude_after_event_s=mp.exclude_after_event_s,
                          settle_band=mp.settle_band)
    ss = res["steady_state"]
    t = np.asarray(data["t_s"])
    e = _err(data)
    mask = metrics.steady_mask(t, ev_t, mp.steady_start_s, mp.exclude_after_event_s)
    ax_max = np.max(np.stack([np.asarray(ss["max_abs_error_m"][a]) for a in "xyz"]), axis=0)
    ax_rms = np.sqrt(np.sum(np.stack([np.asarray(ss["rms_error_m"][a]) ** 2 for a in "xyz"]),
                            axis=0))
    events = []
    ends = list(ev_t[1:]) + [t[-1] + 1.0]
    for te, tn in zip(ev_t, ends):
        if te > t[-1]:  # after the end of the run
            continue
        win = (t >= te) & (t < min(te + mp.exclude_after_event_s, tn))
        seg = (t >= te) & (t < tn)
        exc = np.max(e[win], axis=0) if win.any() else np.full(e.shape[1:], np.nan)
        tt, ee = t[seg], e[seg]
        bad = ee >= RECOVERY_BAND_M
        bad = np.where(np.isfinite(ee), bad, True)
        any_bad = bad.any(axis=0)
        last = bad.shape[0] - 1 - np.argmax(bad[::-1], axis=0)
        idx = np.where(any_bad, last + 1, 0)
        rec = np.where(idx >= len(tt), np.nan, tt[np.minimum(idx, len(tt) - 1)] - te)
        events.append({"t_s": te, "excursion_m": exc, "recovery_s": rec})
    div = diverged(data)
    out = {
        "max_ss_m": ax_max, "rms_ss_m": ax_rms,
        "max_ss_norm_m": np.max(e[mask], axis=0) if mask.any() else np.full(e.shape[1:], np.nan),
        "att_ss_deg": np.asarray(ss["max_attitude_error_deg"]),
        "events": events,
        "saturation_s": _saturation_s(data, pos_p, att_p),
        "diverged": div,
    }
    out["objective"] = objective(out)
    return out


def objective(m) -> np.ndarray:
    """J = max steady-state axis error + W_EXCURSION x the largest event excursion + W_ATT x the
    max steady-state attitude error (deg); inf if diverged or not finite."""
    exc = np.max(np.stack([np.asarray(ev["excursion_m"]) for ev in m["events"]]), axis=0) \
        if m["events"] else 0.0
    j = np.asarray(m["max_ss_m"]) + W_EXCURSION * exc + W_ATT * np.asarray(m["att_ss_deg"])
    j = np.where(np.asarray(m["diverged"]) | ~np.isfinite(j), np.inf, j)
    return j


# ------------------------------------------------------------------------------------- tuning

def _dims(pairing):
    return [(sec, *d) for sec in sections(pairing) for d in SPACE[sec]]


def _default_point(sc, pairing):
    """The law's own defaults (its Params class, not the scenario's) as a point of the space."""
    pos, att = pairing_of(pairing)
    cls = {controllers.position_law(pos).key: controllers.position_law(pos).params_cls,
           controllers.attitude_law(att).key: controllers.attitude_law(att).params_cls}
    out = []
    for sec, name, comps, lo, hi in _dims(pairing):
        v = getattr(cls[sec](), name)
        v = v[comps[0]] if isinstance(v, tuple) else v
        out.append(min(max(float(v), lo), hi))
    return np.array(out)


def apply_point(sc, pairing, cols):
    """(pos_params, att_params) of ``sc`` with the space's values ``cols`` (D,) or (D, N)."""
    ps, as_ = sections(pairing)
    params = {ps: sc.params_for(ps), as_: sc.params_for(as_)}
    for (sec, name, comps, _lo, _hi), col in zip(_dims(pairing), cols):
        p = params[sec]
        cur = getattr(p, name)
        if isinstance(cur, tuple):
            new = list(cur)
            for i in comps:
                new[i] = col
            val = tuple(new)
        else:
            val = col
        params[sec] = dataclasses.replace(p, **{name: val})
    return params[ps], params[as_]


def point_to_sections(pairing, point) -> dict:
    """A point of the space as scenario sections {section: {field: value}} (YAML-ready)."""
    out = {}
    vals = {}
    for (sec, name, comps, _lo, _hi), v in zip(_dims(pairing), point):
        vals.setdefault((sec, name), {}).update({i: float(v) for i in (comps or (None,))})
    for (sec, name), comp in vals.items():
        out.setdefault(sec, {})[name] = comp[None] if None in comp else \
            [_round(comp[i]) for i in range(3)]
    for sec in out:
        for k, v in out[sec].items():
            if not isinstance(v, list):
                out[sec][k] = _round(v)
    return out


def _round(v):
    return float(f"{v:.4g}")


def fly_batch(sc, pairing, points, duration_s=None, progress=None):
    """Fly the (N, D) points as one batch; returns the metrics dict (arrays of N)."""
    pts = np.asarray(points, dtype=float)
    n = pts.shape[0]
    cols = [pts[:, j].copy() for j in range(pts.shape[1])]
    pp, ap = apply_point(sc, pairing, cols)
    tr = sim.run(sc, position_params=pp, attitude_params=ap, batch=n, duration_s=duration_s,
                 progress=progress)
    return evaluate(sc, tr, pp, ap)


def tune(scenario_name, pairing, budget=256, seed=0, duration_s=None, log=print):
    """The procedure of the module docstring; returns (best point, best J, history)."""
    sc = load(scenario_name, pairing)
    dims = _dims(pairing)
    lo = np.log([d[3] for d in dims])
    hi = np.log([d[4] for d in dims])
    rng = np.random.default_rng(seed)
    pts = np.exp(lo + (hi - lo) * rng.random((budget, len(dims))))
    pts[0] = _default_point(sc, pairing)
    m = fly_batch(sc, pairing, pts, duration_s)
    js = m["objective"]
    best = int(np.argmin(js))
    exc = max(float(ev["excursion_m"][best]) for ev in m["events"]) if m["events"] else 0.0
    bm = {"max_ss_m": float(m["max_ss_m"][best]), "excursion_m": exc,
          "att_ss_deg": float(m["att_ss_deg"][best])}
    log(f"{pairing}: {budget} evaluations, best J {js[best]:.5f} (member {best}), "
        f"defaults J {js[0]:.5f}, {int(np.sum(~np.isfinite(js)))} diverged")
    return pts[best], float(js[best]), {"points": pts, "objective": js, "best_metrics": bm,
                                        "diverged": int(np.sum(~np.isfinite(js)))}
