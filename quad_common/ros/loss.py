"""Count the messages a fixed-rate stream did not deliver, from the gaps in its stamps.

A stream stamped on a grid of ``period_ns`` (realtime odometry: the vehicle's tick times;
``wrench_cmd``: the odometry stamps it answers) that arrives with a gap of n periods has lost
n - 1 messages on the way — in the network, or because the sender skipped a tick. The nodes put
:meth:`StreamLoss.values` into their ``/diagnostics`` status (docs/interfaces.md, "Realtime
across hosts"). No ROS here: plain counting, tested in test/test_netns.py.
"""

from __future__ import annotations

import time
from collections import deque


class StreamLoss:
    """Received / missed counters of one stream, and the age of its last message."""

    def __init__(self, name: str, period_ns: int, warmup: int = 500):
        self.name = name
        self.period_ns = int(period_ns)
        self.warmup = int(warmup)  #: arrivals before the max gap counts (start-up: 1 s at 500 Hz)
        self.received = 0
        self.missed = 0
        self.last_stamp_ns = None
        self.last_wall = None
        self.max_gap_s = 0.0  #: largest wall-clock gap between two arrivals
        self._excused = deque(maxlen=10000)  # stamps never sent (:meth:`excuse`), ascending

    def excuse(self, stamp_ns: int):
        """The message stamped ``stamp_ns`` was never going to come (the vehicle skipped that
        tick, so there is no odometry to answer): a gap over it is not a loss."""
        self._excused.append(int(stamp_ns))

    def update(self, stamp_ns: int, wall_s: float | None = None):
        """One message stamped ``stamp_ns`` arrived (at monotonic ``wall_s``, default now).
        A stamp not newer than the last (a re-sent lockstep tick) is not counted."""
        now = time.monotonic() if wall_s is None else wall_s
        last = self.last_stamp_ns
        if last is not None and stamp_ns <= last:
            return
        if last is not None:
            # half a period of slack: stamps on a grid, a little jitter is not a loss
            gap = max(0, (stamp_ns - last + self.period_ns // 2) // self.period_ns - 1)
            ex = self._excused
            while ex and ex[0] <= last:
                ex.popleft()
            while ex and ex[0] < stamp_ns:
                ex.popleft()
                gap -= 1
            self.missed += max(0, gap)
            if self.received >= self.warmup:
                self.max_gap_s = max(self.max_gap_s, now - self.last_wall)
        self.received += 1
        self.last_stamp_ns = stamp_ns
        self.last_wall = now

    @property
    def loss_rate(self) -> float:
        total = self.received + self.missed
        return self.missed / total if total else 0.0

    def values(self, now_s: float | None = None) -> dict:
        """``<name>_received``, ``_missed``, ``_loss_rate``, ``_max_gap_ms`` (the largest
        wall-clock gap between arrivals, after the first ``warmup`` of them), ``_age_ms`` (since
        the last message; -1 before the first) for a diagnostics status."""
        now = time.monotonic() if now_s is None else now_s
        age = (now - self.last_wall) * 1e3 if self.last_wall is not None else -1.0
        n = self.name
        return {f"{n}_received": self.received, f"{n}_missed": self.missed,
                f"{n}_loss_rate": float(self.loss_rate), f"{n}_max_gap_ms": self.max_gap_s * 1e3,
                f"{n}_age_ms": float(age)}
