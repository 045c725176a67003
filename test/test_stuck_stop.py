"""A node that ignores SIGINT and SIGTERM at the launcher's stop is SIGKILLed; before that, one of
ours (``python -m`` a module) gets SIGUSR1, on which quad_common.ros.runtime registers
faulthandler, so its log keeps every thread's stack: where it was stuck. Another program (a
vehicle's own executable, ``argv``) does not: SIGUSR1 would end it."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from quad_sitl.launch.graph import Graph
from quad_sitl.launch.specs import NodeSpec

STUCK = """
import faulthandler, signal, sys, time
faulthandler.register(signal.SIGUSR1, all_threads=True, chain=False)
for s in (signal.SIGINT, signal.SIGTERM):
    signal.signal(s, signal.SIG_IGN)
print("READY", flush=True)

def stuck_in_this_function():
    while True:
        time.sleep(0.02)

stuck_in_this_function()
"""

IGNORES = """
import signal, time
for s in (signal.SIGINT, signal.SIGTERM):
    signal.signal(s, signal.SIG_IGN)
print("READY", flush=True)
while True:
    time.sleep(0.02)
"""


def _ready(log: Path, timeout_s=20.0):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if log.exists() and "READY" in log.read_text(errors="replace"):
            return
        time.sleep(0.05)
    raise AssertionError(f"{log.name} never got ready: {log.read_text(errors='replace')!r}")


def test_a_node_stuck_at_stop_leaves_its_stack_in_its_log_and_is_killed(tmp_path):
    (tmp_path / "stuck_node.py").write_text(STUCK)
    (tmp_path / "ignores.py").write_text(IGNORES)
    root = str(Path(__file__).resolve().parents[1])
    g = Graph([NodeSpec("stuck", "stuck_node"),
               NodeSpec("foreign", "-", argv=[sys.executable, str(tmp_path / "ignores.py")])],
              workdir=tmp_path / "run", env={"PYTHONPATH": f"{tmp_path}{os.pathsep}{root}"})
    try:
        g.start()
        for name in ("stuck", "foreign"):
            _ready(g.by_name(name).log_path)
        codes = g.stop(timeout_s=0.3)
    finally:
        g.stop(timeout_s=0.3)
        g.close()
    assert codes == {"stuck": -9, "foreign": -9}, codes
    assert sorted(g.stuck_at_stop) == ["foreign", "stuck"]
    stuck_log = g.by_name("stuck").log_path.read_text(errors="replace")
    assert "stuck_in_this_function" in stuck_log, stuck_log
    assert "Thread" not in g.by_name("foreign").log_path.read_text(errors="replace")
