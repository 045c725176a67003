"""Benchmark of the ROS-free flight core (not a test): speed of the in-process closed loop.

Measured in one run on this machine and printed as plain-text tables:

1. the real-time factor of the paper scenario (120 s, 1 kHz RK4 physics, 500 Hz ADRC, 100 Hz
   ASMC) on the float path — what ``python -m quad_sitl sim paper`` and the nodes run;
2. the batched numpy path (``sim.run(..., batch=N)``, what ``quad_control sweep`` runs) for
   N = 1, 16, 256 vehicles, as simulated seconds per wall second (N x duration / wall);
3. a cProfile of the float run: the top functions by own time (tottime), and the same time
   summed per component (plant, ADRC, ASMC, ...);
4. the cost per call of each piece without a profiler;
5. with ``--against REV``: the float path and the batched path at N = 256 of this tree and of
   the git revision REV (exported to a temporary directory), each in a fresh process, run in
   turn ``--repeat`` times, and their ratios: a speed-up measured side by side in one run.

Timings are wall-clock (``time.perf_counter``) around ``sim.run`` only: scenario loading and
metrics are not included. The best of ``--repeat`` runs is reported (other processes on the
machine only ever make a run slower). The profiled run is slower than the timed one (cProfile
overhead); only its proportions are meaningful.

Usage (from the repository root)::

    PYTHONPATH=. python bench/bench_core.py            # full: ~2-3 min
    PYTHONPATH=. python bench/bench_core.py --quick    # shorter runs: ~30 s
    PYTHONPATH=. python bench/bench_core.py --quick --against main~3   # and the ratios to it
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import platform
import pstats
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from quad_sitl import scenario, sim  # noqa: E402

# Component of each profiled function, by the file it lives in (first match wins).
COMPONENTS = (
    ("quad_sim_node/core/dynamics.py", "plant: dynamics rhs + RK4"),
    ("quad_sim_node/core/plant.py", "plant: step / actuators"),
    ("quad_sim_node/core/vehicle.py", "plant: mixer (unmix, rotor speed)"),
    ("quad_sim_node/core/disturbances.py", "plant: disturbance terms"),
    ("quad_control/core/adrc.py", "ADRC (ESO, TD, PD)"),
    ("quad_control/core/asmc.py", "ASMC"),
    ("quad_control/core/trajectory.py", "trajectory"),
    ("quad_common/ops.py", "ops (scalar math shims, ops_for)"),
    ("quad_sitl/sim.py", "sim loop"),
    ("dataclasses.py", "dataclasses.replace / __init__"),
)


def _component(filename: str, funcname: str) -> str:
    f = filename.replace(os.sep, "/")
    for key, name in COMPONENTS:
        if f.endswith(key):
            return name
    if f.startswith("<string>") and funcname == "__init__":
        return "dataclasses.replace / __init__"  # generated dataclass __init__
    if funcname.startswith("<built-in") or funcname.startswith("<method") or f == "~":
        return "built-ins (math, min/max, isinstance, tuple...)"
    return "other"


def timed(sc, duration_s, repeat, batch=0):
    """(wall s, CPU s of this process) of the fastest of ``repeat`` runs of ``sim.run``."""
    best = None
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        sim.run(sc, batch=batch, duration_s=duration_s)
        w, c = time.perf_counter() - w0, time.process_time() - c0
        if best is None or w < best[0]:
            best = (w, c)
    return best


_CONTENDED = []


def _cpu_note(wall, cpu):
    """'' or a marker when this process got much less than one CPU during the run."""
    if cpu < 0.85 * wall:
        _CONTENDED.append(cpu / wall)
        return " *"
    return ""


def profile_float(sc, duration_s, top):
    pr = cProfile.Profile()
    t0 = time.perf_counter()
    pr.enable()
    sim.run(sc, duration_s=duration_s)
    pr.disable()
    wall = time.perf_counter() - t0
    st = pstats.Stats(pr)
    rows = []
    for (filename, line, func), (_cc, nc, tt, ct, _callers) in st.stats.items():
        rows.append((tt, ct, nc, filename, line, func))
    total = sum(r[0] for r in rows)
    rows.sort(key=lambda r: r[0], reverse=True)
    groups: dict[str, float] = {}
    for tt, _ct, _nc, filename, _line, func in rows:
        g = _component(filename, func)
        groups[g] = groups.get(g, 0.0) + tt
    return wall, total, rows[:top], groups


def per_call_costs(sc, n_calls):
    """CPU time per call (us) of each piece of one closed-loop tick, measured without a profiler,
    on a representative state (helix at t = 20 s, 3.875 kg)."""
    from quad_control.core import adrc, asmc
    from quad_sim_node.core import plant

    veh = sc.vehicle
    ps = plant.initial_state(veh, sc.payload.initial_kg, x0=(0.0, 2.0, 3.0, 0.4, 0.0, 0.05,
                                                             0.01, 0.02, 0.0, 0.0, 0.0, 0.0))
    r = sc.rates
    inner = adrc.Adrc(sc.adrc, 1.0 / r.inner_hz)
    d_state = adrc.initial_state(ps.eta_rad)
    a_state = asmc.initial_state(sc.asmc)
    ref = sc.trajectory.sample(20.0)
    h = 1.0 / r.physics_hz
    tau = (0.01, -0.01, 0.001)
    pieces = (
        ("plant.step (RK4, 4 rhs, disturbances)", 1.0,
         lambda: plant.step(ps, 38.0, tau, h, veh, sc.disturbances)),
        ("ADRC Adrc.step", r.inner_hz / r.physics_hz,
         lambda: inner.step(d_state, (0.01, 0.02, 0.0), (0.0, 0.0, 0.0))),
        ("ASMC asmc.step", r.outer_hz / r.physics_hz,
         lambda: asmc.step(a_state, ref, (0.0, 2.0, 3.0), (0.4, 0.0, 0.05), 1.0 / r.outer_hz,
                           sc.asmc)),
        ("trajectory.sample", r.outer_hz / r.physics_hz, lambda: sc.trajectory.sample(20.0)),
    )
    out = []
    for name, per_step, fn in pieces:
        best = None
        for _ in range(3):
            c0 = time.process_time()
            for _ in range(n_calls):
                fn()
            c = (time.process_time() - c0) / n_calls
            best = c if best is None else min(best, c)
        out.append((name, per_step, 1e6 * best))
    return out


# A child process that times sim.run from the tree in argv[1] (not the installed package: an
# editable install's finder would win over sys.path) and prints (wall s, CPU s) as JSON.
_CHILD = """
import json, sys, time
sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in repr(f).lower()]
sys.path.insert(0, sys.argv[1])
from quad_sitl import scenario, sim
assert sim.__file__.startswith(sys.argv[1]), sim.__file__
sc = scenario.load(sys.argv[2])
dur, batch = float(sys.argv[3]), int(sys.argv[4])
sim.run(sc, batch=batch, duration_s=0.05)  # imports and first-call costs out of the timing
c0, w0 = time.process_time(), time.perf_counter()
sim.run(sc, batch=batch, duration_s=dur)
print(json.dumps([time.perf_counter() - w0, time.process_time() - c0]))
"""


def export_revision(rev: str, into: Path) -> Path:
    """The tree of git revision ``rev`` of this repository, written under ``into``."""
    into.mkdir(parents=True, exist_ok=True)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", rev],
                             capture_output=True, check=False)
    if archive.returncode != 0:
        raise SystemExit(f"bench_core: --against {rev}: git archive failed: "
                         f"{archive.stderr.decode(errors='replace').strip()}")
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive.stdout, check=True)
    return into


def timed_tree(tree: Path, scenario_name: str, duration_s: float, batch: int):
    """(wall s, CPU s) of one ``sim.run`` of the tree at ``tree``, in a fresh process."""
    out = subprocess.run([sys.executable, "-c", _CHILD, str(tree), scenario_name,
                          str(duration_s), str(batch)], capture_output=True, text=True,
                         check=False)
    if out.returncode != 0:
        tail = (out.stderr.strip().splitlines() or ["no output"])[-1]
        raise SystemExit(f"bench_core: the run of {tree} failed: {tail}")
    wall, cpu = json.loads(out.stdout.strip().splitlines()[-1])
    return wall, cpu


def against(rev: str, scenario_name: str, plan, repeat: int):
    """Rows (label, this tree's best wall, REV's best wall, ratio) for each (label, duration,
    batch) of ``plan``, the two trees run in turn ``repeat`` times."""
    with tempfile.TemporaryDirectory(prefix="bench_core_") as tmp:
        base = export_revision(rev, Path(tmp) / "tree")
        rows = []
        for label, dur, batch in plan:
            best = {"this": None, "base": None}
            for _ in range(repeat):
                for key, tree in (("this", ROOT), ("base", base)):
                    w, _c = timed_tree(tree, scenario_name, dur, batch)
                    best[key] = w if best[key] is None else min(best[key], w)
            rows.append((label, dur, batch, best["this"], best["base"]))
        return rows


def _short(filename, line, func):
    f = filename.replace(os.sep, "/")
    for prefix in (str(ROOT).replace(os.sep, "/") + "/",):
        if f.startswith(prefix):
            f = f[len(prefix):]
    if f == "~":
        return func
    return f"{Path(f).name}:{line}({func})"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs (about 30 s in all)")
    ap.add_argument("--repeat", type=int, default=None,
                    help="timed repetitions, best reported (default 2, quick 1)")
    ap.add_argument("--scenario", default="paper", help="scenario name or file (default paper)")
    ap.add_argument("--top", type=int, default=15, help="profile rows (default 15)")
    ap.add_argument("--against", metavar="REV",
                    help="also time the git revision REV beside this tree and print the ratios")
    args = ap.parse_args(argv)

    sc = scenario.load(args.scenario)
    quick = args.quick
    repeat = args.repeat or (1 if quick else 2)
    float_dur = 30.0 if quick else sc.duration_s
    batch_plan = ((1, 10.0), (16, 10.0), (256, 5.0)) if quick else \
        ((1, 30.0), (16, 30.0), (256, 20.0))
    prof_dur = 10.0 if quick else 30.0
    r = sc.rates

    print("quad_control core benchmark" + (" (--quick)" if quick else ""))
    load = " ".join(f"{v:.2f}" for v in os.getloadavg()) if hasattr(os, "getloadavg") else "?"
    print(f"machine: {platform.machine()}, {os.cpu_count()} CPUs, Python "
          f"{platform.python_version()}, numpy {np.__version__}; load average {load}")
    print(f"scenario: {sc.name} ({sc.duration_s:g} s), physics {r.physics_hz} Hz RK4, "
          f"ADRC {r.inner_hz} Hz, ASMC {r.outer_hz} Hz; best of {repeat} timed run(s)")
    print()

    # 1. float path
    wall, cpu = timed(sc, float_dur, repeat)
    steps = float_dur * r.physics_hz
    print("1. float path (one vehicle, Python floats)")
    print(f"   {'simulated':>10s} {'wall':>9s} {'CPU':>8s} {'real-time factor':>17s} "
          f"{'us / physics step':>18s}")
    print(f"   {float_dur:>8.0f} s {wall:>7.2f} s {cpu:>6.2f} s {float_dur / wall:>15.1f} x "
          f"{1e6 * wall / steps:>16.1f}{_cpu_note(wall, cpu)}")
    if float_dur != sc.duration_s:
        print(f"   (--quick: {float_dur:g} s of the {sc.duration_s:g} s scenario; the full "
              f"run takes about {wall * sc.duration_s / float_dur:.1f} s)")
    print()

    # 2. batched numpy path
    print("2. batched numpy path (sim.run(batch=N), what `quad_control sweep` runs)")
    print(f"   {'N':>5s} {'simulated':>10s} {'wall':>9s} {'CPU':>8s} {'sim s / wall s':>15s} "
          f"{'per vehicle RTF':>16s} {'vs float':>9s}")
    float_rate = float_dur / wall
    for n, dur in batch_plan:
        w, c = timed(sc, dur, repeat, batch=n)
        rate = n * dur / w
        print(f"   {n:>5d} {dur:>8.0f} s {w:>7.2f} s {c:>6.2f} s {rate:>15.1f} "
              f"{dur / w:>14.2f} x {rate / float_rate:>8.2f}x{_cpu_note(w, c)}")
    print(f"   (durations shortened from {sc.duration_s:g} s as listed: throughput is per-step "
          "cost, independent of the duration)")
    print()

    # 3. profile
    pwall, total, top, groups = profile_float(sc, prof_dur, args.top)
    print(f"3. cProfile of the float path ({prof_dur:g} s simulated, {pwall:.1f} s wall under "
          f"the profiler, {total:.1f} s own time in all)")
    print(f"   {'tottime':>8s} {'share':>6s} {'calls':>9s} {'per call':>9s}  function")
    for tt, _ct, nc, filename, line, func in top:
        print(f"   {tt:>7.2f}s {100 * tt / total:>5.1f}% {nc:>9d} {1e6 * tt / nc:>7.2f}us  "
              f"{_short(filename, line, func)}")
    print()
    print("   own time summed per component:")
    for g, tt in sorted(groups.items(), key=lambda kv: kv[1], reverse=True):
        print(f"   {tt:>7.2f}s {100 * tt / total:>5.1f}%  {g}")
    n_steps = prof_dur * r.physics_hz
    print(f"   per physics step: {1e6 * total / n_steps:.1f} us of profiled time "
          f"({n_steps:.0f} steps; {n_steps * 4:.0f} rhs evaluations)")
    print()

    # 4. per-call costs without the profiler
    n_calls = 5000 if quick else 20000
    rows = per_call_costs(sc, n_calls)
    cpu_step = 1e6 * cpu / steps
    print("4. cost per call without a profiler (CPU time, best of 3 x "
          f"{n_calls} calls; cProfile inflates small functions)")
    print(f"   {'us/call':>8s} {'calls/step':>10s} {'us/step':>8s} {'share':>6s}  piece")
    acc = 0.0
    for name, per_step, us in rows:
        acc += per_step * us
        print(f"   {us:>8.2f} {per_step:>10.3g} {per_step * us:>8.2f} "
              f"{100 * per_step * us / cpu_step:>5.1f}%  {name}")
    print(f"   {'':>8s} {'':>10s} {acc:>8.2f} {100 * acc / cpu_step:>5.1f}%  sum, of "
          f"{cpu_step:.2f} us CPU per physics step in run 1 (rest: sim loop, trace rows)")
    if args.against:
        plan = (("float path (1 vehicle)", float_dur, 0),
                (f"batched, N = {batch_plan[-1][0]}", batch_plan[-1][1], batch_plan[-1][0]))
        rows = against(args.against, args.scenario, plan, max(repeat, 2))
        print()
        print(f"5. this tree against {args.against} (each run in a fresh process, in turn, "
              f"best of {max(repeat, 2)}; sim s / wall s)")
        print(f"   {'run':<24s} {'simulated':>10s} {'this tree':>10s} {args.against:>12s} "
              f"{'ratio':>7s}")
        for label, dur, batch, w_this, w_base in rows:
            n = max(batch, 1)
            print(f"   {label:<24s} {dur:>8.0f} s {n * dur / w_this:>10.1f} "
                  f"{n * dur / w_base:>12.1f} {w_base / w_this:>6.2f}x")
    if _CONTENDED:
        print(f"\n * this process got only {100 * min(_CONTENDED):.0f}% of a CPU during that run "
              "(other load on the machine): its wall-clock figures are pessimistic; the CPU "
              "column is the time it actually ran.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
