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

The trace needs the header stamps of odometry, reference, setpoints, wrench and inertia messages
to meet on the outer-loop tick grid, which is what a lockstep run produces. The scenario (metrics
windows, rates, event times when the bag has no ``payload/event``) is the one stored in the bag by
``run --record``; ``--scenario`` overrides it, and without either the metrics defaults are used.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from quad_common.ros import interface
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


def build(src: BagSource, sc=None):
    """``(data, event_times, info)`` of a bag: trace columns, payload event times, and what
    was used (outer period, time span, rows, missing ticks)."""
    src.interface_topics()  # wrong or unknown types: BagError
    src.require(REQUIRED, "the report")
    odom_st = src.stamps(src.topic(interface.ODOM))
    if odom_st.size == 0:
        raise BagError(f"bag {src.path}: no odometry messages to report")
    outer_ns = (sc.rates.outer_ns if sc is not None
                else _period_from(src.stamps(src.topic(interface.REFERENCE)), 10_000_000))
    start_ns = int(odom_st.min()) - int(odom_st.min()) % outer_ns
    end_ns = int(odom_st.max()) + 1
    dur = src.float_custom("quad_sitl.duration_s")
    if dur is not None:
        end_ns = min(end_ns, int(round(dur * 1e9)))
    if start_ns > 0:
        raise BagError(f"bag {src.path}: odometry stamps start at {start_ns * 1e-9:.3f} s, not "
                       "at sim time 0: the report needs a lockstep (sim-time) recording")
    data, missing = monitor_mod.build_trace(src, src.namespace, outer_ns, end_ns)
    if not len(data["t_s"]):
        raise BagError(f"bag {src.path}: no outer tick has all of "
                       f"{', '.join(src.topic(n) for n in REQUIRED)} with the same stamp "
                       "(the report needs a lockstep recording)")
    fallback = [e.t_s for e in sc.events] if sc is not None else []
    t_end = float(data["t_s"][-1])
    events = [t for t in monitor_mod.event_times(src, src.namespace, fallback) if t <= t_end]
    info = {"outer_period_ns": outer_ns, "end_ns": end_ns, "rows": int(len(data["t_s"])),
            "missing_ticks": int(missing)}
    return data, events, info


def compute_results(data, events, sc=None, real_time_factor=None):
    res = metrics.compute_for(data, events, sc.metrics if sc is not None else MetricsParams(),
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


def figures(data, events, out: Path, title: str) -> list[Path]:
    """The overview and one PNG per subject into ``out``; returns the paths."""
    plt = plots.pyplot()
    t = np.asarray(data["t_s"])
    paths = [Path(plots.overview(data, events, out / "overview.png", title=title))]
    ev_txt = ("dashed: payload events at " + ", ".join(f"{te:g} s" for te in events)
              if events else "no payload event")

    fig = plt.figure(figsize=(7.5, 6.5), constrained_layout=True)
    ax = fig.add_subplot(projection="3d")
    ax.plot(data["x_m"], data["y_m"], data["z_m"], "C0", lw=2.2, alpha=0.8, label="flown")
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
    ax.set_title(f"{title}\n3-D path vs reference (ENU; red: payload events)")
    ax.legend(loc="upper left")
    paths.append(_finish(fig, out / "path_3d.png", plt))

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
    paths.append(_finish(fig, out / "position_error.png", plt))

    fig, axs = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True, constrained_layout=True)
    for i, a in enumerate(("roll", "pitch", "yaw")):
        axs[i].plot(t, np.degrees(data[f"{a}_rad"]), f"C{i}", lw=1.0, label=f"{a}")
        axs[i].plot(t, np.degrees(data[f"{a}_ref_rad"]), "k--", lw=0.8, label=f"{a} setpoint")
        _events(axs[i], events)
        axs[i].set_ylabel(f"{a} [deg]")
        axs[i].legend(loc="best", ncol=2)
        axs[i].grid(alpha=0.3)
    axs[0].set_title(f"{title}: attitude tracking (ADRC)")
    axs[2].set_xlabel("t [s]")
    paths.append(_finish(fig, out / "attitude.png", plt))

    fig, ax = plt.subplots(figsize=(9, 4), constrained_layout=True)
    ax.plot(t, data["mass_kg"], "k", lw=1.4, label="true mass m")
    ax.plot(t, data["mass_est_kg"], "C3", lw=1.1, label="estimate m_hat (ASMC)")
    _events(ax, events)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("mass [kg]")
    ax.set_title(f"{title}: true vs estimated mass")
    ax.legend()
    ax.grid(alpha=0.3)
    paths.append(_finish(fig, out / "mass.png", plt))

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
    paths.append(_finish(fig, out / "thrust_torque.png", plt))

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
    paths.append(_finish(fig, out / "eso_disturbance.png", plt))
    return paths


def _json_safe(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_json_safe(v) for v in x]
    return x


def run_report(bag, out=None, *, scenario=None, namespace=None, quiet_table=False,
               stream=None, err=None, make_figures=True) -> dict:
    """The report of one bag (see the module docstring); returns the results dict."""
    stream = stream or sys.stdout
    err = err or sys.stderr
    src = BagSource(bag, namespace=namespace)
    sc = src.scenario(scenario)
    summary = recording_summary(src)
    for line in _lines(summary):
        print(f"quad-sitl report: {line}", file=err)
    data, events, info = build(src, sc)
    summary["trace"] = info
    name = sc.name if sc is not None else src.custom.get("quad_sitl.scenario", src.path.name)
    res = compute_results(data, events, sc, src.float_custom("quad_sitl.real_time_factor"))
    out = Path(out) if out else src.path / "report"
    out.mkdir(parents=True, exist_ok=True)
    title = f"{name}: bag {src.path.name}"
    table = metrics.format_table({k: v for k, v in res.items() if v is not None}, "bag")
    (out / "results.txt").write_text(f"{title}\n\n{table}\n")
    with open(out / "results.json", "w") as f:
        json.dump({"scenario": name, **res}, f, indent=2, allow_nan=True)
    with open(out / "recording.json", "w") as f:
        json.dump(_json_safe(summary), f, indent=2)
    paths = figures(data, events, out, name) if make_figures else []
    if not quiet_table:
        print(title, file=stream)
        print(table, file=stream)
    print(f"report: {info['rows']} outer ticks ({info['missing_ticks']} incomplete) from "
          f"{src.path} -> {out}/ (results.txt, results.json, recording.json, "
          f"{len(paths)} figures)", file=stream)
    return res
