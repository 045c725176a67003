"""``quad-sitl report BAG``: the results table, the JSON and the figures of a recorded flight.

Reads a bag (ours, or any rosbag2 MCAP bag with the interface topics), builds the outer-loop trace
with quad_sitl.launch.monitor.build_trace -- the same function the launcher uses on what its
listener received -- and computes the results with quad_sitl.metrics. Writes to ``--out``
(default ``BAG/report``):

* ``results.txt`` -- the table beside the paper's (also printed);
* ``results.json`` -- the same keys as ``quad-sitl sim --json`` (``real_time_factor`` is the
  recorded run's, or null for a bag that does not say);
* ``recording.json`` -- what the bag holds: per topic the count, stamp period, gaps and
  duplicates, the recorder's dropped counts, truncation;
* ``overview.png`` (quad_sitl.plots.overview) and one figure per subject: ``path_3d.png``,
  ``position_error.png``, ``attitude.png``, ``mass.png``, ``thrust_torque.png``,
  ``eso_disturbance.png``.

The report takes what the bag has (:func:`build`): odometry (``ground_truth/odom`` or ``odom``)
is the least it needs, for the path and the attitude; a reference (the ``reference`` topic, else
the trajectory of the scenario) adds the position errors; each further topic its figure and
results. ``results.txt`` lists, under "not computed:", every result the bag cannot give and the
topic it lacks (``results.json``: ``not_computed``). A bag without odometry gets recording.json
and that line. In a lockstep recording with every topic the rows are the outer ticks at which all
signals have a message of that stamp (what the launcher computes); a recording on another time
base (a realtime run, another stack) is matched by the latest sample of each signal. The scenario
(metrics windows, rates, event times when the bag has no ``payload/event``) is the one stored in
the bag by ``run --record``; ``--scenario`` overrides it, and without either the metrics
defaults are used. Reading a bag of more than 20 000 messages shows its progress on stderr (a
line every 10 s when stderr is not a terminal).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from quad_common.ros import convert, interface
from quad_sitl import metrics, plots
from quad_sitl.bag import BagError
from quad_sitl.bagtools.source import BagSource
from quad_sitl.launch import monitor as monitor_mod
from quad_sitl.scenario import MetricsParams

#: Topics the trace needs (relative names).
REQUIRED = (interface.ODOM, interface.REFERENCE, interface.ATTITUDE_SETPOINT,
            interface.THRUST_SETPOINT, interface.WRENCH_CMD, interface.PAYLOAD_INERTIA,
            interface.INERTIA_ESTIMATE)
FIGURES = ("overview.png", "path_3d.png", "position_error.png", "attitude.png", "mass.png",
           "thrust_torque.png", "eso_disturbance.png")


def _period_from(stamps, default):
    uniq = np.unique(stamps)
    if uniq.size < 2:
        return default
    vals, cnt = np.unique(np.diff(uniq), return_counts=True)
    return int(vals[np.argmax(cnt)])


#: The signals of the trace: name -> (topics, most preferred first; columns).
SIGNALS = {
    "pose": ((interface.GROUND_TRUTH, interface.ODOM),
             ("x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad")),
    "ref": ((interface.REFERENCE,), ("x_ref_m", "y_ref_m", "z_ref_m")),
    "att": ((interface.ATTITUDE_SETPOINT,), ("roll_ref_rad", "pitch_ref_rad", "yaw_ref_rad")),
    "mass": ((interface.PAYLOAD_INERTIA, interface.PAYLOAD_MASS), ("mass_kg",)),
    "mass_est": ((interface.INERTIA_ESTIMATE, interface.MASS_ESTIMATE), ("mass_est_kg",)),
    "thrust": ((interface.THRUST_SETPOINT,), ("thrust_n",)),
    "torque": ((interface.WRENCH_CMD, interface.WRENCH_APPLIED),
               ("tau_x_nm", "tau_y_nm", "tau_z_nm")),
    "s": ((interface.SLIDING_SURFACE,), ("s_x", "s_y", "s_z")),
    "dh": ((interface.FORCE_DISTURBANCE_ESTIMATE,),
           ("delta_hat_x_n", "delta_hat_y_n", "delta_hat_z_n")),
    "eso": ((interface.ESO_DISTURBANCE,), ("eso_d_roll", "eso_d_pitch", "eso_d_yaw")),
}
#: A row of the full trace needs these signals at its tick (what monitor.build_trace needs).
ROW_SIGNALS = ("pose", "ref", "att", "mass", "mass_est", "thrust", "torque")
#: The longest a held sample stands for a tick of a bag whose stamps are not on one grid.
HOLD_NS = 500_000_000


#: each signal's reader of serialized messages, the launcher's (monitor.build_trace)
_READERS = monitor_mod.READERS


#: Topics without a header (std_msgs/Float64): their log time stands for the stamp and they
#: are matched by their latest sample, also in a lockstep bag (docs/bags.md, "Log time").
UNSTAMPED = {interface.PAYLOAD_MASS, interface.MASS_ESTIMATE}


def _read_float64(log_ns, data):
    return log_ns, (convert.read_float64(data),)


def _signal_table(src: BagSource, name: str):
    """``(topic, {stamp_ns: values}, stamped)`` of a signal from its first topic with messages
    (the first message of each stamp counts), or ``(None, {}, True)``."""
    topics, _ = SIGNALS[name]
    for rel in topics:
        full = src.topic(rel)
        raw = src.raw(full)
        if not raw:
            continue
        stamped = rel not in UNSTAMPED
        read = _READERS[name] if stamped else None
        out = {}
        for log_ns, data in raw:
            if not stamped:
                t_ns, values = _read_float64(log_ns, data)
                out.setdefault(t_ns, values)
                continue
            try:
                got = read(data)
            except Exception as exc:  # noqa: BLE001 - bad CDR: one line
                raise BagError(f"bag {src.path}: a {full} message does not deserialize as "
                               f"{src.types.get(full)} ({type(exc).__name__}: {exc})") from None
            if got is None:
                continue
            t_ns, values = got
            if t_ns not in out:
                out[t_ns] = values
        return full, out, stamped
    return None, {}, True


def _scenario_reference(sc, t_s):
    ref = np.empty((len(t_s), 3))
    for i, t in enumerate(t_s):
        ref[i] = sc.trajectory.sample(float(t)).pos_m
    return ref


def build(src: BagSource, sc=None):
    """``(data, event_times, info)`` of a bag: trace columns (NaN where a signal is missing),
    payload event times, and what was used (outer period, rows, missing ticks, the topic of
    each signal, ``have``: the signals present, ``notes``).

    With every signal of :data:`ROW_SIGNALS` in a lockstep (sim-time) bag, the rows are the
    outer ticks at which all of them have a message with that stamp -- the rows
    monitor.build_trace gives the launcher. Otherwise the rows follow the odometry: its outer
    ticks in a lockstep bag, else its stamps thinned to the outer period, each other signal taken
    at the same stamp (lockstep) or as its latest sample at most 0.5 s old. Without a
    ``reference`` topic the scenario's trajectory (recorded, or ``--scenario``) is the reference.

    Raises:
        BagError: no odometry at all, a contract topic of another type, bad CDR.
    """
    src.interface_topics()  # wrong or unknown types: BagError
    notes = []
    tables, used, stamped = {}, {}, {}
    for name in SIGNALS:
        used[name], tables[name], stamped[name] = _signal_table(src, name)
    pose = tables["pose"]
    if not pose:
        raise BagError(f"bag {src.path}: no odometry messages ({src.topic(interface.ODOM)} or "
                       f"{src.topic(interface.GROUND_TRUTH)}): the report needs at least those")
    have = {n for n, t in tables.items() if t}
    if sc is not None:
        outer_ns = sc.rates.outer_ns
    elif tables["ref"]:
        outer_ns = _period_from(np.fromiter(tables["ref"], dtype=np.int64), 10_000_000)
    else:
        outer_ns = 10_000_000
    stamps = np.fromiter(pose, dtype=np.int64)
    first, last = int(stamps.min()), int(stamps.max())
    odom_st = src.stamps(src.topic(interface.ODOM))  # the vehicle's odometry ends the run
    if odom_st.size:
        last = int(odom_st.max())
    on_grid = np.unique(stamps[stamps % outer_ns == 0]).size
    lockstep = first < outer_ns and (src.custom.get("quad_sitl.mode") == "lockstep"
                                     or on_grid > 0.5 * (last // outer_ns + 1))
    end_ns = last + 1
    full = lockstep and all(n in have for n in ROW_SIGNALS)
    dur = src.float_custom("quad_sitl.duration_s")
    if dur is not None and lockstep:
        end_ns = min(end_ns, int(round(dur * 1e9)))
    nan = float("nan")
    ticks = []
    missing = 0
    if lockstep:
        need = [n for n in ROW_SIGNALS if stamped[n]] if full else ("pose",)
        need_tables = [tables[n] for n in need]
        for t in range(0, end_ns, outer_ns):
            if not all(t in tab for tab in need_tables):
                missing += 1
                continue
            ticks.append(t)
        t0 = 0
        grid = np.asarray(ticks, dtype=np.int64)

        def column_values(name):
            if not stamped[name]:
                return held(name)
            tab = tables[name]
            width = len(SIGNALS[name][1])
            filler = (nan,) * width
            return np.asarray([tab.get(t, filler) for t in ticks], dtype=float).reshape(-1, width)
    else:
        notes.append("odometry stamps do not start at sim time 0 on a tick grid (not a "
                     "lockstep recording): signals are matched by their latest sample "
                     "(at most 0.5 s old) and t = 0 is the first odometry stamp")
        keep, nxt = [], None
        for t in np.sort(np.unique(stamps)):
            if nxt is None or t >= nxt:
                keep.append(int(t))
                nxt = int(t) + outer_ns
        grid = np.asarray(keep, dtype=np.int64)
        t0 = int(grid[0])

        def column_values(name):
            if name == "pose":
                return np.asarray([tables[name][t] for t in grid],
                                  dtype=float).reshape(-1, len(SIGNALS[name][1]))
            return held(name)

    def held(name):
        """The latest sample at or before each tick, at most HOLD_NS old (else NaN)."""
        tab = tables[name]
        width = len(SIGNALS[name][1])
        if not tab:
            return np.full((grid.size, width), nan)
        st = np.fromiter(tab, dtype=np.int64)
        order = np.argsort(st, kind="stable")
        st = st[order]
        vals = np.asarray(list(tab.values()), dtype=float).reshape(-1, width)[order]
        idx = np.searchsorted(st, grid, side="right") - 1
        ok = (idx >= 0) & (grid - st[np.maximum(idx, 0)] <= HOLD_NS)
        out = np.full((grid.size, width), nan)
        out[ok] = vals[idx[ok]]
        return out

    data = {"t_s": (grid - t0) * 1e-9}
    for name, (_, names) in SIGNALS.items():
        arr = column_values(name)
        for i, c in enumerate(names):
            data[c] = arr[:, i] if arr.size else np.zeros(0)
    for c in ("vx_m_s", "vy_m_s", "vz_m_s"):
        data[c] = np.full(grid.size, nan)
    if not len(data["t_s"]):
        raise BagError(f"bag {src.path}: no outer tick has all of "
                       f"{', '.join(src.topic(n) for n in REQUIRED)} with the same stamp "
                       "(the report needs a lockstep recording)")
    ref_from = used["ref"]
    if "ref" not in have and sc is not None:
        ref = _scenario_reference(sc, data["t_s"])
        for i, c in enumerate(SIGNALS["ref"][1]):
            data[c] = ref[:, i]
        have.add("ref")
        ref_from = f"scenario {sc.name} (trajectory)"
        notes.append(f"reference: the trajectory of scenario {sc.name} (the bag has no "
                     f"{src.topic(interface.REFERENCE)})")
    fallback = [e.t_s for e in sc.events] if sc is not None else []
    t_end = float(data["t_s"][-1])
    events = [t for t in monitor_mod.event_times(src, src.namespace, fallback) if t <= t_end]
    info = {"outer_period_ns": outer_ns, "end_ns": end_ns, "rows": int(len(data["t_s"])),
            "missing_ticks": int(missing), "lockstep": bool(lockstep), "full": bool(full),
            "signals": {n: used[n] for n in SIGNALS}, "reference_from": ref_from,
            "have": sorted(have), "notes": notes,
            "events_known": bool(sc is not None
                                 or src.topic(interface.PAYLOAD_EVENT) in src.types)}
    return data, events, info


#: What each result needs (signals) and the topics to name when it cannot be computed.
_NEEDS = {
    "position errors (steady_state.max_abs_error_m, rms_error_m)": ("pose", "ref"),
    "attitude errors (steady_state.max_attitude_error_deg)": ("pose", "att"),
    "mass events: transient position error": ("pose", "ref"),
    "mass events: masses, settling, mass error": ("mass", "mass_est"),
    "peaks.thrust_n": ("thrust",),
    "peaks.tau_*_nm": ("torque",),
}


def _why(info, src, needs):
    lacking = [n for n in needs if n not in info["have"]]
    names = []
    for n in lacking:
        names.append(" or ".join(src.topic(t) for t in SIGNALS[n][0])
                     + (" (or --scenario NAME for the trajectory)" if n == "ref" else ""))
    return "the bag has no " + "; no ".join(names)


def blank_missing(res: dict, info: dict, src: BagSource) -> dict:
    """Set the results that ``info['have']`` cannot support to None; return
    ``{result: reason}`` (empty for a bag with every signal)."""
    have = set(info["have"])
    reasons = {}
    for label, needs in _NEEDS.items():
        if all(n in have for n in needs):
            continue
        reasons[label] = _why(info, src, needs)
    ss = res["steady_state"]
    if not {"pose", "ref"} <= have:
        ss["max_abs_error_m"] = {a: None for a in metrics.AXES}
        ss["rms_error_m"] = {a: None for a in metrics.AXES}
    if "att" not in have:
        ss["max_attitude_error_deg"] = None
        ss["max_attitude_error_deg_axis"] = {a: None for a in metrics.ATT_AXES}
    for ev in res["mass_events"]:
        if "ref" not in have:
            ev["transient_max_abs_error_m"] = {a: None for a in metrics.AXES}
        if "mass" not in have:
            ev["mass_before_kg"] = ev["mass_after_kg"] = None
        if not {"mass", "mass_est"} <= have:
            ev["settle_s"] = ev["max_mass_error_after_kg"] = None
    if "thrust" not in have:
        res["peaks"]["thrust_n"] = None
    if "torque" not in have:
        for a in metrics.AXES:
            res["peaks"][f"tau_{a}_nm"] = None
    if not res["mass_events"]:  # none in the flight: nothing to say about them
        reasons.pop("mass events: masses, settling, mass error", None)
        reasons.pop("mass events: transient position error", None)
        if not info.get("events_known", True):
            reasons["mass events"] = ("the payload event times are unknown: the bag has no "
                                      f"{src.topic(interface.PAYLOAD_EVENT)} and no scenario "
                                      "(give --scenario NAME)")
    return reasons


def _nan_copy(x):
    if isinstance(x, dict):
        return {k: _nan_copy(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_nan_copy(v) for v in x]
    return float("nan") if x is None else x


def format_results(res: dict, reasons: dict, notes=()) -> str:
    """The results table; results that could not be computed read ``nan`` and are listed
    below it with the reason."""
    table = metrics.format_table(_nan_copy({k: v for k, v in res.items()
                                            if v is not None and k != "not_computed"}), "bag")
    lines = [table]
    if reasons:
        lines += ["", "not computed:"] + [f"  {k}: {v}" for k, v in reasons.items()]
    if notes:
        lines += [""] + [f"note: {n}" for n in notes]
    return "\n".join(lines)


def compute_results(data, events, sc=None, real_time_factor=None):
    with np.errstate(invalid="ignore"):  # NaN columns of the signals a bag lacks
        res = metrics.compute_for(data, events,
                                  sc.metrics if sc is not None else MetricsParams(),
                                  real_time_factor=real_time_factor)
    if real_time_factor is None:
        res["real_time_factor"] = None
    return res


def recording_summary(src: BagSource, info: dict | None = None) -> dict:
    """What the bag holds (for recording.json and the printed lines)."""
    try:
        dropped = json.loads(src.custom.get("quad_sitl.dropped", "{}"))
    except ValueError:
        dropped = {}
    rows = src.completeness()
    out = {
        "bag": str(src.path),
        "truncated": bool(src.truncated),
        "problems": list(src.problems),
        "message_count": int(sum(src.counts.values())),
        "topics": {n: {"type": src.types[n], "count": int(src.counts[n])}
                   for n in sorted(src.types)},
        "dropped_by_recorder": dropped,
        "recorded_run": {k.split(".", 1)[1]: v for k, v in src.custom.items()
                         if k.startswith("quad_sitl.") and k != "quad_sitl.scenario_config"},
    }
    for name, _count, uniq, period, gaps, dups in rows:
        out["topics"][name].update({"unique_stamps": uniq, "stamp_period_s": period * 1e-9,
                                    "gaps": gaps, "duplicates": dups})
    if info:
        out["trace"] = info
    return out


def _lines(summary: dict) -> list[str]:
    lines = []
    if summary["truncated"]:
        lines.append(f"warning: bag {summary['bag']} is truncated "
                     f"({'; '.join(summary['problems'])}): reporting the "
                     f"{summary['message_count']} complete messages")
    if summary["dropped_by_recorder"]:
        lines.append("warning: the recorder dropped messages: " + ", ".join(
            f"{t}={n}" for t, n in sorted(summary["dropped_by_recorder"].items())))
    try:
        short = json.loads(summary["recorded_run"].get("missing_final_tick_s", "{}"))
    except ValueError:
        short = {}
    if short:
        lines.append("warning: the recording ends before the run's final tick on: " + ", ".join(
            f"{t} (by {s:.3f} s)" for t, s in sorted(short.items())))
    gaps = {n: t["gaps"] for n, t in summary["topics"].items() if t.get("gaps")}
    if gaps:
        lines.append("warning: stamps missing (lost before the bag): " + ", ".join(
            f"{n}={g}" for n, g in sorted(gaps.items())))
    return lines


# -- figures -------------------------------------------------------------------------------------
def _events(ax, events):
    plots.mark_events(ax, events, color="0.45")


def _finish(fig, path, plt):
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def figures(data, events, out: Path, title: str, have=None) -> list[Path]:
    """The overview and one PNG per subject into ``out``; returns the paths.

    ``have``: the signals of :data:`SIGNALS` present (None: all). The path and attitude are
    drawn from the odometry alone; each further signal adds its figure (position error with a
    reference, mass with either mass topic, thrust/torques with either, the ESO estimates);
    the overview needs all of :data:`ROW_SIGNALS`.
    """
    have = set(SIGNALS) if have is None else set(have)
    full = all(n in have for n in ROW_SIGNALS)
    names = (["overview"] if full else []) + ["path_3d"]
    names += ["position_error"] if "ref" in have else []
    names += ["attitude"]
    names += ["mass"] if ("mass" in have or "mass_est" in have) else []
    names += ["thrust_torque"] if ("thrust" in have or "torque" in have) else []
    names += ["eso_disturbance"] if (full or "eso" in have) else []
    return [Path(_draw_one(n, data, events, Path(out), title, have)) for n in names]


def _draw_one(name: str, data, events, out: Path, title: str, have) -> str:
    plt = plots.pyplot()
    t = np.asarray(data["t_s"])
    ev_txt = ("dashed: payload events at " + ", ".join(f"{te:g} s" for te in events)
              if events else "no payload event")
    if name == "overview":
        return str(plots.overview(data, events, out / "overview.png", title=title))
    if name == "path_3d":
        return str(_path_3d(data, events, out, title, plt, t, have))
    if name == "position_error":
        return str(_position_error(data, events, out, title, plt, t, ev_txt))
    if name == "attitude":
        return str(_attitude(data, events, out, title, plt, t, "att" in have))
    if name == "mass":
        return str(_mass(data, events, out, title, plt, t, have))
    if name == "thrust_torque":
        return str(_thrust_torque(data, events, out, title, plt, t, have))
    return str(_eso(data, events, out, title, plt, t))


def _path_3d(data, events, out, title, plt, t, have):
    fig = plt.figure(figsize=(7.5, 6.5), constrained_layout=True)
    ax = fig.add_subplot(projection="3d")
    ax.plot(data["x_m"], data["y_m"], data["z_m"], "C0", lw=2.2, alpha=0.8, label="flown")
    if "ref" in have:
        ax.plot(data["x_ref_m"], data["y_ref_m"], data["z_ref_m"], "k--", lw=0.9,
                label="reference (drawn on top)")
    ax.scatter([data["x_m"][0]], [data["y_m"][0]], [data["z_m"][0]], color="C2", s=20,
               label="start")
    for te in events:
        i = min(int(np.searchsorted(t, te)), t.size - 1)
        ax.scatter([data["x_m"][i]], [data["y_m"][i]], [data["z_m"][i]], color="C3", s=25)
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    ax.set_zlabel("Z [m]")
    ax.set_title(f"{title}\n3-D path" + (" vs reference" if "ref" in have else "")
                 + " (ENU; red: payload events)")
    ax.legend(loc="upper left")
    return _finish(fig, out / "path_3d.png", plt)


def _position_error(data, events, out, title, plt, t, ev_txt):
    fig, axs = plt.subplots(4, 1, figsize=(9, 10), constrained_layout=True)
    for ax in axs[1:3]:
        ax.sharex(axs[0])  # the zoom below keeps its own time axis
    for i, a in enumerate("xyz"):
        e = np.asarray(data[f"{a}_m"]) - np.asarray(data[f"{a}_ref_m"])
        axs[i].plot(t, e, f"C{i}", lw=0.9)
        _events(axs[i], events)
        axs[i].set_ylabel(f"e_{a} [m]")
        axs[i].grid(alpha=0.3)
    axs[2].set_xlabel("t [s]")
    axs[0].set_title(f"{title}: position error ({ev_txt})")
    mask = t >= 15.0
    for i, a in enumerate("xyz"):
        axs[3].plot(t, np.asarray(data[f"{a}_m"]) - np.asarray(data[f"{a}_ref_m"]), f"C{i}",
                    lw=0.9, label=f"e_{a}")
    if mask.any():
        errs = np.concatenate([np.abs(np.asarray(data[f"{a}_m"]) -
                                      np.asarray(data[f"{a}_ref_m"]))[mask] for a in "xyz"])
        lim = max(float(np.percentile(errs, 95)) * 1.5, 1e-4)
        axs[3].set_ylim(-lim, lim)
        axs[3].set_xlim(15.0, max(float(t[-1]), 15.1))
    _events(axs[3], events)
    axs[3].set_ylabel("zoom, t >= 15 s [m]" if mask.any() else "e [m]")
    axs[3].set_xlabel("t [s]")
    axs[3].legend(ncol=3, loc="upper right")
    axs[3].grid(alpha=0.3)
    return _finish(fig, out / "position_error.png", plt)


def _attitude(data, events, out, title, plt, t, setpoint):
    fig, axs = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True, constrained_layout=True)
    for i, a in enumerate(("roll", "pitch", "yaw")):
        axs[i].plot(t, np.degrees(data[f"{a}_rad"]), f"C{i}", lw=1.0, label=f"{a}")
        if setpoint:
            axs[i].plot(t, np.degrees(data[f"{a}_ref_rad"]), "k--", lw=0.8,
                        label=f"{a} setpoint")
        _events(axs[i], events)
        axs[i].set_ylabel(f"{a} [deg]")
        axs[i].legend(loc="best", ncol=2)
        axs[i].grid(alpha=0.3)
    axs[0].set_title(f"{title}: attitude tracking (ADRC)" if setpoint
                     else f"{title}: attitude (no setpoint in the bag)")
    axs[2].set_xlabel("t [s]")
    return _finish(fig, out / "attitude.png", plt)


def _mass(data, events, out, title, plt, t, have):
    fig, ax = plt.subplots(figsize=(9, 4), constrained_layout=True)
    if "mass" in have:
        ax.plot(t, data["mass_kg"], "k", lw=1.4, label="true mass m")
    if "mass_est" in have:
        ax.plot(t, data["mass_est_kg"], "C3", lw=1.1, label="estimate m_hat (ASMC)")
    _events(ax, events)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("mass [kg]")
    ax.set_title(f"{title}: true vs estimated mass")
    ax.legend()
    ax.grid(alpha=0.3)
    return _finish(fig, out / "mass.png", plt)


def _thrust_torque(data, events, out, title, plt, t, have):
    fig, axs = plt.subplots(2, 1, figsize=(9, 6), sharex=True, constrained_layout=True)
    axs[0].plot(t, data["thrust_n"], "C0", lw=1.0)
    axs[0].set_ylabel("thrust T_d [N]")
    axs[0].set_title(f"{title}: collective thrust and body torques")
    for i, a in enumerate("xyz"):
        axs[1].plot(t, data[f"tau_{a}_nm"], f"C{i}", lw=0.8, label=f"tau_{a}")
    axs[1].set_ylabel("torque [N m]")
    axs[1].set_xlabel("t [s]")
    axs[1].legend(ncol=3, loc="upper right")
    for ax in axs:
        _events(ax, events)
        ax.grid(alpha=0.3)
    return _finish(fig, out / "thrust_torque.png", plt)


def _eso(data, events, out, title, plt, t):
    fig, axs = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True, constrained_layout=True)
    have = "eso_d_roll" in data and np.isfinite(np.asarray(data["eso_d_roll"])).any()
    for i, a in enumerate(("roll", "pitch", "yaw")):
        if have:
            axs[i].plot(t, data[f"eso_d_{a}"], f"C{i}", lw=0.9)
        _events(axs[i], events)
        axs[i].set_ylabel(f"z3 {a} [rad/s^2]")
        axs[i].grid(alpha=0.3)
    axs[0].set_title(f"{title}: ESO total-disturbance estimates"
                     + ("" if have else " (not in the bag)"))
    axs[2].set_xlabel("t [s]")
    return _finish(fig, out / "eso_disturbance.png", plt)


def _json_safe(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_json_safe(v) for v in x]
    return x


def _read_progress(err, label="report: reading"):
    """progress(n, total) on ``err``: a bar redrawn at most 4 times a second on a terminal,
    else a line every 10 s (and the last one)."""
    import time

    tty = getattr(err, "isatty", lambda: False)()
    state = {"last": None, "t0": time.monotonic()}

    def show(n, total):
        now = time.monotonic()
        done = n >= total
        if state["last"] is not None and not done and now - state["last"] < (0.25 if tty
                                                                               else 10.0):
            return
        if state["last"] is None and now - state["t0"] < 1.0:
            return  # nothing in the first second (a short bag: no progress at all)
        state["last"] = now
        frac = n / total if total else 1.0
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        text = f"{label} [{bar}] {n}/{total} messages, {now - state['t0']:.1f} s"
        err.write(f"\r{text}" if tty else text)
        err.write("\n" if done or not tty else "")
        err.flush()

    return show


def run_report(bag, out=None, *, scenario=None, namespace=None, quiet_table=False,
               stream=None, err=None, make_figures=True, progress=None) -> dict:
    """The report of one bag (see the module docstring); returns the results dict.

    ``progress``: None shows the reading progress of a bag of more than 20 000 messages on
    ``err``; False shows none; or a callable ``progress(n, total)``.
    """
    stream = stream or sys.stdout
    err = err or sys.stderr
    src = BagSource(bag, namespace=namespace)
    if progress is None and sum(src.counts.values()) > 20_000:
        progress = _read_progress(err)
    src.progress = progress or None
    sc = src.scenario(scenario)
    summary = recording_summary(src)
    for line in _lines(summary):
        print(f"quad-sitl report: {line}", file=err)
    name = sc.name if sc is not None else src.custom.get("quad_sitl.scenario", src.path.name)
    out = Path(out) if out else src.path / "report"
    title = f"{name}: bag {src.path.name}"
    try:
        data, events, info = build(src, sc)
    except BagError as exc:
        if "no odometry messages" not in str(exc):
            raise
        return _report_nothing(src, summary, out, title, str(exc), stream, quiet_table)
    summary["trace"] = info
    res = compute_results(data, events, sc, src.float_custom("quad_sitl.real_time_factor"))
    reasons = blank_missing(res, info, src)
    if reasons:
        res["not_computed"] = reasons
    out.mkdir(parents=True, exist_ok=True)
    table = format_results(res, reasons, info["notes"])
    (out / "results.txt").write_text(f"{title}\n\n{table}\n")
    with open(out / "results.json", "w") as f:
        json.dump({"scenario": name, **res}, f, indent=2, allow_nan=True)
    with open(out / "recording.json", "w") as f:
        json.dump(_json_safe(summary), f, indent=2)
    paths = figures(data, events, out, name, have=set(info["have"])) if make_figures else []
    if not quiet_table:
        print(title, file=stream)
        print(table, file=stream)
    print(f"report: {info['rows']} outer ticks ({info['missing_ticks']} incomplete) from "
          f"{src.path} -> {out}/ (results.txt, results.json, recording.json, "
          f"{len(paths)} figures)", file=stream)
    return res


def _report_nothing(src, summary, out, title, why, stream, quiet_table):
    """A bag without odometry: recording.json and a results.txt that says why there is
    nothing else."""
    out.mkdir(parents=True, exist_ok=True)
    text = f"nothing computed: {why}"
    (out / "results.txt").write_text(f"{title}\n\n{text}\n")
    res = {"not_computed": {"all results": why}}
    with open(out / "results.json", "w") as f:
        json.dump(res, f, indent=2)
    with open(out / "recording.json", "w") as f:
        json.dump(_json_safe(summary), f, indent=2)
    if not quiet_table:
        print(title, file=stream)
        print(text, file=stream)
    print(f"report: {summary['message_count']} messages on {len(summary['topics'])} topics, "
          f"no odometry -> {out}/ (results.txt, results.json, recording.json, 0 figures)",
          file=stream)
    return res
