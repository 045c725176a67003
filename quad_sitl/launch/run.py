"""``quad-sitl run``: the paper scenario (or any) through the four-process graph.

Starts the graph (quad_sitl.launch.graph), listens to every topic (quad_sitl.launch.monitor),
shows progress (sim time, real-time factor), stops everything when the scenario ends or on
Ctrl-C / SIGTERM (exit 0), and when a node dies stops the rest and exits 1 naming the node and the
tail of its output. A node that hangs (alive but not responding: in realtime no /diagnostics
report for ``hang_timeout_s`` of wall time, in lockstep simulation time stuck that long -- the
step timeout; quad_sitl.launch.watchdog) is named, killed (SIGKILL: it cannot handle a signal) and
handled the same way. Ends with the results table and ``--json`` computed from what the topics
carried, with the same keys as ``quad-sitl sim`` -- except after a stop by SIGINT/SIGTERM, which
ends at once (nodes stopped in under a second, bag finalised; ``quad-sitl report BAG`` builds the
table from the bag).

``--record [DIR]`` also writes every message the listener receives to a rosbag2 MCAP bag folder
(quad_sitl.bagtools.record; default ``bags/<scenario>-<YYYYmmdd-HHMMSS>``), finalises it however
the run ends, and writes the bag's report into ``DIR/report`` (docs/bags.md).
"""

from __future__ import annotations

import dataclasses
import json
import queue
import signal
import sys
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import rclpy
from rclpy.signals import SignalHandlerOptions

from quad_common.params import ParamError
from quad_common.ros import contract, interface
from quad_common.ros.convert import stamp_or_none
from quad_common.ros.runtime import make_executor, spin
from quad_control.core import controllers
from quad_sitl import scenario as scenario_mod
from quad_sitl.bag import BagError
from quad_sitl.bagtools import record as rec
from quad_sitl.bagtools import report
from quad_sitl.launch import graph as graph_mod
from quad_sitl.launch import monitor as monitor_mod
from quad_sitl.launch import realtime_stats, sched, vehicles, watchdog
from quad_sitl.launch.graph import domain_from_env
from quad_sitl.launch.result import RunResult, fill_results, print_end
from quad_sitl.launch.specs import NodeSpec, derived_scenario, node_specs, select_nodes
from quad_sitl.progress import progress_printer
from quad_sitl.results import write_outputs

__all__ = ["GraphDied", "RunOptions", "RunResult", "Runner", "VehicleRefused", "main_run"]


#: stamped topics the results table is built from (their last tick must be in before stopping)
_RESULT_TOPICS = (interface.GROUND_TRUTH, interface.REFERENCE, interface.ATTITUDE_SETPOINT,
                  interface.THRUST_SETPOINT, interface.WRENCH_APPLIED, interface.INERTIA_ESTIMATE,
                  interface.PAYLOAD_INERTIA, interface.ESO_DISTURBANCE,
                  interface.SLIDING_SURFACE, interface.FORCE_DISTURBANCE_ESTIMATE)


#: what only the attitude controller publishes (none of it with an attitude-level vehicle)
_ADRC_TOPICS = (interface.WRENCH_CMD, interface.ESO_DISTURBANCE, interface.RATE_SETPOINT)


class GraphDied(RuntimeError):
    """A node of the graph exited while a caller was waiting on it, or the graph did not start
    (the first line of the message says what; the rest is the node's last output)."""


class VehicleRefused(GraphDied):
    """The vehicle breaks the contract (quad_common.ros.contract): refused before the flight."""


@dataclass(frozen=True)
class RunOptions:
    """How a :class:`Runner` flies its scenario (the defaults are those of ``quad-sitl run``).

    ``listen_all``: the listener also takes the 500 Hz streams (odom, wrench_cmd); default (None):
    only when recording (a sink) and in realtime (its stream-gap table needs them). Off, the
    results are the same (they come from ``ground_truth/odom`` and ``wrench_applied``) and the
    graph runs faster. ``plots``: a results-only listener also takes what only the plots use
    (interface.PLOT_ONLY: sliding surface, disturbance estimates); without it those trace columns
    are NaN.
    """

    namespace: str = "/quad"
    domain_id: int | None = None  #: None: one no other graph here holds (domains)
    mode: str = "lockstep"  #: lockstep or realtime
    duration_s: float | None = None  #: None: the scenario's
    workdir: str | None = None  #: where params.yaml and the node logs go (None: a new tmp dir)
    vehicle: str | NodeSpec | None = None  #: a ``--vehicle`` name or a spec (None: our sim)
    #: ``--vehicle-accepts``: the vehicle's command interface, ``wrench`` or ``attitude``
    #: (None: what a built-in declares, else wrench; quad_sitl.launch.vehicles)
    vehicle_accepts: str | None = None
    nodes: str = "all"  #: the part of the graph this host runs (specs.select_nodes)
    listen_all: bool | None = None
    plots: bool = False
    node_params: Mapping | None = None  #: per node, parameters over the scenario's
    #: scenario overrides (a mapping merged over the file, e.g. ``{"controller": "se3/se3"}``):
    #: written as ``<workdir>/scenario.yaml`` with ``base:`` the file, which every node reads
    scenario_overrides: Mapping | None = None
    step_timeout_s: float = 10.0  #: the vehicle's lockstep step timeout
    start_timeout_s: float = 60.0  #: wall time for every publisher to match and /clock to start
    hang_timeout_s: float = 5.0  #: wall time a node may be silent (quad_sitl.launch.watchdog)
    #: the listener keeps every message it hears (``monitor.msgs``; tests read them). None:
    #: in lockstep (the results are built from them), not in realtime, where only what the
    #: realtime table needs is kept as they arrive (realtime_stats.Accumulator: a flight of
    #: any length in bounded memory; a recorder still gets every message)
    keep_messages: bool | None = None


class Runner:
    """One run of a scenario through the node graph; ``run()`` returns a :class:`RunResult`.

    The pieces (``graph``, ``monitor``) are attributes so that tests and tools can reach them.
    ``progress(sim_s, wall_s)`` is called while it flies; ``sink`` (a recorder's) is handed
    every message the listener receives.
    """

    def __init__(self, scenario_name=None, options: RunOptions | None = None, *, progress=None,
                 sink=None):
        opts = options or RunOptions()
        self.options = opts
        mode, listen_all = opts.mode, opts.listen_all
        self.plots = bool(opts.plots)
        self.listen_all = True if listen_all is None and mode != "lockstep" else listen_all
        self.scenario_path = str(scenario_mod.resolve(scenario_name).resolve())
        self.workdir = opts.workdir
        if opts.scenario_overrides:
            self.scenario_path, self.workdir = derived_scenario(
                self.scenario_path, opts.scenario_overrides, self.workdir)
        self.sc = scenario_mod.load(self.scenario_path)
        self.namespace = "/" + opts.namespace.strip("/")
        self.mode = mode
        self.duration_s = float(opts.duration_s or self.sc.duration_s)
        self.progress = progress
        self.start_timeout_s = opts.start_timeout_s
        vehicle = opts.vehicle
        if vehicle is None or isinstance(vehicle, str):  # a --vehicle name (None: our sim)
            vehicle = vehicles.resolve(vehicle, opts.vehicle_accepts)
        elif opts.vehicle_accepts is not None:
            vehicle.accepts = opts.vehicle_accepts
        #: an attitude-level vehicle: no attitude controller runs, the ASMC commands it
        self.attitude_level = vehicles.is_attitude_level(vehicle)
        #: vehicle-side topics not waited for at start (a bridge may not publish them)
        # the scenario's flags that make a row of the contract required (a controller waits)
        self.contract_flags = contract.scenario_flags(
            use_applied_torque=bool(controllers.attitude_law(self.sc.controller.attitude)
                                    .uses_applied_torque(self.sc.attitude_params)),
            feedforward_payload=bool(self.sc.feedforward_payload),
            accepts=vehicle.accepts)
        self.vehicle_optional = tuple(interface.resolve(self.namespace, n) for n in
                                      vehicles.optional_topics(vehicle, mode,
                                                               self.contract_flags))
        self.vehicle_ours = vehicles.is_ours(vehicle)
        if self.vehicle_optional and self.listen_all is None:
            self.listen_all = True  # no ground_truth/odom from a bridge: results from odom
        # listeners on odom: ASMC, ADRC (and the monitor when it records, not waited for); on
        # /clock: trajectory_node's own subscription, the monitor's (its gate, subscribed last:
        # Monitor.open_gate) and the sim-time TimeSource of each of the three controller nodes
        # (an attitude-level vehicle: no ADRC, one listener less on each)
        n_adrc = 0 if self.attitude_level else 1
        specs = node_specs(self.sc, self.scenario_path, mode, self.duration_s,
                           expected_odom_subscribers=1 + n_adrc,
                           expected_clock_subscribers=4 + n_adrc if mode == "lockstep" else 0,
                           step_timeout_s=opts.step_timeout_s, vehicle=vehicle)
        # --nodes: this host's part of the graph; the listener still hears every topic
        self.nodes = opts.nodes
        specs = select_nodes(specs, opts.nodes)
        for spec in specs:  # per-node parameter overrides, e.g. {"adrc_attitude_node": {...}}
            spec.params.update((opts.node_params or {}).get(spec.name, {}))
        self.hang_timeout_s = float(opts.hang_timeout_s)
        self.graph = graph_mod.Graph(specs, namespace=self.namespace, domain_id=opts.domain_id,
                                     workdir=self.workdir)
        self.sink = sink
        #: what the listener hears but does not wait for: with a recorder, the visualization
        #: topics (/tf, paths, markers) when tf2_msgs is built (rec.optional_topics)
        self.optional_topics = ()
        #: called with the final sim time (ns) instead of the fixed 0.2 s wait for the last
        #: telemetry when set (``--record``: until the recorder has every topic's final tick)
        self.settle = None
        self.monitor = None
        keep = opts.keep_messages
        self.keep_messages = mode == "lockstep" if keep is None else bool(keep)
        #: realtime: the realtime table's data, kept as messages arrive (not kept_messages)
        self.realtime_acc = None
        self._stop = threading.Event()
        self._stop_reason = None

    def request_stop(self, reason="stopped"):
        self._stop_reason = reason
        self._stop.set()

    def __enter__(self):
        """Bring up the listener (private rclpy context) and the graph."""
        self._ctx = rclpy.context.Context()
        rclpy.init(context=self._ctx, domain_id=self.graph.domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        sink = self.sink
        if self.mode == "realtime" and not self.keep_messages:
            self.realtime_acc = acc = realtime_stats.Accumulator(self.namespace,
                                                                 self._realtime_streams())
            sink = acc.add if self.sink is None else _tee(self.sink, acc.add)
        self.monitor = monitor_mod.Monitor(self.namespace, topics=interface.topics(self.mode),
                                           store=self.keep_messages, sink=sink,
                                           context=self._ctx,
                                           high_rate=self.listen_all, plots=self.plots,
                                           optional_topics=self.optional_topics,
                                           sim_time_topics=monitor_mod.SIM_TIME_TOPICS
                                           if self.mode == "lockstep" else ())
        self._executor = make_executor(context=self._ctx)
        self._executor.add_node(self.monitor)
        self._done = threading.Event()
        self._calls = queue.SimpleQueue()  # run in the spinning thread between spin_once calls
        # The listener must keep up with the real-time-priority nodes (sched.RT_NODES): its
        # spinning thread (only that thread) gets their real-time priority (below it, it starves
        # while they ping-pong on both cores).
        # (not when the graph is pinned: then nothing runs real-time, graph.Graph.start)
        prio = sched.rt_priority(sched.RT_NODES[0]) \
            if self.mode == "lockstep" and not self.graph.will_pin() else 0
        self._spinner = threading.Thread(target=_spin, args=(self._executor, self._ctx,
                                                             self._done, self._calls, prio),
                                         daemon=True)
        self._spinner.start()
        self.graph.start()
        self._t_start = time.monotonic()
        # The listener must hear every publisher before the simulator starts (volatile topics:
        # what is published before a match is lost to that reader).
        optional = (interface.DIAGNOSTICS,) + ((interface.CLOCK,) if self.mode != "lockstep"
                                                else ()) + self.vehicle_optional
        if self.attitude_level:  # no attitude controller: nobody publishes its topics
            optional += tuple(interface.resolve(self.namespace, t) for t in _ADRC_TOPICS)
        try:
            # a stop asked for meanwhile (SIGINT/SIGTERM) ends the wait: _watch stops at once
            ok = self.wait_until(lambda: self._stop.is_set() or self._started_up(optional),
                                 self.start_timeout_s)
        except GraphDied:
            self.__exit__(None, None, None)
            raise
        if not ok:
            why, refused = self._start_failure(optional)  # before the listener goes
            self.__exit__(None, None, None)
            raise (VehicleRefused if refused else GraphDied)(why)
        self._calls.put(self.monitor.open_gate)
        if self.mode == "realtime":
            # realtime: the flight's duration counts from here, when every topic is matched
            # (discovery across a lossy link can take seconds; docs/interfaces.md)
            self._t_start = time.monotonic()
        return self

    def _contract_problems(self, present_only: bool) -> list:
        """What the vehicle's endpoints break of the contract (quad_common.ros.contract), as
        the listener sees them; ``present_only``: only the wrong ones, not the missing ones
        (they may still come: discovery takes its time)."""
        out = []
        for it in contract.VEHICLE:
            eps = contract.vehicle_endpoints(self.monitor, it, self.namespace,
                                             vehicles.VEHICLE_NODE)
            if eps or not present_only:
                out += contract.problems(it, self.mode, eps, self.contract_flags)
        return out

    def _started_up(self, optional) -> bool:
        """Every publisher matched and the vehicle takes what it must; raises VehicleRefused
        at once when a vehicle endpoint has the wrong type or QoS."""
        def refuse_if_wrong():
            bad = self._contract_problems(present_only=True)
            if bad:
                raise VehicleRefused("; ".join(bad))

        now = time.monotonic()
        if now - getattr(self, "_last_contract_check", 0.0) >= 0.25:
            self._last_contract_check = now
            refuse_if_wrong()
        if self.monitor.unmatched(optional):
            return False
        for it in contract.required(self.mode, contract.ACCEPTS, self.contract_flags):
            if not contract.vehicle_endpoints(self.monitor, it, self.namespace,
                                              vehicles.VEHICLE_NODE):
                return False
        refuse_if_wrong()  # every endpoint is there now: judged once more before the start
        return True

    def _start_failure(self, optional) -> tuple[str, bool]:
        """One line: what is missing after the start timeout, contract items first; and
        whether the vehicle broke the contract."""
        bad = self._contract_problems(present_only=False)
        mine = {interface.resolve(self.namespace, it.name) for it in contract.VEHICLE}
        rest = [t for t in self.monitor.unmatched(optional) if t not in mine]
        parts = bad + ([f"no publisher of {', '.join(rest)}"] if rest else [])
        return (f"after {self.start_timeout_s:g} s: "
                + "; ".join(parts or ["publishers not matched"])), bool(bad)

    def __exit__(self, *exc):
        """Stop every process by PID, then the listener."""
        self.graph.stop()
        self._done.set()
        self._spinner.join(timeout=2.0)
        self.monitor.destroy_node()
        # the executor lets go of the shared-memory ports it listened on (a killed node's
        # files can then be removed by graph.close; the participant's segments stay mapped
        # until the process ends, quad_sitl.launch.shm)
        self._executor.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown(context=self._ctx)
        self.graph.close()  # the domain id goes back once the listener has left it too

    def wait_until(self, predicate, timeout_s: float, poll_s: float = 0.02) -> bool:
        """Poll ``predicate()`` until true (True) or ``timeout_s`` passes (False); raises
        GraphDied if a node exits meanwhile."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            dead = self.graph.dead()
            if dead:
                p, rc = dead[0]
                tail = p.tail()
                last = next((ln.strip() for ln in reversed(tail.splitlines()) if ln.strip()),
                            "no output")
                raise GraphDied(f"node {p.spec.name} exited with code {rc}: {last}\n{tail}")
            if predicate():
                return True
            time.sleep(poll_s)
        return False

    def run(self) -> RunResult:
        """Fly the scenario to its end (or a stop request, or a node's death)."""
        with self:
            return self._watch()

    def _watch(self) -> RunResult:
        mon, g = self.monitor, self.graph
        end_ns = int(round(self.duration_s * 1e9))
        t_start = self._t_start
        last_prog = 0.0
        reason, code = "finished", 0
        fault_wall = None
        while True:
            time.sleep(0.02)
            dead = g.dead()
            if dead:
                fault_wall = time.monotonic()
                p, rc = dead[0]
                reason = (f"node {p.spec.name} (pid {p.pid}) exited with code {rc}; "
                          f"its last output:\n{p.tail()}")
                code = 1
                break
            hung = watchdog.hung(mon, g.procs, lockstep=self.mode == "lockstep",
                                 timeout_s=self.hang_timeout_s)
            if hung:
                fault_wall = time.monotonic()
                reason, code = hung, 1
                break
            if self._stop.is_set():
                reason, code = self._stop_reason or "stopped", 0
                break
            if mon.clock_ns >= end_ns and self.mode == "lockstep":
                break
            if self.mode == "realtime" and time.monotonic() - t_start >= self.duration_s:
                break
            if (self.mode == "lockstep" and mon.first_clock_wall is None
                    and time.monotonic() - t_start > self.start_timeout_s):
                bad = self._contract_problems(present_only=False)
                reason, code = (f"no /clock after {self.start_timeout_s:g} s: graph did not "
                                "start" + ("; the vehicle: " + "; ".join(bad) if bad else "")), 1
                break
            now = time.monotonic()
            if self.progress is not None and now - last_prog > 0.5:
                last_prog = now
                self.progress(max(mon.clock_ns, 0) * 1e-9, self._wall(t_start))
        sim_s = max(mon.clock_ns, 0) * 1e-9 if self.mode == "lockstep" else self.duration_s
        wall = self._wall(t_start)
        if self.progress is not None:
            self.progress(sim_s, wall)
        if self.settle is not None and code == 0 and not self._stop.is_set():
            self.settle(mon.clock_ns)
        elif code == 0 and self.mode == "lockstep" and not self._stop.is_set():
            self._settle_listener(mon.clock_ns)
        else:
            time.sleep(0.2)  # let the last telemetry in
        codes = g.stop()
        if code == 0:
            # asked to stop (SIGINT/SIGTERM): a node still starting up (importing, before its
            # own handler is in place) ends by the launcher's SIGINT itself, as it should
            clean = (0, None, -signal.SIGINT) if self._stop.is_set() else (0, None)
            bad = {n: c for n, c in codes.items() if c not in clean}
            if self._stop.is_set() and mon.first_clock_wall is None:
                bad = {}  # stopped before the graph was up: interrupted imports say nothing
            if bad:
                code, reason = 1, f"nodes exited with non-zero codes: {bad}"
                if g.stuck_at_stop:
                    reason += (f"; {', '.join(g.stuck_at_stop)} ignored SIGINT and SIGTERM for "
                               "5 s each and was killed (its threads' stacks are at the end of "
                               f"its log in {g.workdir})")
        res = RunResult(code, reason, wall_s=wall, sim_s=sim_s, exit_codes=codes,
                        counts=dict(mon.counts), workdir=str(g.workdir), monitor=mon,
                        fault_wall=fault_wall)
        # an intended stop (SIGINT/SIGTERM) ends at once: the results table of a partial flight
        # takes seconds to build (all messages decoded) and ``quad-sitl report BAG`` has it
        if self.mode == "lockstep" and sim_s > 0 and not self._stop.is_set():
            fill_results(res, mon, self.namespace, self.sc, end_ns)
        elif self.mode == "realtime":
            res.realtime = (self.realtime_acc.result() if self.realtime_acc is not None else
                            realtime_stats.compute(mon, self.namespace,
                                                   streams=self._realtime_streams()))
        return res

    def _realtime_streams(self):
        """The control streams of the realtime table (no wrench_cmd without an ADRC)."""
        return tuple(n for n in realtime_stats.STREAMS
                     if not (self.attitude_level and n in _ADRC_TOPICS))

    def _settle_listener(self, end_ns, timeout_s=30.0):
        """Wait until the listener holds the last outer tick of every topic the results use
        (it may lag the graph on a loaded machine); warn if it does not come."""
        outer_ns = self.sc.rates.outer_ns
        last = end_ns - outer_ns if end_ns % outer_ns == 0 else end_ns - end_ns % outer_ns
        swap = {interface.GROUND_TRUTH: interface.ODOM, interface.WRENCH_APPLIED:
                interface.WRENCH_CMD} if self.monitor.high_rate else {}  # a bridge has these
        if self.attitude_level:  # no wrench_cmd: the applied wrench stays
            swap.pop(interface.WRENCH_APPLIED, None)
        topics = [swap.get(n, n) for n in _RESULT_TOPICS
                  if not (self.attitude_level and n in _ADRC_TOPICS)]
        heard = self.monitor.subscribed()  # a results-only listener leaves out the plot topics
        names = [n for n in (interface.resolve(self.namespace, t) for t in topics) if n in heard]

        def have_all():
            for n in names:
                msgs = self.monitor.msgs.get(n)
                t = stamp_or_none(msgs[-1][1]) if msgs else None
                if t is None or t < last:
                    return False
            return True

        if not self.wait_until(have_all, timeout_s):
            print(f"quad-sitl run: warning: the listener did not receive every topic's last "
                  f"tick (t={last * 1e-9:.2f} s) within {timeout_s:g} s", file=sys.stderr)

    def _wall(self, t_start):
        mon = self.monitor
        if self.mode == "lockstep" and mon.first_clock_wall is not None:
            return (mon.clock_wall or time.monotonic()) - mon.first_clock_wall
        return time.monotonic() - t_start


def _spin(executor, ctx, done, calls, rt_priority=0):
    if rt_priority > 0:
        sched.set_realtime(rt_priority)  # this thread only (Linux schedules threads)

    def stop():
        while not calls.empty():
            calls.get()()
        return done.is_set()

    try:
        spin(executor, ctx, stop=stop)
    except Exception:  # noqa: BLE001 - context shut down at the end of the run
        pass


def install_signal_handlers(runner: Runner):
    def handler(signum, _frame):
        runner.request_stop(f"stopped by {signal.Signals(signum).name}")

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)


def main_run(scenario=None, options: RunOptions | None = None, *, json_path=None,
             plot_path=None, quiet=False, record=None, record_topics=(), report_bag=True,
             foxglove_port=None) -> int:
    """``quad-sitl run`` (not ``--compose``): fly ``scenario`` through the graph, print what
    happened and the results (``json_path``, ``plot_path``: also write them); ``record``: a bag
    folder ("" for the default name, None: no bag) of ``record_topics`` (default: all), with its
    report unless not ``report_bag``; ``foxglove_port``: serve the flight live to Foxglove on
    ws://127.0.0.1:PORT (None: no). Returns the exit code."""
    opts = options or RunOptions()
    opts = dataclasses.replace(opts, domain_id=domain_from_env(opts.domain_id),
                               plots=opts.plots or bool(plot_path))
    try:
        runner = Runner(scenario, opts)
    except ValueError as exc:
        print(f"quad-sitl: error: {exc}", file=sys.stderr)
        return 2
    recorder = _make_recorder(runner, record, record_topics)
    view = _make_live_view(runner, foxglove_port) if foxglove_port is not None else None
    dur = runner.duration_s
    print(f"quad-sitl run: {runner.sc.name}, {opts.mode}, vehicle "
          f"{opts.vehicle or 'sim'}, namespace {runner.namespace}, "
          f"ROS_DOMAIN_ID={runner.graph.domain_id}, logs in {runner.graph.workdir}",
          flush=True)
    if recorder is not None:
        print(f"recording to {recorder.path}", flush=True)
    if view is not None:
        print(f"Foxglove: open a connection to {view.url()} (layout: "
              "config/foxglove/quad_sitl.json)", flush=True)
    runner.progress = None if quiet else progress_printer(dur, label="graph")
    install_signal_handlers(runner)
    res = None
    try:
        res = runner.run()
    except GraphDied as exc:  # start-up: one line naming what is missing, no traceback
        first = str(exc).splitlines()[0]
        what = "vehicle refused (docs/interfaces.md, \"Vehicle bridge\")" \
            if isinstance(exc, VehicleRefused) else "the graph did not start"
        print(f"quad-sitl run: {what}: {first} (logs in {runner.graph.workdir})",
              file=sys.stderr, flush=True)
        return 1
    finally:
        if recorder is not None:
            stats = _close_recorder(recorder, runner, res)
        if view is not None:
            view.close()
    print("messages received: " + ", ".join(
        f"{t.rsplit('/', 1)[-1] if t.count('/') < 3 else t}={n}"
        for t, n in sorted(res.counts.items())), flush=True)
    if recorder is not None:
        _print_record_summary(stats, res, recorder.missing_final_tick)
    if not print_end(res):
        return res.exit_code
    if res.results is None and runner._stop.is_set():
        print("results: not computed for a stopped run" + (
            f" (quad-sitl report {recorder.path} computes them from the bag)"
            if recorder is not None else ""))
    if res.results is not None:
        write_outputs(res.results, res.data, runner.sc, "node graph", json_path=json_path,
                      plot_path=plot_path)
        if res.events_source:
            print(res.events_source)
    if res.realtime is not None:
        _write_realtime(res.realtime, runner, json_path)
    if recorder is not None and report_bag:
        _report_bag(recorder.path, opts.mode)
    return 0


def _write_realtime(rt: dict, runner: Runner, json_path=None):
    """The realtime table on stdout, and ``--json`` (no lockstep table in realtime mode)."""
    print(realtime_stats.format_table(rt, f"{runner.sc.name}, realtime, nodes {runner.nodes}"))
    if json_path:
        with open(json_path, "w") as f:
            json.dump({"scenario": runner.sc.name, "mode": "realtime", "nodes": runner.nodes,
                       **rt}, f, indent=2, allow_nan=True)
        print(f"wrote {json_path}")


def _make_live_view(runner: Runner, port: int):
    """``--foxglove PORT``: a Foxglove WebSocket view (quad_sitl.foxglove_view) fed by the
    listener, every topic it hears and the visualization topics, on the run's time (sim time
    from /clock in lockstep)."""
    from quad_sitl.foxglove_view import FoxgloveMissing, FoxgloveView

    try:
        view = FoxgloveView(port=port)
    except FoxgloveMissing as exc:
        raise ParamError(str(exc)) from None
    except Exception as exc:  # noqa: BLE001 - the server could not start (port in use ...)
        raise ParamError(f"--foxglove {port}: cannot serve on 127.0.0.1:{port} "
                         f"({' '.join(str(exc).split())[:160]})") from None
    view.add_contract(runner.namespace, optional=True)
    runner.optional_topics = rec.optional_topics() or runner.optional_topics
    runner.listen_all = True  # the 500 Hz streams too: the view shows everything
    lockstep = runner.mode == "lockstep"
    now = [0]
    downstream = runner.sink

    def sink(topic, type_str, data, recv_ns):
        if downstream is not None:
            downstream(topic, type_str, data, recv_ns)
        if topic == interface.CLOCK:
            t = stamp_or_none(data)
            now[0] = now[0] if t is None else t
            view.set_time(now[0])
        elif not lockstep:
            now[0] = recv_ns
        view.publish(topic, data, now[0])

    runner.sink = sink
    return view


def _tee(*sinks):
    """One listener sink that hands each message to every one of ``sinks``."""
    def sink(topic, type_str, data, recv_ns):
        for k in sinks:
            k(topic, type_str, data, recv_ns)
    return sink


# -- --record ----------------------------------------------------------------------------------
def _make_recorder(runner: Runner, record=None, record_topics=()):
    """The bag recorder for ``--record [DIR]`` (``record`` None: no bag, "": the default name)
    of the ``--record-topics`` items; its sink goes to the monitor."""
    if record is None:
        return None
    path = Path(record) if record else rec.default_bag_path(runner.sc.name)
    names = [n for item in (record_topics or []) for n in item.split(",") if n.strip()]
    topics = rec.select_topics(runner.namespace, [n.strip() for n in names], runner.mode)
    info = {"quad_sitl.scenario": runner.sc.name,
            "quad_sitl.scenario_config": json.dumps(runner.sc.raw, sort_keys=True),
            "quad_sitl.namespace": runner.namespace,
            "quad_sitl.duration_s": repr(runner.duration_s)}
    if not names:  # everything: the visualization topics too, when they can be decoded
        runner.optional_topics = rec.optional_topics()
        topics += [(interface.resolve(runner.namespace, n), t, q)
                   for n, t, q in runner.optional_topics]
    recorder = rec.Recorder(path, topics, mode=runner.mode, custom_data=info)
    runner.sink = recorder.sink
    if runner.mode == "lockstep":
        outer_ns = runner.sc.rates.outer_ns
        recorder.final_slack_ns = outer_ns
        runner.settle = lambda end_ns: recorder.wait_final_tick(end_ns - end_ns % outer_ns)
    return recorder


def _close_recorder(recorder, runner: Runner, res):
    """Finish the bag (also after an exception or a node's death); returns RecordStats."""
    summary = {}
    if res is not None:
        summary = {"quad_sitl.end": res.reason.splitlines()[0] if res.reason else "",
                   "quad_sitl.exit_code": res.exit_code, "quad_sitl.wall_s": f"{res.wall_s:.6f}",
                   "quad_sitl.sim_s": f"{res.sim_s:.6f}",
                   "quad_sitl.real_time_factor": f"{res.real_time_factor:.6f}"}
    else:
        summary = {"quad_sitl.end": "launcher error", "quad_sitl.exit_code": 1}
    if recorder.missing_final_tick:
        summary["quad_sitl.missing_final_tick_s"] = json.dumps(recorder.missing_final_tick,
                                                               sort_keys=True)
    return recorder.close(summary)


def _print_record_summary(stats, res, missing_final_tick=None):
    """One line for the bag; the recorder's losses (never silent)."""
    n_topics = sum(1 for v in stats.counts.values() if v)
    print(f"recorded {stats.total} messages on {n_topics} topics to {stats.path} "
          f"(bag finalised)", flush=True)
    if stats.dropped:
        print("quad-sitl run: warning: the recorder could not keep up and DROPPED "
              f"{stats.total_dropped} messages: " + ", ".join(
                  f"{t}={n}" for t, n in sorted(stats.dropped.items())), file=sys.stderr)
    if missing_final_tick:
        print("quad-sitl run: warning: the nodes were stopped before these topics reached the "
              "final tick (the bag ends early by): " + ", ".join(
                  f"{t}={s:.3f} s" for t, s in sorted(missing_final_tick.items())),
              file=sys.stderr)
    short = {t: res.counts.get(t, 0) - stats.counts.get(t, 0) - stats.dropped.get(t, 0)
             for t in stats.counts}
    short = {t: n for t, n in short.items() if n}
    if short:
        print("quad-sitl run: warning: bag and listener counts differ: " + ", ".join(
            f"{t}={n:+d}" for t, n in sorted(short.items())), file=sys.stderr)


def _report_bag(path, mode):
    """``quad-sitl report`` of the new bag into ``<bag>/report``."""
    if mode != "lockstep":
        print("report: not produced for a realtime bag (its stamps are not on one tick grid; "
              "docs/bags.md)")
        return
    try:
        report.run_report(path, None, quiet_table=True)
    except BagError as exc:
        print(f"quad-sitl run: report: {exc}", file=sys.stderr)
