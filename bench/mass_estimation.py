"""The measured table of docs/mass_estimation.md: every mass estimator on the paper scenario, on
the ideal and the realistic vehicle, payload feed-forward off; and the wind cases.

    .venv/bin/python bench/mass_estimation.py                 # everything (~20 min on 2 cores)
    .venv/bin/python bench/mass_estimation.py --only reid     # variants whose name contains it
    .venv/bin/python bench/mass_estimation.py --json out/mass_estimation.json --jobs 2
    .venv/bin/python bench/mass_estimation.py --json out/mass_estimation.json --update --only wind

Each variant is a scenario file of config/scenarios plus the overrides printed beside it, so one
row is also ``quad-sitl sim SCENARIO`` with those keys set in a file with ``base: SCENARIO``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from quad_sitl import metrics, scenario, sim  # noqa: E402

NOFF = {"feedforward_payload": False}
NOBOUND = {"delta_max_n": 100.0}
PRINTED = {"lambda_": [0.1, 0.2, 2.3], "k": [6.3, 6.1, 3.9], "gamma1": [0.7, 0.7, 0.4],
           "gamma2": 0.1}
COMPOSITE = {"estimator": "composite", "composite_gain": 0.05, **NOBOUND}
A3 = 3.0 / 3 ** 0.5  # per axis: a wind force of 3 N magnitude when the axes are in phase
WIND = {
    "sin0.1": [{"amplitude": [A3, A3, A3], "omega_rad_s": 0.1}],
    "sin0.5": [{"amplitude": [A3, A3, A3], "omega_rad_s": 0.5}],
    "steps": [{"bias": [A3, -A3, A3], "start_s": 20.0, "end_s": 45.0},
              {"bias": [-A3, A3, -A3], "start_s": 65.0, "end_s": 100.0}],
}
WIND_STEPS_S = (20.0, 45.0, 65.0, 100.0)

VARIANTS = [
    # name, vehicle, scenario, overrides
    ("paper-law", "ideal", "paper_printed_gains", {}),
    ("tuned", "ideal", "paper", {}),
    ("tuned-nobound", "ideal", "paper", {"asmc": NOBOUND}),
    ("composite", "ideal", "paper", {"asmc": COMPOSITE}),
    ("reid-outer-only", "ideal", "paper_reid",
     {"asmc": {"tilt_floor_frac": 0.0}, "adrc": {"td_reference": False}}),
    ("reid", "ideal", "paper_reid", {}),
    ("paper-law", "realistic", "realistic", {**NOFF, "asmc": PRINTED}),
    ("tuned-ff-on", "realistic", "realistic", {}),
    ("tuned", "realistic", "realistic", NOFF),
    ("composite", "realistic", "realistic", {**NOFF, "asmc": COMPOSITE}),
    ("reid", "realistic", "realistic_reid", {}),
] + [(f"{law}-wind-{w}", "ideal", scen, {"disturbances": {"force": terms}})
     for law, scen in (("tuned", "paper"), ("reid", "paper_reid")) for w, terms in WIND.items()]


def run_variant(v):
    name, vehicle, scen, over = v
    sc = scenario.load(scen, over)
    tr = sim.run(sc)
    ev = [e.t_s for e in sc.events]
    res = metrics.compute(tr.data, ev)
    wind_steps = "wind-steps" in name
    if wind_steps:  # steady state also excludes the 5 s after each wind step
        excl = sorted(ev + list(WIND_STEPS_S))
        res_ss = metrics.compute(tr.data, excl)
        res["steady_state"] = res_ss["steady_state"]
    return {"name": name, "vehicle": vehicle, "scenario": scen, "overrides": over,
            "steady_state_max_m": res["steady_state"]["max_abs_error_m"],
            "events": metrics.mass_event_metrics(tr.data, ev),
            "finite": bool(np.all(np.isfinite(tr["z_m"])))}


def _fmt(v, spec):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "never" if spec == "s" else "nan"
    return format(v, {"s": ".2f", "pct": "+.1f", "deg": ".1f", "cm": ".1f", "nm": ".3f"}[spec])


def table(rows) -> str:
    out = ["| vehicle | estimator | X/Y/Z ss max (mm) | event | settle (s) | bias (%) | "
           "max abs err after 1 s (%) | roll/pitch overshoot / excursion (deg) | "
           "Z transient (cm) | torque HF after / before (N m) |", "|" + "---|" * 10]
    for r in rows:
        ss = r["steady_state_max_m"]
        ss_txt = "/".join(f"{1000 * ss[a]:.1f}" for a in "xyz")
        for i, e in enumerate(r["events"]):
            out.append(
                f"| {r['vehicle'] if i == 0 else ''} | {r['name'] if i == 0 else ''} | "
                f"{ss_txt if i == 0 else ''} | {e['t_s']:.0f} s | {_fmt(e['settle_s'], 's')} | "
                f"{_fmt(e['mass_bias_pct'], 'pct')} | {_fmt(e['mass_err_max_pct'], 'deg')} | "
                f"{_fmt(e['roll_pitch_overshoot_deg'], 'deg')} / "
                f"{_fmt(e['roll_pitch_excursion_deg'], 'deg')} | "
                f"{_fmt(100 * e['z_transient_m'], 'cm')} | {_fmt(e['torque_hf_nm'], 'nm')} / "
                f"{_fmt(e['torque_hf_before_nm'], 'nm')} |")
    return "\n".join(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", action="append", default=[], help="variant names containing this")
    ap.add_argument("--json", help="write the rows as JSON")
    ap.add_argument("--vehicle", choices=("ideal", "realistic"), help="only this vehicle's rows")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--update", action="store_true",
                    help="with --json: replace only the rows run now, keep the file's others")
    a = ap.parse_args(argv)
    todo = [v for v in VARIANTS if (not a.only or any(o in v[0] for o in a.only))
            and (not a.vehicle or v[1] == a.vehicle)]
    rows = []
    if a.json and a.update and Path(a.json).exists():  # keep the rows not rerun now
        names = {(v[0], v[1]) for v in todo}
        rows = [r for r in json.loads(Path(a.json).read_text())
                if (r["name"], r["vehicle"]) not in names]
    with ProcessPoolExecutor(max_workers=a.jobs) as ex:
        futures = [ex.submit(run_variant, v) for v in todo]
        for v, fut in zip(todo, futures):
            try:
                rows.append(fut.result())
            except Exception as exc:  # one variant failing does not lose the others
                print(f"{v[0]} ({v[1]}): {type(exc).__name__}: {exc}", file=sys.stderr)
                continue
            print(f"done: {v[0]} ({v[1]})", file=sys.stderr, flush=True)
            if a.json:
                Path(a.json).parent.mkdir(parents=True, exist_ok=True)
                Path(a.json).write_text(json.dumps(rows, indent=1, default=float))
    order = {(v[0], v[1]): i for i, v in enumerate(VARIANTS)}
    rows.sort(key=lambda r: order.get((r["name"], r["vehicle"]), len(order)))
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1, default=float))
    print(table(rows))


if __name__ == "__main__":
    main()
