"""``quad-sitl campaign SPEC.yaml [--workers N | --scheduler ADDRESS] [--out DIR] [--resume]
[--keep-traces] [--through-graph K]``."""

from __future__ import annotations

import sys
import time
from pathlib import Path


def add_parser(sub):
    """Register the ``campaign`` subcommand on quad_sitl.cli's subparsers."""
    s = sub.add_parser("campaign", help="Monte Carlo trials, escalations and controller "
                       "matrices on Dask, results in Parquet (docs/campaigns.md)")
    s.add_argument("spec", help="campaign file (e.g. config/campaigns/example.yaml)")
    g = s.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, default=None,
                   help="worker processes of the embedded Dask cluster (default: the cores)")
    g.add_argument("--scheduler", default=None,
                   help="an existing Dask scheduler, e.g. tcp://host:8786")
    s.add_argument("--out", default=None, help="output directory (default: out/campaign-NAME)")
    s.add_argument("--resume", action="store_true", help="skip the chunks already in --out")
    s.add_argument("--chunk-size", type=int, default=None,
                   help="trials per Dask task (default: the spec's chunk_size)")
    s.add_argument("--quiet", action="store_true", help="no progress line")
    s.add_argument("--keep-traces", action="store_true",
                   help="keep every trial's trace in OUT/traces/ (default: the failed ones)")
    s.add_argument("--through-graph", type=int, default=None, metavar="K",
                   help="then fly K sampled trials again through the node graph, each in its "
                   "own ROS domain, and check each equals its in-process result")
    s.set_defaults(func=main)
    return s


def main(args) -> int:
    from quad_sitl.campaign import report, runner
    from quad_sitl.campaign import spec as spec_mod

    try:
        spec = spec_mod.load(args.spec)
        if args.workers is not None and args.workers < 1:
            raise spec_mod.SpecError([f"--workers: {args.workers} is not a positive integer"])
        if args.chunk_size is not None and args.chunk_size < 1:
            raise spec_mod.SpecError([f"--chunk-size: {args.chunk_size} is not a positive "
                                      "integer"])
        if args.through_graph is not None:
            from quad_sitl.campaign import graph

            graph.check_expressible(spec, args.through_graph)
        out = Path(args.out or f"out/campaign-{spec.name}")
        t0 = time.perf_counter()
        df = runner.run(spec, out, workers=args.workers, scheduler=args.scheduler,
                        resume=args.resume, chunk_size=args.chunk_size, quiet=args.quiet,
                        keep_traces=args.keep_traces)
    except spec_mod.SpecError as exc:
        for line in exc.lines:
            print(f"quad-sitl campaign: error: {line}", file=sys.stderr)
        return 2
    wall = time.perf_counter() - t0
    md = report.build(df, spec, out, wall_s=wall)
    print(md)
    n_tr = len(list((out / "traces").glob("*.npz")))
    print(f"results: {out / 'results.parquet'} ({len(df)} trials), report: {out / 'report.md'}, "
          f"traces: {out / 'traces'} ({n_tr})")
    if args.through_graph is not None:
        ok = graph.through_graph(spec, df, args.through_graph, out, sys.stdout)
        if not ok:
            print("quad-sitl campaign: through-graph: a trial differs from its in-process "
                  "result", file=sys.stderr)
            return 1
    return 0
