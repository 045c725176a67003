"""What the position and the attitude node share: the controller chosen by name from the
registry (quad_control.core.controllers) with its parameters declared from its Params, the time
mode, input validation with the failsafe, the counters /diagnostics reports, and the failsafe's
state transitions. Each node adds its inputs, its step and its outputs."""

from __future__ import annotations

from rclpy.node import Node

from quad_common.ros import diagnostics
from quad_common.ros.guard import InputGuard, RealTimePacer
from quad_common.ros.params import (
    declare_dataclass,
    declare_mode,
    declare_simple,
    validating_callback,
)
from quad_control.core import failsafe


class ControllerNode(Node):
    """Base of the controller nodes; ``registry`` maps controller names to laws."""

    NODE_NAME = ""
    KIND = ""  #: "position" or "attitude"

    def __init__(self, registry: dict, default: str, **node_kwargs):
        # node_kwargs (context, namespace, parameter_overrides): composition in one process
        super().__init__(self.NODE_NAME, **node_kwargs)
        name = declare_simple(self, "controller", default, doc=f"{self.KIND} controller",
                              choices=tuple(registry))
        self.law = registry[name]
        self.params = declare_dataclass(self, self.law.params_cls)
        self.mode = declare_mode(self)
        self.guard = InputGuard(self, failsafe=failsafe.FailsafeParams)
        self.fs = failsafe.FailsafeState()
        self.fs_steps = 0  # steps flown by the failsafe
        self.wait_since = None  # wall time the pending lockstep step began to wait for an input
        self.rate = diagnostics.RateMeter()
        self.pacer = RealTimePacer()
        self.rejected = 0
        self.saturated = 0
        self.steps = 0
        validating_callback(self, self.law.params_cls, "", lambda: self.params, self._set_params)

    def _set_params(self, p):
        self.params = p

    def _reject(self, what, why):
        self.rejected += 1
        self.guard.reject(what, why)

    def _transition(self, t_ns: int, healthy: bool, cause: str):
        """Step the failsafe state machine at ``t_ns``; log a change of its mode."""
        prev = self.fs
        self.fs = failsafe.update(prev, t_ns * 1e-9, healthy, cause, self.guard.failsafe)
        if self.fs.mode != prev.mode:
            log = self.get_logger()
            if self.fs.active and not prev.active:
                log.error(f"failsafe engaged at t={t_ns * 1e-9:.3f} s: {self.fs.cause}")
            else:
                log.warn(f"failsafe {prev.mode} -> {self.fs.mode} at t={t_ns * 1e-9:.3f} s")
