"""Campaign throughput (not a test): five-second trials of the paper vehicle (ASMC-ADRC, random
payload, CoM, inertia, thrust scale, odometry noise) for 1 and 2 Dask workers and chunk sizes 1,
64 and 1024. Prints trials per second, simulated seconds per wall second and the peak memory
(max RSS) per worker. Each configuration flies one chunk per worker (chunk size 1: 4 per
worker), timed from submission to the last result on an already started cluster.

    .venv/bin/python bench/bench_campaign.py [--chunks 1,64,1024] [--workers 1,2]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from quad_sitl.campaign import runner
from quad_sitl.campaign import spec as spec_mod

DURATION_S = 5.0


def bench_spec(n_trials: int, chunk: int):
    return spec_mod.from_dict({
        "name": "bench", "base": "paper", "seed": 1, "seeds": n_trials, "chunk_size": chunk,
        "scenario": {"duration_s": DURATION_S, "payload": {"events": [{"t_s": 2.5,
                                                                       "delta_kg": -1.5}]},
                     "metrics": {"steady_start_s": 1.0, "exclude_after_event_s": 1.0}},
        "matrix": {"controllers": ["asmc/adrc"]},
        "factors": {"payload_ratio": {"dist": "uniform", "low": 0.8, "high": 1.2},
                    "com_offset_m": {"dist": "normal", "mean": 0.0, "std": 0.01},
                    "inertia_scale": {"dist": "uniform", "low": 0.9, "high": 1.1},
                    "thrust_scale": {"dist": "normal", "mean": 1.0, "std": 0.03},
                    "pos_noise_m": {"dist": "uniform", "low": 0.0, "high": 0.01}},
        "success": {"max_error_m": 0.5}})


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--chunks", default="1,64,1024")
    ap.add_argument("--workers", default="1,2")
    args = ap.parse_args()
    print(f"{'workers':>7s} {'chunk':>6s} {'trials':>7s} {'wall s':>8s} {'trials/s':>9s} "
          f"{'sim s/s':>8s} {'MB/worker':>10s}")
    for w in (int(x) for x in args.workers.split(",")):
        client = runner.connect(workers=w)
        try:
            for c in (int(x) for x in args.chunks.split(",")):
                n = w * c * (4 if c == 1 else 1)
                sp = bench_spec(n, c)
                stats = []
                with tempfile.TemporaryDirectory() as d:
                    t0 = time.perf_counter()
                    runner.run(sp, Path(d), client=client, quiet=True, stats=stats)
                    wall = time.perf_counter() - t0
                mem = max(s["max_rss_mb"] for s in stats)
                print(f"{w:>7d} {c:>6d} {n:>7d} {wall:>8.1f} {n / wall:>9.2f} "
                      f"{n * DURATION_S / wall:>8.1f} {mem:>10.0f}", flush=True)
        finally:
            cluster = client.cluster
            client.close()
            cluster.close()


if __name__ == "__main__":
    main()
