"""Hang detection does not require the vehicle's /diagnostics (issue 13): a vehicle that never
reports is judged by the lockstep step timeout only; a node whose heartbeat stops still is."""

from __future__ import annotations

import subprocess
import time
from types import SimpleNamespace

from quad_sitl.launch import watchdog


def _proc(name, pid):
    return SimpleNamespace(spec=SimpleNamespace(name=name), pid=pid, tail=lambda: "")


def _mon(now, *, stalled_for=0.0, beats=()):
    return SimpleNamespace(first_clock_wall=now - 60.0, clock_wall=now - stalled_for,
                           clock_ns=12_340_000_000, heartbeats={n: (now - age, 0, "ok")
                                                                for n, age in beats})


def test_a_vehicle_without_diagnostics_is_not_hung_while_time_advances():
    now = time.monotonic()
    procs = [_proc("quad_sim_node", 1), _proc("asmc_position_node", 2)]
    mon = _mon(now, beats=[("asmc_position_node", 0.5)])
    assert watchdog.hung(mon, procs, lockstep=True, timeout_s=5.0) is None
    assert watchdog.hung(mon, procs, lockstep=False, timeout_s=5.0) is None


def test_a_silent_controller_is_named_before_a_vehicle_that_never_reported():
    victim = subprocess.Popen(["sleep", "30"])
    other = subprocess.Popen(["sleep", "30"])
    try:
        now = time.monotonic()
        procs = [_proc("quad_sim_node", other.pid), _proc("asmc_position_node", victim.pid)]
        mon = _mon(now, stalled_for=6.0, beats=[("asmc_position_node", 6.5)])
        why = watchdog.hung(mon, procs, lockstep=True, timeout_s=5.0)
        assert why and "asmc_position_node" in why and "step timeout" in why
        assert victim.wait(timeout=5) != 0  # SIGKILLed
        assert other.poll() is None
        # stalled, and only the vehicle (no heartbeat ever) is left to blame: it is named
        mon = _mon(time.monotonic(), stalled_for=6.0)
        why = watchdog.hung(mon, procs[:1], lockstep=True, timeout_s=5.0)
        assert "quad_sim_node" in why and "publishes no /diagnostics" in why
    finally:
        for p in (victim, other):
            if p.poll() is None:
                p.kill()
            p.wait()


def test_a_silent_heartbeat_while_lockstep_time_advances_is_the_listeners_delay():
    """CI saw a healthy ASMC killed as hung while a recording listener fell behind on
    /diagnostics: in lockstep every node answers every tick, so only a stall counts. In
    realtime nothing else says a node is alive: the same silence names it and kills it."""
    node = subprocess.Popen(["sleep", "30"])
    try:
        procs = [_proc("asmc_position_node", node.pid)]
        mon = _mon(time.monotonic(), beats=[("asmc_position_node", 12.0)])
        assert watchdog.hung(mon, procs, lockstep=True, timeout_s=5.0) is None
        time.sleep(0.2)
        assert node.poll() is None  # not killed
        why = watchdog.hung(mon, procs, lockstep=False, timeout_s=5.0)
        assert why and "asmc_position_node" in why and "no /diagnostics report for 12" in why
        assert "step timeout" not in why
        assert node.wait(timeout=5) != 0  # SIGKILLed
    finally:
        if node.poll() is None:
            node.kill()
        node.wait()
