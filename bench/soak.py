"""Soak benchmark (not a test): the four-node graph in realtime mode for 10 minutes on one host,
with the memory and CPU of every process sampled as it flies.

A leak or a creeping CPU cost shows only over minutes, which no timed test affords. Every
``--every`` seconds of wall time this reads ``/proc/<pid>/status`` (VmRSS) and ``/proc/<pid>/stat``
(utime + stime) of each node and of the launcher itself (its listener: this process), and at the
end prints, per process: resident memory at the first sample, at the end and at its largest, the
growth per minute (a least-squares slope over the samples after the first minute: start-up
allocations are not a leak), and the CPU share over the whole flight and over its last minute.
Then the flight's own figures (``quad-sitl run --mode realtime``'s: arrivals and gaps of the
control streams, tracking error). The launcher's listener keeps only what those figures need
(quad_sitl.launch.realtime_stats.Accumulator: tens of bytes per message), so its memory grows
slowly with the flight; the nodes' must not grow at all.

Usage (from the repository root)::

    .venv/bin/python bench/soak.py                       # paper scenario, 600 s, realtime
    .venv/bin/python bench/soak.py --duration 120 --every 5
    .venv/bin/python bench/soak.py --scenario realistic --json out/soak.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time

import numpy as np

TICK = os.sysconf("SC_CLK_TCK")


def sample(pid: int):
    """(rss_kib, cpu_s) of process ``pid`` now, or None if it has ended."""
    try:
        with open(f"/proc/{pid}/status") as f:
            rss = next(int(x.split()[1]) for x in f if x.startswith("VmRSS:"))
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return rss, (int(fields[11]) + int(fields[12])) / TICK
    except (OSError, StopIteration, ValueError, IndexError):
        return None


def summarize(samples: dict, t: list) -> list:
    """Rows per process from ``samples[name] = [(rss_kib, cpu_s) | None, ...]`` at wall times
    ``t`` (s since the first sample)."""
    rows = []
    t = np.asarray(t)
    for name, seq in samples.items():
        ok = [(ti, s) for ti, s in zip(t, seq) if s is not None]
        if len(ok) < 2:
            continue
        ts = np.array([x[0] for x in ok])
        rss = np.array([x[1][0] for x in ok], dtype=float) / 1024.0
        cpu = np.array([x[1][1] for x in ok])
        late = ts >= 60.0
        slope = float(np.polyfit(ts[late], rss[late], 1)[0]) * 60.0 if late.sum() >= 3 else \
            float("nan")
        last = ts >= ts[-1] - 60.0
        i0 = int(np.argmax(last))
        rows.append({"process": name, "rss_first_mib": rss[0], "rss_end_mib": rss[-1],
                     "rss_max_mib": float(rss.max()), "rss_growth_mib_per_min": slope,
                     "cpu_pct": 100.0 * (cpu[-1] - cpu[0]) / max(ts[-1] - ts[0], 1e-9),
                     "cpu_pct_last_min": 100.0 * (cpu[-1] - cpu[i0])
                     / max(ts[-1] - ts[i0], 1e-9)})
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="paper")
    ap.add_argument("--duration", type=float, default=600.0, help="seconds of flight (wall)")
    ap.add_argument("--every", type=float, default=10.0, help="sample period, seconds")
    ap.add_argument("--json", default=None, help="also write the rows and the flight's figures")
    args = ap.parse_args(argv)
    if not (args.duration > 0 and args.every > 0):
        print("soak: --duration and --every must be > 0 s", file=sys.stderr)
        return 2

    from quad_sitl.launch.run import Runner, RunOptions
    from quad_sitl.testing import private_domain_id

    runner = Runner(args.scenario, RunOptions(mode="realtime", duration_s=args.duration,
                                              domain_id=private_domain_id()))
    samples: dict = {}
    times: list = []
    stop = threading.Event()

    def sampler():
        t0 = time.monotonic()
        while not stop.is_set():
            pids = {p.spec.name: p.pid for p in runner.graph.procs}
            pids["launcher (listener)"] = os.getpid()
            times.append(time.monotonic() - t0)
            for name, pid in pids.items():
                samples.setdefault(name, [None] * (len(times) - 1)).append(sample(pid))
            stop.wait(args.every)

    print(f"soak: {args.scenario}, realtime, {args.duration:g} s, a sample every "
          f"{args.every:g} s; load average {os.getloadavg()[0]:.2f}", flush=True)
    with runner:
        th = threading.Thread(target=sampler, daemon=True)
        th.start()
        res = runner._watch()
        stop.set()
        th.join(5)
    rows = summarize(samples, times)
    head = ("process", "RSS first", "RSS end", "RSS max", "growth/min", "CPU %", "CPU % last min")
    print("\n" + " | ".join(head))
    print(" | ".join("---" for _ in head))
    for r in rows:
        print(f"{r['process']} | {r['rss_first_mib']:.1f} MiB | {r['rss_end_mib']:.1f} MiB | "
              f"{r['rss_max_mib']:.1f} MiB | {r['rss_growth_mib_per_min']:+.3f} MiB | "
              f"{r['cpu_pct']:.1f} | {r['cpu_pct_last_min']:.1f}")
    print(f"\nflight: {res.reason.splitlines()[0] if res.reason else 'finished'}, exit "
          f"{res.exit_code}, {res.sim_s:.1f} s simulated in {res.wall_s:.1f} s; node exit codes "
          f"{res.exit_codes}")
    figures = {}
    if res.realtime is not None:
        from quad_sitl.launch import realtime_stats

        print(realtime_stats.format_table(res.realtime, title="the flight"))
        figures = {k: res.realtime[k] for k in ("streams", "tracking")}
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"scenario": args.scenario, "duration_s": args.duration, "rows": rows,
                       "exit_code": res.exit_code, "figures": figures}, f, indent=1,
                      default=float)
    return 0 if res.exit_code == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
