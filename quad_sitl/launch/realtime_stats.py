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

:class:`Accumulator` keeps what these need as the messages arrive (a receive time per message of
the streams, a stamp and a position per odometry and reference message, the last report of each
node): ``quad-sitl run --mode realtime`` keeps that, not the messages (which grew the launcher by
~86 MiB a minute on the paper scenario; docs/performance.md, "Soak"). :func:`compute` feeds the
same accumulator from a listener that kept every message.
"""

from __future__ import annotations

from array import array

import numpy as np

from quad_common.ros import interface
from quad_common.ros.convert import read_odometry, read_reference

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
    return _tracking(*_arrays(odom), *_arrays(ref), settle_s)


def _arrays(items):
    return (np.array([t for t, _ in items], dtype=np.int64),
            np.array([p for _, p in items], dtype=float).reshape(-1, 3))


def _tracking(to, po, tr, pr, settle_s) -> dict:
    """:func:`tracking` of stamp arrays ``to``, ``tr`` (ns) and positions ``po``, ``pr`` (N x 3)."""
    if len(to) < 2 or len(tr) < 2:
        return {}
    i, j = np.argsort(to, kind="stable"), np.argsort(tr, kind="stable")
    to, po, tr, pr = to[i], po[i], tr[j], pr[j]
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


class Accumulator:
    """The realtime table's data, taken from each message as it arrives: ``add`` is a listener
    sink (``sink(topic, type, bytes, recv_ns)``); ``result()`` gives :func:`compute`'s dict."""

    def __init__(self, namespace: str, streams=STREAMS):
        ns = lambda n: interface.resolve(namespace, n)  # noqa: E731
        self.streams = {ns(n): n for n in streams}
        self.arrivals = {ns(n): array("q") for n in streams}  # receive times (ns)
        self._odom, self._ref = ns(interface.ODOM), ns(interface.REFERENCE)
        self._diag = interface.resolve(namespace, interface.DIAGNOSTICS)
        #: (stamps ns, x y z flattened) of the odometry and of the reference
        self.odom = (array("q"), array("d"))
        self.ref = (array("q"), array("d"))
        self.diagnostics = {}

    def add(self, topic, type_str, data, recv_ns):
        got = self.arrivals.get(topic)
        if got is not None:
            got.append(recv_ns)
        try:
            if topic == self._odom:
                t, pos = read_odometry(data)[:2]
                _put(self.odom, t, pos)
            elif topic == self._ref:
                t, ref = read_reference(data)
                _put(self.ref, t, ref.pos_m)
            elif topic == self._diag:
                from diagnostic_msgs.msg import DiagnosticArray
                from rclpy.serialization import deserialize_message

                msg = deserialize_message(bytes(data), DiagnosticArray)
                self.diagnostics.update(last_diagnostics([(recv_ns, msg)]))
        except Exception:  # noqa: BLE001 - a broken buffer (counted by the listener) is no sample
            pass

    def result(self, warmup_s=1.0, settle_s=2.0) -> dict:
        """The table, from a copy of what has arrived so far (``add`` may still be running in
        the listener's thread: each copy is one call, and a sample half added is left out)."""
        def xyz(pair):
            t = np.frombuffer(pair[0].tobytes(), dtype=np.int64)
            p = np.frombuffer(pair[1].tobytes(), dtype=float)
            n = min(len(t), len(p) // 3)
            return t[:n], p[:3 * n].reshape(-1, 3)

        return {"streams": {n: stream_gaps(np.frombuffer(self.arrivals[t].tobytes(),
                                                         dtype=np.int64), warmup_s)
                            for t, n in self.streams.items()},
                "tracking": _tracking(*xyz(self.odom), *xyz(self.ref), settle_s),
                "diagnostics": dict(self.diagnostics)}


def _put(pair, t_ns, pos):
    x, y, z = (float(v) for v in pos)
    pair[0].append(int(t_ns))
    pair[1].extend((x, y, z))


def compute(mon, namespace: str, warmup_s=1.0, settle_s=2.0, streams=STREAMS) -> dict:
    """The realtime results of a listener ``mon`` (quad_sitl.launch.monitor.Monitor) that kept
    every message, over the control ``streams`` (an attitude-level vehicle's graph has no
    ``wrench_cmd``): its messages through an :class:`Accumulator`."""
    acc = Accumulator(namespace, streams)
    for topic, items in list(mon.msgs.items()):
        for t, data in list(items):
            acc.add(topic, None, data, t)
    return acc.result(warmup_s, settle_s)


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
