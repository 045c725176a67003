"""A 1 Hz /diagnostics publisher: each node reports its health, rates and counters.

The timer runs on the steady (wall) clock, not on the node's ROS clock: in lockstep, simulation
time stands still while the graph waits (a hung node, a silent input), and that is exactly when
the report matters. The array's stamp is the node's clock (sim time in lockstep). With
``collect=fn`` the values are computed at each publication: ``fn() -> (level, message, values)``.
The launcher also uses the reports as a heartbeat (quad_sitl.launch.run: a node silent on
/diagnostics for ``hang_timeout_s`` is named as hung).
"""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType

from quad_common.ros import interface

OK, WARN, ERROR, STALE = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR,
                          DiagnosticStatus.STALE)


class Diagnostics:
    """Call ``set(level, message, **values)`` whenever; a timer publishes the latest at 1 Hz."""

    def __init__(self, node, period_s: float = 1.0, hardware_id: str = "quad", collect=None):
        self.node = node
        self.pub = node.create_publisher(DiagnosticArray, interface.DIAGNOSTICS,
                                         interface.TELEMETRY_QOS)
        self.name = f"{node.get_namespace().rstrip('/')}/{node.get_name()}"
        self.hardware_id = hardware_id
        self.level, self.message, self.values = OK, "starting", {}
        self.collect = collect
        self.published = 0
        self.timer = node.create_timer(period_s, self.publish,
                                       clock=Clock(clock_type=ClockType.STEADY_TIME))

    def set(self, level, message, **values):
        self.level, self.message = level, message
        self.values.update(values)

    def publish(self):
        if self.collect is not None:
            try:
                level, message, values = self.collect()
                self.set(level, message, **values)
            except Exception as exc:  # noqa: BLE001 - a report must never take the node down
                self.set(ERROR, f"diagnostics failed: {exc}")
        self.published += 1
        st = DiagnosticStatus(level=self.level, name=self.name, message=self.message,
                              hardware_id=self.hardware_id)
        st.values = [KeyValue(key=k, value=f"{v:.6g}" if isinstance(v, float) else str(v))
                     for k, v in sorted(self.values.items())]
        arr = DiagnosticArray()
        arr.header.stamp = self.node.get_clock().now().to_msg()
        arr.status = [st]
        self.pub.publish(arr)


class RateMeter:
    """Steps per second between two diagnostics reports, in node time and in wall time."""

    def __init__(self):
        self.last = None  # (steps, node_ns, wall_s)

    def values(self, steps: int, node_ns: int) -> dict:
        wall = time.monotonic()
        out = {"loop_rate_hz": 0.0, "loop_rate_wall_hz": 0.0}
        if self.last is not None:
            n0, t0, w0 = self.last
            if node_ns > t0:
                out["loop_rate_hz"] = (steps - n0) / ((node_ns - t0) * 1e-9)
            if wall > w0:
                out["loop_rate_wall_hz"] = (steps - n0) / (wall - w0)
        self.last = (steps, node_ns, wall)
        return out
