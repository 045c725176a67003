"""A 1 Hz /diagnostics publisher: each node reports its health, rates and counters."""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from quad_control.ros import interface

OK, WARN, ERROR, STALE = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR,
                          DiagnosticStatus.STALE)


class Diagnostics:
    """Call ``set(level, message, **values)`` whenever; a timer publishes the latest at 1 Hz."""

    def __init__(self, node, period_s: float = 1.0, hardware_id: str = "quad"):
        self.node = node
        self.pub = node.create_publisher(DiagnosticArray, interface.DIAGNOSTICS,
                                         interface.TELEMETRY_QOS)
        self.name = f"{node.get_namespace().rstrip('/')}/{node.get_name()}"
        self.hardware_id = hardware_id
        self.level, self.message, self.values = OK, "starting", {}
        self.timer = node.create_timer(period_s, self.publish)

    def set(self, level, message, **values):
        self.level, self.message = level, message
        self.values.update(values)

    def publish(self):
        st = DiagnosticStatus(level=self.level, name=self.name, message=self.message,
                              hardware_id=self.hardware_id)
        st.values = [KeyValue(key=k, value=f"{v:.6g}" if isinstance(v, float) else str(v))
                     for k, v in sorted(self.values.items())]
        arr = DiagnosticArray()
        arr.header.stamp = self.node.get_clock().now().to_msg()
        arr.status = [st]
        self.pub.publish(arr)
