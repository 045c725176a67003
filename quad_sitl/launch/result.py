"""What a flight through the graph returns, however the graph ran (processes or composed)."""

from __future__ import annotations

import sys
from dataclasses import dataclass, field

from quad_sitl import metrics
from quad_sitl.launch import monitor as monitor_mod


@dataclass
class RunResult:
    exit_code: int
    reason: str
    results: dict | None = None
    data: dict | None = None
    wall_s: float = 0.0
    sim_s: float = 0.0
    exit_codes: dict = field(default_factory=dict)
    counts: dict = field(default_factory=dict)
    workdir: str = ""
    event_times: list = field(default_factory=list)
    monitor: object = None  #: the listener, with every message received (``decoded(topic)``)
    realtime: dict | None = None  #: realtime mode: quad_sitl.launch.realtime_stats.compute
    fault_wall: float | None = None  #: time.monotonic() when a dead or hung node was noticed
    #: one line: which payload events the results took (the vehicle's reports) and from where
    events_source: str = ""
    #: outer ticks the results left out (a signal of the tick not received; a lockstep run
    #: should have none) and, per signal, at how many of them it was absent
    missing_ticks: int = 0
    lacking: dict = field(default_factory=dict)

    @property
    def real_time_factor(self):
        return self.sim_s / self.wall_s if self.wall_s > 0 else 0.0


def fill_results(res: RunResult, mon, namespace: str, sc, end_ns: int):
    """``res.data``, ``res.event_times`` and ``res.results`` (the table of ``quad-sitl sim``)
    from what the listener ``mon`` heard up to ``res.sim_s`` (lockstep runs)."""
    outer_ns = sc.rates.outer_ns
    lacking = {}
    data, missing = monitor_mod.build_trace(mon, namespace, outer_ns,
                                            min(end_ns, int(res.sim_s * 1e9) + 1), lacking)
    res.missing_ticks, res.lacking = missing, lacking
    # the payload events the vehicle reported (payload/event), not the scenario's schedule: a
    # vehicle that made no release at 30 s reported none, and the window is not cut there
    evs = [t for t in monitor_mod.event_times(mon, namespace, []) if t < res.sim_s]
    scheduled = [e.t_s for e in sc.events if e.t_s < res.sim_s]
    listed = lambda ts: ", ".join(f"{t:g}" for t in ts) + " s"  # noqa: E731
    res.events_source = (
        (f"payload events: {listed(evs)}, as the vehicle reported them on payload/event"
         if evs else "payload events: none reported by the vehicle on payload/event")
        + ("" if evs == scheduled else
           f" (the scenario's schedule, {listed(scheduled) if scheduled else 'none'}, is not "
           "used)"))
    if len(data["t_s"]):
        res.results = metrics.compute_for(data, evs, sc.metrics,
                                          real_time_factor=res.real_time_factor)
    res.data, res.event_times = data, evs


def print_end(res: RunResult) -> bool:
    """How the run ended, one line (stderr when it failed); True when it succeeded."""
    if res.exit_code != 0:
        print(f"quad-sitl run: {res.reason}", file=sys.stderr)
        return False
    if res.missing_ticks:
        print(f"quad-sitl run: warning: the results leave out {res.missing_ticks} outer ticks "
              "whose signals the listener did not all receive (absent: " + ", ".join(
                  f"{k} {n}" for k, n in sorted(res.lacking.items())) + ")", file=sys.stderr)
    print(f"{res.reason}: {res.sim_s:.1f} s simulated in {res.wall_s:.1f} s "
          f"({res.real_time_factor:.1f}x real time); node exit codes {res.exit_codes}")
    return True
