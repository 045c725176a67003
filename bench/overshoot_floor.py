"""How much of the 80 s release's roll/pitch overshoot the metric gives with no release at all.

``metrics.mass_event_metrics`` measures the overshoot as the largest swing, within 3 s after an
event, beyond the band from the attitude before it to the new equilibrium. A vehicle that
rejects gusts tilts anyway, so the same measure taken at a time when nothing happens (a "null
event") is the floor under the event's figure. This flies a scenario in-process on several
sensor and wind seeds and prints the measure at the payload events and at null times after the
last one (the light vehicle of the paper's schedule).

    .venv/bin/python bench/overshoot_floor.py                       # realistic_reid, seeds 1-3
    .venv/bin/python bench/overshoot_floor.py --scenario paper_reid --seeds 1
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from quad_sitl import metrics, scenario, sim  # noqa: E402


def floor_rows(name: str, seed: int, null_times):
    """(event rows, null rows) of ``mass_event_metrics`` for ``name`` on ``seed`` (sensor and
    wind seeds both), flown to 3 s after the last null time."""
    sc = scenario.load(name, {"sensors": {"seed": seed}, "disturbances": {"wind": {"seed": seed}}})
    tr = sim.run(sc, duration_s=max(null_times) + 3.0)
    events = [e.t_s for e in sc.events]
    return (metrics.mass_event_metrics(tr.data, events),
            metrics.mass_event_metrics(tr.data, list(null_times)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="realistic_reid")
    ap.add_argument("--seeds", default="1,2,3", help="comma list (default 1,2,3)")
    ap.add_argument("--null", default="84,86,88",
                    help="null event times, s (default 84,86,88: after the 80 s release)")
    args = ap.parse_args(argv)
    try:
        seeds = [int(s) for s in args.seeds.split(",")]
        nulls = [float(s) for s in args.null.split(",")]
    except ValueError:
        print("overshoot_floor: --seeds takes integers and --null times in s, comma separated",
              file=sys.stderr)
        return 2
    print(f"{args.scenario}: roll/pitch overshoot (deg) and Z transient (cm), "
          "mass_event_metrics, at the payload events and at null times")
    for seed in seeds:
        ev, null = floor_rows(args.scenario, seed, nulls)
        cells = [f"{e['t_s']:g} s {e['roll_pitch_overshoot_deg']:.2f} / "
                 f"{100 * e['z_transient_m']:.1f}" for e in ev]
        nul = [f"{e['t_s']:g} s {e['roll_pitch_overshoot_deg']:.2f}" for e in null]
        print(f"  seed {seed}: events {'; '.join(cells)}")
        print(f"          null   {'; '.join(nul)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
