"""The Fast DDS profile the launcher gives the graph's processes (config/fastdds_local.xml):
writers heartbeat every 50 ms, so a reliable stream that lost samples is repaired within tens of
milliseconds, not after Fast DDS's default 3 s.

The loss is made the way a busy machine makes it: the reader's process is stopped (SIGSTOP) for
1 s while the writer sends at 1 kHz, so its shared-memory port (512 slots) overflows and samples
are dropped; a reliable reader then delivers nothing newer until the writer's next heartbeat
brings the repair. Measured on this machine, the latest message of four such stops came
1.36-3.70 s after it was sent with the 3 s heartbeat, 1.01 s with the 50 ms one (1 s of it the
stop). Not every stop overflows the port, so the control (the 3 s heartbeat) sometimes shows no
wait; such a pair is run again, at most ATTEMPTS times."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from quad_sitl.launch import graph
from quad_sitl.testing import private_domain_id, release_domain_id

pytestmark = [pytest.mark.graph, pytest.mark.wallclock]

HERE = Path(__file__).resolve().parent
SCRIPT = str(HERE / "stalled_reader.py")
STOP_S = 1.0
STOPS = 4
ATTEMPTS = 3

DEFAULT_HEARTBEAT = """<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"><profiles>
  <data_writer profile_name="dds_default" is_default_profile="true"><times>
    <heartbeatPeriod><sec>3</sec><nanosec>0</nanosec></heartbeatPeriod>
  </times></data_writer>
</profiles></dds>
"""


def _stalled_stream(env) -> dict:
    """Writer and reader in ``env``; the reader stopped for STOP_S mid-stream; what it got."""
    r = subprocess.Popen([sys.executable, SCRIPT, "read", "12"], env=env, stdout=subprocess.PIPE,
                         text=True)
    w = None
    try:
        assert r.stdout.readline().strip() == "READY"
        w = subprocess.Popen([sys.executable, SCRIPT, "write", "7"], env=env,
                             stdout=subprocess.PIPE, text=True)
        time.sleep(1.5)  # discovered, streaming
        for _ in range(STOPS):
            os.kill(r.pid, signal.SIGSTOP)
            time.sleep(STOP_S)
            os.kill(r.pid, signal.SIGCONT)
            time.sleep(0.5)
        out = json.loads(r.communicate(timeout=30)[0].strip().splitlines()[-1])
        sent = w.communicate(timeout=30)[0]
        assert sent.startswith("sent "), sent
        out["sent"] = int(sent.split()[1])
        return out
    finally:
        for p in (r, w):
            if p is not None and p.poll() is None:
                os.kill(p.pid, signal.SIGCONT)
                p.kill()
                p.wait()


def test_a_stalled_reader_is_repaired_within_a_heartbeat(tmp_path):
    slow_profile = tmp_path / "default_heartbeat.xml"
    slow_profile.write_text(DEFAULT_HEARTBEAT)
    d = private_domain_id()
    try:
        env = graph.child_env(d)
        env["PYTHONPATH"] = str(HERE.parent)
        assert env["FASTRTPS_DEFAULT_PROFILES_FILE"].endswith("config/fastdds_local.xml")
        for attempt in range(1, ATTEMPTS + 1):
            fast = _stalled_stream(env)
            slow = _stalled_stream({**env, "FASTRTPS_DEFAULT_PROFILES_FILE": str(slow_profile)})
            print(f"attempt {attempt}: 50 ms heartbeat: {fast}\n           3 s heartbeat: {slow}")
            # reliable: every message arrives, in order, before the reader ends (3 s after the
            # writer)
            assert fast["missing"] == 0 and fast["received"] == fast["sent"], fast
            # the stop itself delays the newest message by STOP_S; the repair adds one heartbeat
            assert fast["max_latency_s"] < STOP_S + 0.25, fast
            if _waited_for_a_repair(slow):
                break
    finally:
        release_domain_id(d)
    # the control: with Fast DDS's default a lost sample is repaired by the next heartbeat, 0-3 s
    # after the stop, or not before the reader ends. Not every stop overflows the port (measured:
    # some runs of four stops lose nothing), so a pair whose control lost nothing is flown again.
    # If this fails, no attempt's stops made a loss here, and the figures above prove nothing.
    assert _waited_for_a_repair(slow), slow


def _waited_for_a_repair(out: dict) -> bool:
    """Whether a stream's newest messages waited longer than the stop for a lost one's repair.
    With the 3 s heartbeat a lossy stop's repair comes under 0.35 s after it with a chance of
    0.35 / 3; four stops' worst is under it only if few of them lost anything."""
    return out["max_latency_s"] > STOP_S + 0.35 or out["received"] < out["sent"]


def test_a_profile_in_the_environment_is_kept(monkeypatch):
    monkeypatch.setenv("FASTRTPS_DEFAULT_PROFILES_FILE", "/somewhere/udp.xml")
    assert graph.child_env(5)["FASTRTPS_DEFAULT_PROFILES_FILE"] == "/somewhere/udp.xml"
    monkeypatch.delenv("FASTRTPS_DEFAULT_PROFILES_FILE")
    monkeypatch.setenv("FASTDDS_DEFAULT_PROFILES_FILE", "/somewhere/else.xml")
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" not in graph.child_env(5)
