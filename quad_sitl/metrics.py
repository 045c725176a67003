"""Tracking metrics, the same for every tool (``sim``, ``run``, ``report``).

Steady-state windows: t >= ``steady_start_s`` minus the ``exclude_after_event_s`` seconds after
each payload event (the paper's "excluding the transient moments of mass change"). On them:
per-axis max and RMS position error (m), max attitude error (deg, |eta - eta_d| per axis, yaw
wrapped). Per event: the largest position error in the excluded window (the transient), and the
mass-estimate settling time — the time after the event from which |m_hat - m| stays within
``settle_band`` * m until the next event (or the end).

Inputs are plain arrays at one sample rate: ``t`` (T,), and (T,) or (T, N) signals.
"""

from __future__ import annotations

import math

import numpy as np

AXES = ("x", "y", "z")
ATT_AXES = ("roll", "pitch", "yaw")


def steady_mask(t, event_times, steady_start_s=15.0, exclude_after_event_s=5.0):
    m = t >= steady_start_s
    for te in event_times:
        m &= ~((t >= te) & (t < te + exclude_after_event_s))
    return m


def _wrap(a):
    return np.arctan2(np.sin(a), np.cos(a))


def _max(x, mask):
    return np.max(np.abs(x[mask]), axis=0) if mask.any() else np.full(x.shape[1:], np.nan)


def _rms(x, mask):
    return np.sqrt(np.mean(x[mask] ** 2, axis=0)) if mask.any() else np.full(x.shape[1:], np.nan)


def _f(v):
    v = np.asarray(v)
    return float(v) if v.ndim == 0 else v.tolist()


def compute(data: dict, event_times, *, steady_start_s=15.0, exclude_after_event_s=5.0,
            settle_band=0.05, real_time_factor=None) -> dict:
    """The results as a JSON-ready dict (floats, or lists for a batch).

    ``data`` has the trace columns of :mod:`quad_sitl.sim` (t_s, x_m, x_ref_m, ..., roll_rad,
    roll_ref_rad, ..., mass_kg, mass_est_kg, thrust_n, tau_*_nm).
    """
    t = np.asarray(data["t_s"])
    mask = steady_mask(t, event_times, steady_start_s, exclude_after_event_s)
    pos_err = {a: np.asarray(data[f"{a}_m"]) - np.asarray(data[f"{a}_ref_m"]) for a in AXES}
    att_err = {a: _wrap(np.asarray(data[f"{a}_rad"]) - np.asarray(data[f"{a}_ref_rad"]))
               for a in ATT_AXES}
    att_max = {a: np.degrees(_max(att_err[a], mask)) for a in ATT_AXES}
    out = {
        "steady_state": {
            "window": {"start_s": steady_start_s, "exclude_after_event_s": exclude_after_event_s,
                       "samples": int(mask.sum())},
            "max_abs_error_m": {a: _f(_max(pos_err[a], mask)) for a in AXES},
            "rms_error_m": {a: _f(_rms(pos_err[a], mask)) for a in AXES},
            "max_attitude_error_deg": _f(np.max(np.stack([att_max[a] for a in ATT_AXES]), axis=0)),
            "max_attitude_error_deg_axis": {a: _f(att_max[a]) for a in ATT_AXES},
        },
        "mass_events": [],
        "peaks": {
            "thrust_n": _f(np.max(np.asarray(data["thrust_n"]), axis=0)),
            **{f"tau_{a}_nm": _f(np.max(np.abs(np.asarray(data[f"tau_{a}_nm"])), axis=0))
               for a in AXES},
        },
    }
    m = np.asarray(data["mass_kg"])
    mh = np.asarray(data["mass_est_kg"])
    ends = list(event_times[1:]) + [math.inf]
    for te, t_next in zip(event_times, ends):
        win = (t >= te) & (t < te + exclude_after_event_s)
        seg = (t >= te) & (t < t_next)
        transient = {a: _f(_max(pos_err[a], win)) for a in AXES}
        ok = np.abs(mh - m) <= settle_band * np.abs(m)
        settle = _settle_time(t[seg], ok[seg], te)
        i_after = np.searchsorted(t, te)
        out["mass_events"].append({
            "t_s": float(te),
            "mass_before_kg": _f(m[max(i_after - 1, 0)]),
            "mass_after_kg": _f(m[min(i_after, len(m) - 1)]),
            "settle_s": _f(settle),
            "transient_max_abs_error_m": transient,
            "max_mass_error_after_kg": _f(_max(mh - m, seg)),
        })
    if real_time_factor is not None:
        out["real_time_factor"] = float(real_time_factor)
    return out


def compute_for(data: dict, event_times, windows, real_time_factor=None) -> dict:
    """:func:`compute` with the windows of a scenario's ``metrics`` section (a
    :class:`quad_sitl.scenario.MetricsParams`: steady_start_s, exclude_after_event_s,
    settle_band)."""
    return compute(data, event_times, steady_start_s=windows.steady_start_s,
                   exclude_after_event_s=windows.exclude_after_event_s,
                   settle_band=windows.settle_band, real_time_factor=real_time_factor)


def _settle_time(t, ok, t0):
    """Time after t0 from which ``ok`` holds to the end of the segment (NaN if never)."""
    if t.size == 0:
        return np.nan
    ok = np.asarray(ok)
    # index of the last False along axis 0; settled from the sample after it
    bad = ~ok
    any_bad = bad.any(axis=0)
    last_bad = bad.shape[0] - 1 - np.argmax(bad[::-1], axis=0)
    idx = np.where(any_bad, last_bad + 1, 0)
    never = idx >= t.shape[0]
    settle = t[np.minimum(idx, t.shape[0] - 1)] - t0
    return np.where(never, np.nan, settle)


PAPER_TABLE = {"x": 0.08, "y": 0.08, "z": 0.05, "attitude_deg": 0.5}


def format_table(results: dict, title: str = "results") -> str:
    """The results table beside the paper's (max steady-state error)."""
    ss = results["steady_state"]
    mx, rms = ss["max_abs_error_m"], ss["rms_error_m"]
    lines = [
        f"{'':28s}{'X error':>12s}{'Y error':>12s}{'Z error':>12s}{'Attitude':>12s}",
        f"{'paper (max steady-state)':28s}{'< 0.08 m':>12s}{'< 0.08 m':>12s}"
        f"{'< 0.05 m':>12s}{'< 0.5 deg':>12s}",
        f"{title + ' max':28s}" + "".join(f"{mx[a]:>10.5f} m" for a in AXES)
        + f"{ss['max_attitude_error_deg']:>8.3f} deg",
        f"{title + ' rms':28s}" + "".join(f"{rms[a]:>10.5f} m" for a in AXES),
    ]
    if results["mass_events"]:
        lines.append("")
        lines.append(f"{'mass event':28s}{'m before':>10s}{'m after':>10s}{'settle':>10s}"
                     f"{'|e|max X':>10s}{'Y':>8s}{'Z':>8s}   (first 5 s)")
        for ev in results["mass_events"]:
            tr = ev["transient_max_abs_error_m"]
            st = ev["settle_s"]
            st_txt = "never" if st is None or (isinstance(st, float) and math.isnan(st)) \
                else f"{st:.2f} s"
            lines.append(f"{'t = %.1f s' % ev['t_s']:28s}{ev['mass_before_kg']:>8.3f}kg"
                         f"{ev['mass_after_kg']:>8.3f}kg{st_txt:>10s}{tr['x']:>10.4f}"
                         f"{tr['y']:>8.4f}{tr['z']:>8.4f}")
    if "real_time_factor" in results:
        lines.append(f"\nreal-time factor: {results['real_time_factor']:.1f}x")
    return "\n".join(lines)


def _moving_average(x, n):
    """Centred moving average over n samples along axis 0 (edges: the shorter window)."""
    x = np.asarray(x, dtype=float)
    c = np.cumsum(np.concatenate([np.zeros((1,) + x.shape[1:]), x]), axis=0)
    i = np.arange(x.shape[0])
    lo = np.clip(i - n // 2, 0, x.shape[0])
    hi = np.clip(i + n // 2 + 1, 0, x.shape[0])
    w = (hi - lo).reshape((-1,) + (1,) * (x.ndim - 1))
    return (c[hi] - c[lo]) / w


def torque_oscillation(t, tau, t0, t1, smooth_s=0.2):
    """RMS (N m) of the torque's high-frequency part on [t0, t1): ``tau`` minus its centred moving
    average over ``smooth_s`` (what is left is content above ~1 / smooth_s Hz: an oscillation,
    not the manoeuvre)."""
    t = np.asarray(t)
    dt = float(np.median(np.diff(t)))
    hf = np.asarray(tau) - _moving_average(tau, max(1, int(round(smooth_s / dt))))
    return _rms(hf, (t >= t0) & (t < t1))


def mass_event_metrics(data: dict, event_times, *, settle_band=0.05, settle_within_s=1.0,
                       window_s=5.0, quiet_s=3.0, smooth_s=0.2, manoeuvre_s=0.5) -> list:
    """Per payload event, what docs/mass_estimation.md tabulates (JSON-ready, floats or lists).

    - ``settle_s``: time after the event from which |m_hat - m| <= settle_band m to the next
      event (NaN: never); ``settled_within``: settle_s <= settle_within_s;
    - ``mass_bias_pct``: mean of (m_hat - m) / m from settle_within_s after the event to the next,
      and ``mass_err_max_pct`` its largest |.| there ("it stays there");
    - ``roll_pitch_excursion_deg``: max over [t0, t0 + window_s) of |angle - angle at t0|, the
      larger of roll and pitch; ``roll_pitch_overshoot_deg``: max over [t0, t0 + quiet_s) of how
      far the angle goes beyond the band between its value before the event and its new
      equilibrium (mean over [t0 + quiet_s - 1, t0 + quiet_s));
    - ``z_transient_m``: max |z - z_ref| over [t0, t0 + window_s);
    - ``torque_hf_nm`` / ``torque_hf_before_nm``: :func:`torque_oscillation` of tau_x and tau_y
      (the larger) over [t0 + manoeuvre_s, t0 + quiet_s) and over the quiet_s before the event;
      an oscillation of the torques is an after/before ratio well above 1 (the first
      manoeuvre_s are left out: moving to the new attitude takes a torque pulse, which is not an
      oscillation); ``torque_hf_first_nm``: the same over [t0, t0 + manoeuvre_s).
    """
    t = np.asarray(data["t_s"])
    m = np.asarray(data["mass_kg"])
    mh = np.asarray(data["mass_est_kg"])
    rel = (mh - m) / m
    ends = list(event_times[1:]) + [math.inf]
    out = []
    for te, t_next in zip(event_times, ends):
        seg = (t >= te) & (t < t_next)
        late = seg & (t >= te + settle_within_s)
        win = (t >= te) & (t < te + window_s)
        i0 = max(int(np.searchsorted(t, te)) - 1, 0)
        ok = np.abs(rel) <= settle_band
        settle = _settle_time(t[seg], ok[seg], te)
        exc = [np.degrees(_max(np.asarray(data[c]) - np.asarray(data[c])[i0], win))
               for c in ("roll_rad", "pitch_rad")]
        # overshoot: beyond the band from the attitude before the event to the new equilibrium
        # (the mean over the last second of [t0, t0 + quiet_s)): the payload's change of the
        # tilt that the disturbances need is physics, a swing past it is not
        over = []
        w_q = (t >= te) & (t < te + quiet_s)
        w_end = (t >= te + quiet_s - 1.0) & (t < te + quiet_s)
        for c in ("roll_rad", "pitch_rad"):
            a = np.asarray(data[c])
            a_new = np.mean(a[w_end], axis=0) if w_end.any() else a[i0]
            lo, hi = np.minimum(a[i0], a_new), np.maximum(a[i0], a_new)
            beyond = np.maximum(np.maximum(a - hi, lo - a), 0.0)
            over.append(np.degrees(_max(beyond, w_q)))
        hf = [torque_oscillation(t, data[c], te + manoeuvre_s, te + quiet_s, smooth_s)
              for c in ("tau_x_nm", "tau_y_nm")]
        hf1 = [torque_oscillation(t, data[c], te, te + manoeuvre_s, smooth_s)
               for c in ("tau_x_nm", "tau_y_nm")]
        hf0 = [torque_oscillation(t, data[c], te - quiet_s, te, smooth_s)
               for c in ("tau_x_nm", "tau_y_nm")]
        z_err = np.asarray(data["z_m"]) - np.asarray(data["z_ref_m"])
        out.append({
            "t_s": float(te),
            "mass_after_kg": _f(m[min(int(np.searchsorted(t, te)), len(m) - 1)]),
            "settle_s": _f(settle),
            "settled_within": _f(np.asarray(settle) <= settle_within_s),
            "mass_bias_pct": _f(100.0 * (np.mean(rel[late], axis=0) if late.any()
                                         else np.full(rel.shape[1:], np.nan))),
            "mass_err_max_pct": _f(100.0 * _max(rel, late)),
            "roll_pitch_excursion_deg": _f(np.maximum(exc[0], exc[1])),
            "roll_pitch_overshoot_deg": _f(np.maximum(over[0], over[1])),
            "z_transient_m": _f(_max(z_err, win)),
            "torque_hf_nm": _f(np.maximum(hf[0], hf[1])),
            "torque_hf_before_nm": _f(np.maximum(hf0[0], hf0[1])),
            "torque_hf_first_nm": _f(np.maximum(hf1[0], hf1[1])),
        })
    return out
