"""The design's margins on the realistic vehicle: a seeded in-process sweep of odometry noise,
transport delay and rotor time constant, one factor at a time around realistic.yaml.

    PYTHONPATH=. python bench/realism_sweep.py [--duration 120] [--jobs 2] \
        [--png docs/realism_sweep.png]

Each run is the realistic scenario (its seeds: the same noise and gust sequences every time) with
one factor changed: the noise (position, velocity, attitude, rate noise all scaled by one factor),
the delay, or the rotor time constant. It prints the steady-state max |error| per axis and the
Z transient at the 80 s release, and marks with ``!`` every figure beyond the paper's table
(X, Y < 0.08 m, Z < 0.05 m, attitude < 0.5 deg; ``DIV`` = diverged), so the table shows where the
design stops meeting the paper's figures. ``--png`` draws the same numbers.
"""

from __future__ import annotations

import argparse
import math
import sys
from multiprocessing import Pool

import numpy as np

PAPER = {"x": 0.08, "y": 0.08, "z": 0.05, "att": 0.5}
NOISE_SCALES = (0.0, 1.0, 2.0, 4.0)
DELAYS_S = (0.0, 0.005, 0.010, 0.020)
MOTOR_TAUS_S = (0.010, 0.025, 0.040, 0.060)


def _overrides(factor, value):
    from quad_sitl import scenario

    base = scenario.load("realistic").sensors
    if factor == "noise":
        return {"sensors": {"pos_noise_m": base.pos_noise_m * value,
                            "vel_noise_m_s": base.vel_noise_m_s * value,
                            "att_noise_rad": base.att_noise_rad * value,
                            "rate_noise_rad_s": base.rate_noise_rad_s * value}}
    if factor == "delay":
        return {"sensors": {"delay_s": value}}
    return {"vehicle": {"motor_time_constant_s": value}}


def run_one(job):
    factor, value, duration = job
    from quad_sitl import metrics, scenario, sim

    sc = scenario.load("realistic", _overrides(factor, value))
    tr = sim.run(sc, duration_s=duration)
    ev = [e.t_s for e in sc.events if e.t_s < duration]
    res = metrics.compute_for(tr.data, ev, sc.metrics)
    ss = res["steady_state"]
    out = {a: float(ss["max_abs_error_m"][a]) for a in "xyz"}
    out["att"] = float(ss["max_attitude_error_deg"])
    rel = [e for e in res["mass_events"] if abs(e["t_s"] - 80.0) < 1e-6]
    out["z80"] = float(rel[0]["transient_max_abs_error_m"]["z"]) if rel else float("nan")
    for k, v in list(out.items()):
        if not math.isfinite(v) or v > 100.0:
            out[k] = float("inf")  # diverged
    return factor, value, out


def _cell(v, bound=None):
    if not math.isfinite(v):
        return "     DIV"
    mark = "!" if bound is not None and v >= bound else " "
    return f"{v:7.4f}{mark}"


def table(rows) -> str:
    unit = {"noise": "x realistic", "delay": "s", "motor_tau": "s"}
    lines = [f"{'factor':<10s} {'value':>20s}  {'X max m':>8s} {'Y max m':>8s} {'Z max m':>8s} "
             f"{'att deg':>8s} {'Z@80s m':>8s}"]
    for factor, value, o in rows:
        lines.append(f"{factor:<10s} {value:>8g} {unit[factor]:<11s}  " + " ".join(
            [_cell(o["x"], PAPER["x"]), _cell(o["y"], PAPER["y"]), _cell(o["z"], PAPER["z"]),
             _cell(o["att"], PAPER["att"]), _cell(o["z80"], 0.5)]))
    lines.append("! = beyond the paper's table (X, Y 0.08 m, Z 0.05 m, attitude 0.5 deg; "
                 "Z@80s: the 0.5 m transient goal); DIV = diverged")
    return "\n".join(lines)


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4), sharey=True)
    titles = {"noise": "odometry noise (x realistic: 1 cm, 2 cm/s, 0.2 deg)",
              "delay": "odometry delay (ms)", "motor_tau": "rotor time constant (ms)"}
    scale = {"noise": 1.0, "delay": 1e3, "motor_tau": 1e3}
    for ax, factor in zip(axes, ("noise", "delay", "motor_tau")):
        rs = [r for r in rows if r[0] == factor]
        xs = np.array([r[1] for r in rs]) * scale[factor]
        for a, c in (("x", "C0"), ("y", "C1"), ("z", "C2")):
            ys = np.array([r[2][a] for r in rs])
            fin = np.isfinite(ys)
            ax.semilogy(xs[fin], ys[fin], "o-", color=c, label=f"{a.upper()} steady max")
            for xv in xs[~fin]:
                ax.axvline(xv, color="r", alpha=0.3)
            ax.axhline(PAPER[a], color=c, ls="--", lw=0.8)
        ax.set_title(titles[factor], fontsize=9)
        ax.set_xlabel(titles[factor].split(" (")[0])
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("steady-state max |error| (m)")
    axes[0].legend(fontsize=8)
    fig.suptitle("realistic.yaml, one factor at a time; dashed: the paper's bounds "
                 "(X, Y 0.08 m, Z 0.05 m); red band: diverged", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=120.0, help="simulated seconds per run")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes")
    ap.add_argument("--png", default=None, help="write the figure here")
    args = ap.parse_args(argv)
    jobs = ([("noise", v, args.duration) for v in NOISE_SCALES]
            + [("delay", v, args.duration) for v in DELAYS_S]
            + [("motor_tau", v, args.duration) for v in MOTOR_TAUS_S])
    with Pool(args.jobs) as pool:
        rows = pool.map(run_one, jobs)
    print(table(rows))
    if args.png:
        plot(rows, args.png)
        print(f"wrote {args.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
