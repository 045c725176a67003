"""The realtime results: stalls, rates, tracking error and reported loss, from what the launcher's
listener received (``quad-sitl run --mode realtime`` prints them; ``--json`` writes them).

A realtime run has no common stamp grid for the lockstep table (each node stamps with its own
clock), so this is a different, small table:

* per control stream (odom, wrench_cmd, reference, setpoints): messages received and the largest
  and 99th-percentile gap between consecutive **arrivals** at the listener (wall clock) — a stall
  of the stream as this host saw it. Gaps are taken from ``warmup_s`` after the stream's first
  message (discovery and start-up) to its last message.
* tracking: the position error |p(t) − p_ref(t)| at each reference stamp t, the vehicle's
  position interpolated from the odometry stamps (both stamps are wall-clock times on one machine
  here; on two real hosts they need synchronised clocks), from ``settle_s`` after the first
  reference on (the take-off from rest); max and RMS per axis and of the norm.
* diagnostics: each node's last ``/diagnostics`` values (the loss counters of
  quad_common.ros.loss among them).
"""

from __future__ import annotations

import numpy as np

from quad_common.ros import interface
from quad_common.ros.convert import stamp_to_ns

STREAMS = (interface.ODOM, interface.WRENCH_CMD, interface.REFERENCE,
           interface.ATTITUDE_SETPOINT, interface.THRUST_SETPOINT)


def stream_gaps(recv_ns, warmup_s=1.0) -> dict:
    """Count, mean rate and the largest / 99th-percentile arrival gap (ms) of one stream, and
    where the largest is (s after the first message, s before the last)."""
    recv = np.sort(np.asarray(recv_ns, dtype=np.int64)) * 1e-9
    out = {"received": int(len(recv))}
    if len(recv) < 3:
        return out
    w = recv[recv >= recv[0] + warmup_s]
    if len(w) < 3:
        return out
    gaps = np.diff(w)
    i = int(np.argmax(gaps))
    out.update(window_s=float(w[-1] - w[0]), rate_hz=float((len(w) - 1) / (w[-1] - w[0])),
               max_gap_ms=float(gaps[i] * 1e3), max_gap_at_s=float(w[i] - recv[0]),
               max_gap_before_end_s=float(w[-1] - w[i + 1]),
               p99_gap_ms=float(np.percentile(gaps, 99) * 1e3))
    return out


def tracking(odom, ref, settle_s=2.0) -> dict:
    """Position error at the reference stamps. ``odom``: [(stamp_ns, (x, y, z))], ``ref``: the
    same for the reference; stamps outside the odometry's span are left out."""
    if len(odom) < 2 or len(ref) < 2:
        return {}
    o = sorted(odom)
    r = sorted(ref)
    to = np.array([t for t, _ in o], dtype=np.int64)
    po = np.array([p for _, p in o], dtype=float)
    tr = np.array([t for t, _ in r], dtype=np.int64)
    pr = np.array([p for _, p in r], dtype=float)
    keep = (tr >= tr[0] + int(settle_s * 1e9)) & (tr >= to[0]) & (tr <= to[-1])
    if keep.sum() < 2:
        return {}
    tr, pr = tr[keep], pr[keep]
    t0 = to[0]
    pos = np.stack([np.interp((tr - t0) * 1e-9, (to - t0) * 1e-9, po[:, i]) for i in range(3)],
                   axis=1)
    e = pos - pr
    n = np.linalg.norm(e, axis=1)
    return {"samples": int(len(n)), "window_s": float((tr[-1] - tr[0]) * 1e-9),
            "max_error_m": float(n.max()), "rms_error_m": float(np.sqrt(np.mean(n ** 2))),
            "max_abs_error_m": {a: float(v) for a, v in zip("xyz", np.abs(e).max(axis=0))}}


def last_diagnostics(items) -> dict:
    """{status name: {key: value}} of the last DiagnosticArray of each node (values as text
    turned into numbers where they are numbers)."""
    out = {}
    for _, arr in items:
        for st in arr.status:
            vals = {}
            for kv in st.values:
                try:
                    vals[kv.key] = float(kv.value)
                except ValueError:
                    vals[kv.key] = kv.value
            out[st.name] = {"level": int.from_bytes(st.level, "little")
                            if isinstance(st.level, bytes) else int(st.level),
                            "message": st.message, **vals}
    return out


def compute(mon, namespace: str, warmup_s=1.0, settle_s=2.0, streams=STREAMS) -> dict:
    """The realtime results of a listener ``mon`` (quad_sitl.launch.monitor.Monitor) over the
    control ``streams`` (an attitude-level vehicle's graph has no ``wrench_cmd``)."""
    ns = lambda n: interface.resolve(namespace, n)  # noqa: E731
    streams = {n: stream_gaps([t for t, _ in mon.msgs.get(ns(n), [])], warmup_s)
               for n in streams}

    def positions(topic, fn):
        return [(stamp_to_ns(m.header.stamp), fn(m)) for _, m in mon.decoded(ns(topic))]

    odom = positions(interface.ODOM, lambda m: (m.pose.pose.position.x, m.pose.pose.position.y,
                                                m.pose.pose.position.z))
    ref = positions(interface.REFERENCE, lambda m: (
        m.points[0].transforms[0].translation.x, m.points[0].transforms[0].translation.y,
        m.points[0].transforms[0].translation.z))
    return {"streams": streams, "tracking": tracking(odom, ref, settle_s),
            "diagnostics": last_diagnostics(mon.decoded(interface.DIAGNOSTICS))}


def format_table(res: dict, title="realtime") -> str:
    lines = [f"{title}: stream arrivals at this host (gaps after the first "
             "second of each stream)",
             f"  {'stream':<20}{'received':>10}{'rate Hz':>10}{'max gap ms':>12}{'p99 ms':>9}"]
    for n, s in res["streams"].items():
        if "max_gap_ms" in s:
            lines.append(f"  {n:<20}{s['received']:>10}{s['rate_hz']:>10.1f}"
                         f"{s['max_gap_ms']:>12.1f}{s['p99_gap_ms']:>9.1f}")
        else:
            lines.append(f"  {n:<20}{s['received']:>10}{'-':>10}{'-':>12}{'-':>9}")
    tr = res.get("tracking") or {}
    if tr:
        ax = tr["max_abs_error_m"]
        lines.append(f"  tracking over {tr['window_s']:.1f} s: max |e| {tr['max_error_m']:.4f} m, "
                     f"RMS {tr['rms_error_m']:.4f} m (max x {ax['x']:.4f}, y {ax['y']:.4f}, "
                     f"z {ax['z']:.4f} m)")
    for name, d in sorted((res.get("diagnostics") or {}).items()):
        loss = {k: v for k, v in d.items()
                if k.endswith(("_missed", "_loss_rate", "_max_gap_ms")) or k == "skipped_ticks"}
        if loss:
            lines.append(f"  {name}: " + ", ".join(
                f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                for k, v in sorted(loss.items())))
    return "\n".join(lines)
