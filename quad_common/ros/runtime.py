"""The Jazzy node main() skeleton shared by every node of the stack.

``rclpy.init()`` (returns None on Jazzy), build the node, spin it on the EventsExecutor from
rclpy.experimental (about 2x faster than SingleThreadedExecutor here; the latter is the fallback),
leave on Ctrl-C / SIGTERM / external shutdown, destroy the node, ``try_shutdown``. SIGINT and
SIGTERM are this module's (:func:`stop_on_signals`), not rclpy's: rclpy's handler shuts the context
down and then raises KeyboardInterrupt inside whichever callback runs, which logs a FATAL on every
normal stop and, on a loaded machine, left nodes hung until the launcher's SIGKILL. A bad parameter
(:class:`ParamError`) prints one line naming it and exits 2; a node that must stop (a lockstep step
timeout, say) raises :class:`NodeExit` with its exit code.
"""

from __future__ import annotations

import faulthandler
import os
import signal
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from quad_common.params import ParamError
from quad_common.ros.params import unknown_parameters


class NodeExit(Exception):
    """Raised inside a callback to end the node with ``code`` after logging ``message``."""

    def __init__(self, code: int, message: str):
        super().__init__(message)
        self.code = code


def publish_if_heard(pub, data):
    """Publish ``data`` (a message or CDR bytes) on a *volatile telemetry* topic only if a
    subscriber is matched. For a volatile writer that is the same thing (a reader that matches
    later never gets what was published before), and the matched-reader count costs ~1 us where
    a publication costs 12-40 us on the lockstep critical path (docs/performance.md)."""
    if pub.get_subscription_count():
        pub.publish(data)


def make_executor(context=None):
    """The EventsExecutor (default), or SingleThreadedExecutor with QUAD_EXECUTOR=single.

    Measured here: a process-to-process Odometry/Wrench round trip takes ~440 us with the
    EventsExecutor and ~960 us with the SingleThreadedExecutor. The EventsExecutor's ``spin()``
    hangs in these wheels (timers never fire); :func:`spin` therefore loops on ``spin_once``.
    """
    if os.environ.get("QUAD_EXECUTOR", "events") == "events":
        try:
            from rclpy.experimental import EventsExecutor

            return EventsExecutor(context=context)
        except Exception:  # noqa: BLE001 - older rclpy: use the standard one
            pass
    return SingleThreadedExecutor(context=context)


def spin(executor, context, stop=None):
    """Spin until the context shuts down (or ``stop()`` is true), via ``spin_once``."""
    while context.ok() and not (stop is not None and stop()):
        try:
            executor.spin_once(timeout_sec=0.1)
        except RuntimeError:
            # the EventsExecutor of these wheels can raise "Unable to convert call argument
            # '0' to Python object" for a timer event that races the context's shutdown
            # (seen once on SIGINT, with steady-clock timers): a stop, not a failure
            deadline = time.monotonic() + 0.5  # the shutdown may still be on its way
            while context.ok() and time.monotonic() < deadline:
                time.sleep(0.01)
            if context.ok():
                raise
            break


def guard_time_source(node):
    """Put a check in front of rclpy's own ``/clock`` reader (the TimeSource behind
    ``use_sim_time``): a Clock message that rclpy's ``Time`` refuses (negative seconds, as a
    garbage buffer decodes) raised inside the executor and killed every sim-time node of the
    graph. Refused messages are counted and logged like any other rejected input (the node's
    ``guard``, :class:`quad_common.ros.guard.InputGuard`, if it has one). rclpy has no public
    hook for this; the TimeSource looks ``clock_callback`` up when it subscribes, so setting it
    on the instance and re-subscribing covers ``use_sim_time`` given now or set later."""
    ts = getattr(node, "_time_source", None)
    if ts is None or not hasattr(ts, "clock_callback"):
        return
    accept = ts.clock_callback
    guard = getattr(node, "guard", None)

    def checked(msg):
        sec, nsec = msg.clock.sec, msg.clock.nanosec
        if sec < 0 or not 0 <= nsec < 10**9:
            reason = f"Clock {sec} s {nsec} ns is not a time (seconds >= 0, 0 <= ns < 1e9)"
            if guard is not None:
                guard.reject("/clock (time source)", reason)
            else:
                node.get_logger().warn(f"/clock rejected: {reason}", throttle_duration_sec=1.0)
            return
        accept(msg)

    ts.clock_callback = checked
    if getattr(ts, "_clock_sub", None) is not None:  # use_sim_time was given: subscribed already
        node.destroy_subscription(ts._clock_sub)
        ts._clock_sub = None
        ts._subscribe_to_clock_topic()


def stop_on_signals(signals=(signal.SIGINT, signal.SIGTERM)) -> list:
    """Handle ``signals`` by noting them in the returned list (nothing raised, nothing logged);
    :func:`spin` with ``stop=lambda: bool(that list)`` then leaves between two callbacks."""
    caught: list = []
    for sig in signals:
        signal.signal(sig, lambda signum, _frame: caught.append(signum))
    return caught


def run(node_cls, args=None, name=None) -> int:
    """Build and spin one node; return the process exit code."""
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    # `kill -USR1 PID` writes every thread's Python stack to the node's log (stderr): what a
    # stuck node is doing, without stopping it
    faulthandler.register(signal.SIGUSR1, all_threads=True, chain=False)
    caught = stop_on_signals()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    label = name or getattr(node_cls, "NODE_NAME", node_cls.__name__)
    try:
        node = node_cls()
    except ParamError as exc:
        print(f"{label}: error: parameter {exc}", file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        return 2
    guard_time_source(node)
    unknown = unknown_parameters(node)
    if unknown:
        print(f"{label}: error: {unknown}", file=sys.stderr, flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
        return 2
    code = 0
    executor = make_executor()
    executor.add_node(node)
    try:
        spin(executor, node.context, stop=lambda: bool(caught))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except NodeExit as exc:
        print(f"{label}: {exc}", file=sys.stderr, flush=True)
        code = exc.code
    finally:
        # stopping already: a second SIGINT, or the launcher's SIGTERM while the teardown below
        # runs slowly on a loaded machine, must not kill it half way (Python's finalization
        # would also put the default, fatal, handlers back; SIG_IGN it leaves alone)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
        try:
            node.on_shutdown()
        except AttributeError:
            pass
        try:
            executor.shutdown()
        except Exception:  # noqa: BLE001
            pass
        node.destroy_node()
        rclpy.try_shutdown()
    return code


def main_for(node_cls):
    """A console-script entry point for ``node_cls``."""

    def main(args=None):
        sys.exit(run(node_cls, args))

    return main
