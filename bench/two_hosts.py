"""The realtime graph across two "hosts" (network namespaces, bench/twohost.py): stall,
loss and tracking figures for the README, per QoS / Fast DDS profile / packet loss (not a test;
test/test_netns.py asserts on the first two rows).

Each row is one realtime flight of the first ``--duration`` seconds of the paper scenario, the
vehicle in one namespace and the three controllers in the other, joined by a veth pair with
``--loss`` (default 2 %) random packet loss each way (iptables ``statistic``):

1. best effort, depth 1 (the realtime default), UDP-only profile, no loss;
2. the same with loss;
3. reliable, keep last 5000 (the lockstep profile: ``QUAD_REALTIME_QOS=reliable``), the shipped
   profile's 50 ms heartbeat, with loss;
4. reliable with Fast DDS's default heartbeat (3 s), with loss — the DDS defaults;
5. (``--shm``) best effort without the profile, no loss: Fast DDS's default transports, to show
   that they bypass the link (shared memory) — the veth then carries almost nothing.

Columns: the largest gap between consecutive odometry arrivals at the controller host and
wrench_cmd arrivals at the vehicle host (the launcher's listener on each host, after the first
second of each stream), the same measured inside the ADRC and the vehicle node (their
``/diagnostics``), the loss those nodes report, the packets the rule dropped, and the tracking
error (max and RMS |p − p_ref|, from 2 s after the first reference).

Usage (root)::

    PYTHONPATH=. python bench/two_hosts.py [--duration 20] [--loss 0.02] [--shm] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench import twohost  # noqa: E402
from quad_sitl.testing import private_domain_id  # noqa: E402


def _f(v, fmt):
    return format(v, fmt) if isinstance(v, (int, float)) else "-"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--loss", type=float, default=0.02)
    ap.add_argument("--shm", action="store_true", help="also the row without the profile")
    ap.add_argument("--only", type=int, nargs="*", help="rows to run (1-5)")
    ap.add_argument("--json", help="write the rows as JSON")
    args = ap.parse_args(argv)
    why = twohost.unavailable()
    if why:
        print(f"two_hosts: cannot run: {why}", file=sys.stderr)
        return 2
    tmp = Path(tempfile.mkdtemp(prefix="quad-twohost-bench-"))
    default_hb = twohost.default_heartbeat_profile(tmp / "fastdds_udp_default_heartbeat.xml")
    p = args.loss
    rows = [
        (1, "best effort, depth 1", 0.0, {}, twohost.FASTDDS_PROFILE),
        (2, "best effort, depth 1", p, {}, twohost.FASTDDS_PROFILE),
        (3, "reliable, 50 ms heartbeat", p, {"QUAD_REALTIME_QOS": "reliable"},
         twohost.FASTDDS_PROFILE),
        (4, "reliable, DDS default (3 s) heartbeat", p, {"QUAD_REALTIME_QOS": "reliable"},
         default_hb),
    ]
    if args.shm:
        rows.append((5, "best effort, no profile (default transports)", 0.0, {}, None))
    if args.only:
        rows = [r for r in rows if r[0] in args.only]
    out = []
    print(f"load average {os.getloadavg()[0]:.1f}; paper scenario, {args.duration:g} s "
          "realtime flights across two network namespaces", flush=True)
    for k, label, loss, env, profile in rows:
        with twohost.TwoHosts(loss=loss) as hosts:
            r = twohost.fly_split(hosts, private_domain_id(), duration_s=args.duration,
                                  env=env, profile=profile, workdir=tmp / f"row{k}")
        f = twohost.figures(r)
        f.update(row=k, label=label, loss=loss, load=os.getloadavg()[0])
        out.append(f)
        print(f"{k}. {label}, loss {loss:.0%} each way: "
              f"max gap odom {_f(f['odom_gap_ms'], '.1f')} ms (ADRC "
              f"{_f(f['adrc_odom_gap_ms'], '.1f')}), wrench_cmd {_f(f['wrench_gap_ms'], '.1f')} ms "
              f"(vehicle {_f(f['sim_wrench_gap_ms'], '.1f')}), vehicle's own tick stall "
              f"{_f(f['local_stall_ms'], '.1f')} ms; reported loss odom "
              f"{_f(f['odom_loss_rate'], '.2%')}, "
              f"wrench {_f(f['wrench_loss_rate'], '.2%')}, skipped ticks {f['skipped_ticks']:g}; "
              f"dropped {f['dropped']}, veth rx {f['rx_packets']}; tracking max "
              f"{_f(f['max_error_m'], '.4f')} m, RMS {_f(f['rms_error_m'], '.4f')} m over "
              f"{_f(f['flight_s'], '.1f')} s; exit {f['exit_codes']}; load {f['load']:.1f}",
              flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
