"""The ``quad-sitl`` command line (also ``python -m quad_sitl``).

Subcommands: sim, sweep, run (``--record`` a bag, ``--vehicle``), vehicle (the vehicle process
alone), check-vehicle, play, report, replay-check (docs/bags.md).
Exit codes: 0 success, 1 a run failed (a node died, a check did not pass), 2 bad input
(scenario, parameter, bag) with one line naming the problem.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from quad_common.params import ParamError
from quad_sitl.campaign.cli import add_parser as add_campaign_parser


def _progress_printer(total_s, stream=sys.stderr, label="sim"):
    tty = stream.isatty()
    last = [0.0]

    def show(t_s, wall_s):
        now = time.monotonic()
        if not tty and t_s < total_s and now - last[0] < 10.0:
            return
        last[0] = now
        frac = min(max(t_s / total_s, 0.0), 1.0) if total_s > 0 else 1.0
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        rtf = t_s / wall_s if wall_s > 0 else 0.0
        end = "\n" if (t_s >= total_s or not tty) else ""
        stream.write(f"\r{label} [{bar}] {t_s:6.1f}/{total_s:.0f} s  {rtf:5.1f}x real time{end}")
        stream.flush()

    return show


def _results(trace, sc):
    from quad_sitl import metrics

    mp = sc.metrics
    return metrics.compute(trace.data, [e.t_s for e in sc.events if e.t_s < trace.sim_s],
                           steady_start_s=mp.steady_start_s,
                           exclude_after_event_s=mp.exclude_after_event_s,
                           settle_band=mp.settle_band, real_time_factor=trace.real_time_factor)


def write_outputs(results, data, sc, args, title):
    from quad_sitl import metrics

    print(metrics.format_table(results, title))
    if getattr(args, "json", None):
        with open(args.json, "w") as f:
            json.dump({"scenario": sc.name, **results}, f, indent=2, allow_nan=True)
        print(f"wrote {args.json}")
    if getattr(args, "plot", None):
        from quad_sitl import plots

        plots.overview(data, [e.t_s for e in sc.events], args.plot,
                       title=f"{sc.name}: {title}")
        print(f"wrote {args.plot}")


def cmd_sim(args):
    from quad_sitl import scenario, sim

    sc = scenario.load(args.scenario)
    dur = args.duration or sc.duration_s
    prog = None if args.quiet else _progress_printer(dur)
    trace = sim.run(sc, duration_s=args.duration, progress=prog)
    res = _results(trace, sc)
    if args.trace:
        trace.write_csv(args.trace)
        print(f"wrote {args.trace}")
    write_outputs(res, trace.data, sc, args, "in-process")
    return 0


def cmd_sweep(args):
    from quad_sitl import scenario, sweep

    sc = scenario.load(args.scenario)
    grid = [sweep.parse_grid_item(g) for g in args.grid] if args.grid else list(sweep.DEFAULT_GRID)
    n = 1
    for _, v in grid:
        n *= len(v)
    dur = args.duration or sc.duration_s
    print(f"sweep: {n} combinations of {', '.join(k for k, _ in grid)} over {sc.name} "
          f"({dur:g} s each, one batched simulation)")
    prog = None if args.quiet else _progress_printer(dur, label=f"sweep N={n}")
    t0 = time.perf_counter()
    keys, combos, res, tr = sweep.run_grid(sc, grid, duration_s=args.duration, progress=prog)
    wall = time.perf_counter() - t0
    rows = sweep.ranked_rows(keys, combos, res)
    print(sweep.format_ranked(keys, rows, args.top))
    print(f"\n{n} runs x {dur:g} s in {wall:.1f} s wall = "
          f"{n * dur / wall:.0f} simulated s per wall s")
    return 0


def build_parser():
    p = argparse.ArgumentParser(prog="quad-sitl", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)

    s = sub.add_parser("sim", help="fly a scenario in-process (no ROS) and print its results")
    s.add_argument("scenario", nargs="?", default=None,
                   help="scenario file or name in config/scenarios (default: paper)")
    s.add_argument("--duration", type=float, default=None, help="stop after SECONDS")
    s.add_argument("--json", help="write the results as JSON")
    s.add_argument("--trace", help="write the outer-loop trace as CSV")
    s.add_argument("--plot", help="write the overview figure as PNG")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=cmd_sim)

    s = sub.add_parser("sweep", help="fly a grid of gains as one batched simulation, ranked")
    s.add_argument("scenario", nargs="?", default=None)
    s.add_argument("--grid", action="append",
                   help="KEY=V1,V2,... e.g. 'asmc.k[0,1]=2,4,6' (repeat; default: a 256 grid)")
    s.add_argument("--duration", type=float, default=None)
    s.add_argument("--top", type=int, default=15)
    s.add_argument("--quiet", action="store_true")
    s.set_defaults(func=cmd_sweep)

    s = sub.add_parser("run", help="fly a scenario through the four-process ROS 2 node graph")
    s.add_argument("scenario", nargs="?", default=None)
    s.add_argument("--namespace", default="/quad", help="vehicle namespace (default /quad)")
    s.add_argument("--domain-id", type=int, default=None,
                   help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else a random private one)")
    s.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    s.add_argument("--duration", type=float, default=None, help="stop after SECONDS")
    s.add_argument("--workdir", default=None, help="where params.yaml and node logs go")
    s.add_argument("--nodes", default="all", metavar="WHICH",
                   help="start only part of the graph: vehicle, controllers, or node names "
                        "(comma-separated); the rest runs elsewhere, e.g. on another host in "
                        "realtime mode (default: all)")
    s.add_argument("--json", help="write the results as JSON")
    s.add_argument("--plot", help="write the overview figure as PNG")
    s.add_argument("--quiet", action="store_true")
    s.add_argument("--record", nargs="?", const="", default=None, metavar="DIR",
                   help="record every topic to a rosbag2 MCAP bag folder DIR (default "
                        "bags/<scenario>-<YYYYmmdd-HHMMSS>) and write its report in DIR/report")
    s.add_argument("--record-topics", action="append", metavar="T1,T2",
                   help="record only these topics (relative to the namespace, or absolute; "
                        "repeat or comma-separate; default: all of the interface)")
    s.add_argument("--no-report", action="store_true", help="with --record: no report")
    s.add_argument("--compose", action="store_true",
                   help="lockstep: the four nodes in this one process, on one executor (same "
                   "topics and results, faster; no per-node processes)")
    s.add_argument("--vehicle", default=None, metavar="NAME",
                   help="the vehicle process: sim (default), mujoco, an entry point of "
                        "'quad_control.vehicles', or an executable (docs/interfaces.md)")
    s.set_defaults(func=cmd_run)

    s = sub.add_parser("vehicle", help="start only the vehicle process (for check-vehicle or "
                                       "your own controller); Ctrl-C stops it")
    s.add_argument("scenario", nargs="?", default="check",
                   help="scenario of the vehicle (default: check, calm air)")
    s.add_argument("--vehicle", default=None, metavar="NAME", help="as for run (default sim)")
    s.add_argument("--namespace", default="/quad")
    s.add_argument("--domain-id", type=int, default=None,
                   help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else a random private one)")
    s.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    s.add_argument("--duration", type=float, default=None, help="stop after SECONDS")
    s.add_argument("--workdir", default=None)
    s.set_defaults(func=cmd_vehicle)

    s = sub.add_parser("check-vehicle",
                       help="conformance check of a running vehicle against the vehicle-bridge "
                            "contract: PASS/FAIL per item, exit 1 on any FAIL")
    s.add_argument("--namespace", default="/quad")
    s.add_argument("--domain-id", type=int, default=None,
                   help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else 0)")
    s.add_argument("--scenario", default=None,
                   help="mass, inertia and rates to expect when the vehicle does not publish "
                        "them (default: check, the paper's vehicle with 3 kg)")
    s.add_argument("--rate-hz", type=float, default=None,
                   help="configured odometry rate (default: the scenario's inner rate)")
    s.add_argument("--timeout", type=float, default=60.0,
                   help="give up after SECONDS of wall time (default 60)")
    s.set_defaults(func=cmd_check_vehicle)

    s = sub.add_parser("play", help="publish a bag with its recorded timing and QoS")
    s.add_argument("bag", help="bag folder (holds metadata.yaml)")
    s.add_argument("--rate", type=float, default=1.0, help="speed factor (default 1)")
    s.add_argument("--start-offset", type=float, default=0.0, metavar="SECONDS",
                   help="skip the first SECONDS of the bag")
    s.add_argument("--topics", nargs="+", metavar="TOPIC", help="only these topics")
    s.add_argument("--loop", action="store_true", help="play again from the start, until Ctrl-C")
    s.add_argument("--clock", nargs="?", type=float, const=100.0, default=None, metavar="HZ",
                   help="publish /clock from the bag's time at HZ (default 100) so that "
                        "use_sim_time nodes follow it (the recorded /clock is then not played)")
    s.add_argument("--delay", type=float, default=0.5, metavar="SECONDS",
                   help="wait this long after creating the publishers (discovery; default 0.5)")
    s.add_argument("--wait-for-subscribers", nargs="?", type=float, const=30.0, default=None,
                   metavar="TIMEOUT",
                   help="before playing, wait until every played topic has a subscriber "
                        "(at most TIMEOUT s, default 30), then --delay")
    s.add_argument("--domain-id", type=int, default=None,
                   help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else 0)")
    s.add_argument("--quiet", action="store_true")
    s.set_defaults(func=cmd_play)

    s = sub.add_parser("report", help="results table, JSON and figures of a bag")
    s.add_argument("bag", help="bag folder (ours, or any rosbag2 MCAP bag with the interface)")
    s.add_argument("--out", default=None, metavar="DIR", help="output folder (default BAG/report)")
    s.add_argument("--scenario", default=None,
                   help="scenario for the metrics windows and rates (default: the recorded one)")
    s.add_argument("--namespace", default=None, help="vehicle namespace (default: detected)")
    s.set_defaults(func=cmd_report)

    s = sub.add_parser("replay-check",
                       help="recorded inputs through the controllers; outputs vs the recorded")
    s.add_argument("bag", help="bag folder of a lockstep run")
    s.add_argument("--scenario", default=None,
                   help="take the controller gains and rates from this scenario "
                        "(default: the recorded one)")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a gain, e.g. asmc.gamma2=0.5, 'adrc.omega_c_rad_s=20,20,15', "
                        "'asmc.k[2]=12' (repeatable)")
    s.add_argument("--tolerance", type=float, default=1e-9,
                   help="largest allowed |replayed - recorded| (absolute, in SI units; "
                        "default 1e-9)")
    s.add_argument("--nodes", action="store_true",
                   help="run the real controller node processes (slower) instead of the cores")
    s.add_argument("--namespace", default=None, help="vehicle namespace (default: detected)")
    s.add_argument("--domain-id", type=int, default=None, help="with --nodes: ROS_DOMAIN_ID")
    s.set_defaults(func=cmd_replay_check)
    add_campaign_parser(sub)  # quad_sitl.campaign (issue 17)
    return p


def cmd_run(args):
    from quad_sitl.launch.run import main_run

    return main_run(args)


def cmd_vehicle(args):
    from quad_sitl.vehicle_check import main_vehicle

    return main_vehicle(args)


def cmd_check_vehicle(args):
    from quad_sitl.vehicle_check import main_check

    return main_check(args)


def cmd_play(args):
    from quad_sitl.bagtools import play

    return play.main_play(args)


def cmd_report(args):
    from quad_sitl.bagtools import report

    report.run_report(args.bag, args.out, scenario=args.scenario, namespace=args.namespace)
    return 0


def cmd_replay_check(args):
    from quad_sitl.bagtools import replay

    return replay.main_replay_check(args)


def main(argv=None):
    from quad_sitl.bag import BagError

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ParamError, BagError) as exc:
        print(f"quad-sitl: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
