"""The ``quad-sitl`` command line (also ``python -m quad_control``).

Exit codes: 0 success, 1 a run failed (a node died, a check did not pass), 2 bad input
(scenario, parameter, bag) with one line naming the problem.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from quad_control.core.params import ParamError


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
    from quad_control.core import metrics

    mp = sc.metrics
    return metrics.compute(trace.data, [e.t_s for e in sc.events if e.t_s < trace.sim_s],
                           steady_start_s=mp.steady_start_s,
                           exclude_after_event_s=mp.exclude_after_event_s,
                           settle_band=mp.settle_band, real_time_factor=trace.real_time_factor)


def write_outputs(results, data, sc, args, title):
    from quad_control.core import metrics

    print(metrics.format_table(results, title))
    if getattr(args, "json", None):
        with open(args.json, "w") as f:
            json.dump({"scenario": sc.name, **results}, f, indent=2, allow_nan=True)
        print(f"wrote {args.json}")
    if getattr(args, "plot", None):
        from quad_control import plots

        plots.overview(data, [e.t_s for e in sc.events], args.plot,
                       title=f"{sc.name}: {title}")
        print(f"wrote {args.plot}")


def cmd_sim(args):
    from quad_control import scenario, sim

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
    from quad_control import scenario, sweep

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
    s.add_argument("--json", help="write the results as JSON")
    s.add_argument("--plot", help="write the overview figure as PNG")
    s.add_argument("--quiet", action="store_true")
    s.set_defaults(func=cmd_run)
    return p


def cmd_run(args):
    from quad_control.launch.run import main_run

    return main_run(args)


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ParamError as exc:
        print(f"quad-sitl: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
