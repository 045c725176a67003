"""Tune controller pairings by one procedure (quad_sitl.compare.tune) and write their scenario
files, config/scenarios/compare/<position>_<attitude>.yaml (``base: paper``; tuned on another
scenario: compare/<scenario>/<position>_<attitude>.yaml with ``base: <scenario>``).

    .venv/bin/python bench/tune_controllers.py [--pairing se3/se3 ...] [--budget 256]
        [--duration 40] [--seed 0] [--scenario paper] [--write]

Every pairing gets the same budget of batched evaluations on the same nominal scenario with the
same objective and the same seed; the file records the command, the objective and how many
candidates diverged.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from quad_sitl import compare  # noqa: E402

OUT_DIR = ROOT / "config" / "scenarios" / "compare"


def write_file(pairing, sections, j, hist, args, wall_s):
    cmd = (f".venv/bin/python bench/tune_controllers.py --pairing {pairing} --budget "
           f"{args.budget} --duration {args.duration:g} --seed {args.seed} --scenario "
           f"{args.scenario} --write")
    head = [
        f"# {pairing} tuned by quad_sitl.compare.tune (docs/baselines.md, \"Comparison "
        "protocol\"):",
        f"#   {cmd}",
        f"# {args.budget} evaluations, log-uniform over compare.SPACE (member 0: the laws' "
        "defaults),",
        f"# on the {args.scenario} scenario, 0-{args.duration:g} s; objective J = "
        f"{hist['best_text']}",
        f"# {hist['diverged']} of {args.budget} candidates diverged; {wall_s:.0f} s of wall "
        "time.",
    ]
    body = {"base": args.scenario, "name": f"compare_{compare.slug(pairing)}",
            "description": f"The {args.scenario} scenario flown by {pairing} with its sweep-tuned "
                           "gains (quad_sitl.compare).",
            "controller": pairing, **sections}
    text = "\n".join(head) + "\n" + yaml.safe_dump(body, sort_keys=False,
                                                   default_flow_style=None, width=99)
    out = OUT_DIR if args.scenario == "paper" else OUT_DIR / args.scenario
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{compare.slug(pairing)}.yaml"
    path.write_text(text)
    return path


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairing", action="append", help="position/attitude (repeatable; "
                    "default: every pairing of quad_sitl.compare.PAIRINGS)")
    ap.add_argument("--budget", type=int, default=256)
    ap.add_argument("--duration", type=float, default=40.0, help="seconds of the scenario flown")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--scenario", default="paper")
    ap.add_argument("--write", action="store_true", help="write config/scenarios/compare/*.yaml")
    args = ap.parse_args(argv)
    for pairing in args.pairing or compare.PAIRINGS:
        t0 = time.perf_counter()
        point, j, hist = compare.tune(args.scenario, pairing, budget=args.budget, seed=args.seed,
                                      duration_s=args.duration, log=print)
        wall = time.perf_counter() - t0
        secs = compare.point_to_sections(pairing, point)
        m = hist["best_metrics"]
        hist["best_text"] = (f"{j:.5f} (max steady-state axis error {m['max_ss_m']:.5f} m, "
                             f"event excursion {m['excursion_m']:.4f} m, attitude "
                             f"{m['att_ss_deg']:.3f} deg)")
        print(f"{pairing}: J = {hist['best_text']}; {hist['diverged']} diverged; {wall:.0f} s")
        print(yaml.safe_dump(secs, sort_keys=False, default_flow_style=None))
        finite = np.isfinite(hist["objective"])
        if finite.any():
            print(f"{pairing}: J quantiles (finite) "
                  f"{np.quantile(hist['objective'][finite], [0, 0.1, 0.5]).round(5).tolist()}")
        if args.write:
            print("wrote", write_file(pairing, secs, j, hist, args, wall))
        sys.stdout.flush()


if __name__ == "__main__":
    main()
