"""Hang detection for a running graph: which node is alive but not responding.

In realtime mode a node is hung when its /diagnostics heartbeat (wall clock) has been silent
for ``timeout_s`` (a node that never reported, e.g. a vehicle without /diagnostics, has no
heartbeat to lose). In lockstep a node is hung when simulation time has not advanced for that
long (the step timeout) -- then the hung node is the one whose heartbeat is oldest, or the one
the kernel reports stopped. While lockstep time advances no node of the graph is hung: each one
answers every tick (the vehicle waits for the ADRC's wrench, the ADRC for the ASMC's setpoint,
the ASMC for the trajectory's reference), so a heartbeat the listener has not heard is the
listener's delay (a busy recorder), not the node's. A hung node cannot act on SIGINT/SIGTERM:
:func:`hung` SIGKILLs it.
"""

from __future__ import annotations

import os
import signal
import time

_KERNEL_STATES = {"T": "stopped", "t": "stopped (traced)", "D": "in uninterruptible sleep",
                  "R": "running", "S": "sleeping"}


def proc_state(pid) -> str:
    """The kernel's one-letter state of a process (R, S, D, T, Z...), '' if unknown."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return ""


def hung(mon, procs, *, lockstep: bool, timeout_s: float) -> str | None:
    """The reason a node of ``procs`` (quad_sitl.launch.graph.NodeProcess) counts as hung, that
    node SIGKILLed, after what the listener ``mon`` (quad_sitl.launch.monitor.Monitor) heard;
    None when none is."""
    now = time.monotonic()
    if mon is None or mon.first_clock_wall is None:
        return None  # not started yet: the start timeouts apply
    stalled = lockstep and mon.clock_wall is not None and now - mon.clock_wall > timeout_s
    if lockstep and not stalled:
        return None  # every node answered the latest tick (module docstring)
    ages = []
    for p in procs:
        beat = mon.heartbeats.get(p.spec.name)
        # a node that has never reported (a vehicle need not publish /diagnostics: it is not in
        # the contract's required part) is judged by the lockstep step timeout only
        if beat is None and not stalled:
            continue
        ages.append((now - (beat[0] if beat else mon.clock_wall), p, proc_state(p.pid),
                     beat is not None))
    # a runnable process (R) in realtime is most likely starved of CPU by a loaded machine, not
    # hung: it gets twice the time
    suspects = [s for s in ages if s[0] > timeout_s
                * (2.0 if s[2] == "R" and not stalled else 1.0)]
    if stalled and not suspects:
        suspects = [s for s in ages if s[2] == "T"]
    if not suspects and not stalled:
        return None
    if not suspects:
        return (f"lockstep step timeout: simulation time stuck at "
                f"t={mon.clock_ns * 1e-9:.3f} s for {now - mon.clock_wall:.1f} s, and every "
                "node still reports on /diagnostics (no node identified as hung)")
    # a stopped process first, then one whose heartbeat went silent, then one that never had
    age, p, state, beat = max(suspects, key=lambda s: (s[2] == "T", s[3], s[0]))
    what = (f"lockstep step timeout: simulation time stuck at t={mon.clock_ns * 1e-9:.3f} s "
            f"for {now - mon.clock_wall:.1f} s; " if stalled else "")
    kstate = _KERNEL_STATES.get(state, state or "unknown")
    try:
        os.kill(p.pid, signal.SIGKILL)  # it cannot act on SIGINT/SIGTERM
    except ProcessLookupError:
        pass
    silent = (f"no /diagnostics report for {age:.1f} s" if beat
              else "it publishes no /diagnostics")
    return (f"{what}node {p.spec.name} (pid {p.pid}) is not responding (hung): {silent}, "
            f"process {kstate}; killed. "
            f"Its last output:\n{p.tail()}")
