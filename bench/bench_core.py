"""Benchmark of the ROS-free flight core (not a test): speed of the in-process closed loop.

Measured in one run on this machine and printed as plain-text tables:

1. the real-time factor of the paper scenario (120 s, 1 kHz RK4 physics, 500 Hz ADRC, 100 Hz
   ASMC) on the float path — what ``python -m quad_sitl sim paper`` and the nodes run;
2. the batched numpy path (``sim.run(..., batch=N)``, what ``quad_control sweep`` runs) for
   N = 1, 16, 256 vehicles, as simulated seconds per wall second (N x duration / wall);
3. a cProfile of the float run: the top functions by own time (tottime), and the same time
   summed per component (plant, ADRC, ASMC, ...).

Timings are wall-clock (``time.perf_counter``) around ``sim.run`` only: scenario loading and
metrics are not included. The best of ``--repeat`` runs is reported (other processes on the
machine only ever make a run slower). The profiled run is slower than the timed one (cProfile
overhead); only its proportions are meaningful.

Usage (from the repository root)::

    PYTHONPATH=. python bench/bench_core.py            # full: ~2-3 min
    PYTHONPATH=. python bench/bench_core.py --quick    # shorter runs: ~30 s
"""

from __future__ import annotations

import argparse
import cProfile
import os
import platform
import pstats
import sys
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
    if _CONTENDED:
        print(f"\n * this process got only {100 * min(_CONTENDED):.0f}% of a CPU during that run "
              "(other load on the machine): its wall-clock figures are pessimistic; the CPU "
              "column is the time it actually ran.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
