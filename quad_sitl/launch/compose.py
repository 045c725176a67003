"""The four nodes composed in one process, on one executor: the lockstep graph without transport.

``run_composed("paper", duration_s=...)`` builds the same four node classes as the launcher
(quad_sim_node, trajectory_node, asmc_position_node, adrc_attitude_node) with the same parameters
(:func:`quad_sitl.launch.specs.node_specs`), plus the launcher's listener
(:class:`quad_sitl.launch.monitor.Monitor`), all in one private rclpy context and on one
executor (quad_common.ros.runtime), and flies the scenario to its end. Every message still goes
through the middleware — same topics, types, QoS, and anything outside the process can listen —
but Fast DDS delivers between endpoints of one process without a transport or a thread hop, so a
lockstep tick costs no context switch (docs/performance.md). The messages, and so the results,
are those of the four-process graph, bit for bit.

Returns a :class:`quad_sitl.launch.result.RunResult` like ``Runner.run()``; ``exit_codes`` has one
entry per node (0, or the code of the :class:`NodeExit` that stopped it).
"""

from __future__ import annotations

import importlib
import os
import sys
import time

import rclpy
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from quad_common.ros.runtime import NodeExit, make_executor
from quad_sitl import scenario as scenario_mod
from quad_sitl.launch import domains
from quad_sitl.launch import monitor as monitor_mod
from quad_sitl.launch.graph import domain_from_env
from quad_sitl.launch.result import RunResult, fill_results, print_end
from quad_sitl.launch.specs import derived_scenario, node_specs
from quad_sitl.progress import progress_printer
from quad_sitl.results import write_outputs

NODE_CLASSES = {  # spec name -> "module:Class"
    "quad_sim_node": "quad_sim_node.node:QuadSimNode",
    "trajectory_node": "quad_control.nodes.trajectory_node:TrajectoryNode",
    "asmc_position_node": "quad_control.nodes.asmc_position_node:AsmcPositionNode",
    "adrc_attitude_node": "quad_control.nodes.adrc_attitude_node:AdrcAttitudeNode",
}


def _node_class(path):
    mod, cls = path.split(":")
    return getattr(importlib.import_module(mod), cls)


def _overrides(params: dict):
    return [Parameter(k, value=list(v) if isinstance(v, tuple) else v)
            for k, v in params.items()]


def run_composed(scenario_name=None, duration_s=None, *, namespace="/quad", domain_id=None,
                 progress=None, step_timeout_s=10.0, start_timeout_s=60.0,
                 sink=None, scenario_overrides=None) -> RunResult:
    """Fly ``scenario_name`` (lockstep) with the four nodes and the listener in this process;
    ``scenario_overrides`` as :class:`quad_sitl.launch.run.RunOptions`'."""
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    scenario_path = str(scenario_mod.resolve(scenario_name).resolve())
    if scenario_overrides:
        scenario_path, _ = derived_scenario(scenario_path, scenario_overrides, None)
    sc = scenario_mod.load(scenario_path)
    ns = "/" + namespace.strip("/")
    duration = float(duration_s or sc.duration_s)
    end_ns = int(round(duration * 1e9))
    specs = node_specs(sc, scenario_path, "lockstep", duration, expected_odom_subscribers=2,
                       expected_clock_subscribers=5, step_timeout_s=step_timeout_s)
    for s in specs:
        if s.name == "quad_sim_node":
            s.params["start_timeout_s"] = float(start_timeout_s)
    claim = domains.claim() if domain_id is None else None  # given back at the end
    domain = claim.domain if claim is not None else int(domain_id)
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    nodes, executor, mon = {}, None, None
    codes = {s.name: None for s in specs}
    reason, code = "finished", 0
    t0 = time.monotonic()
    try:
        mon = monitor_mod.Monitor(ns, sink=sink, context=ctx,
                                  sim_time_topics=monitor_mod.SIM_TIME_TOPICS)
        executor = make_executor(context=ctx)
        executor.add_node(mon)
        for s in specs:
            nodes[s.name] = _node_class(NODE_CLASSES[s.name])(
                context=ctx, namespace=ns, parameter_overrides=_overrides(s.params),
                cli_args=["--ros-args", *s.remap_args()] if s.remaps else None)
            executor.add_node(nodes[s.name])
        sim = nodes["quad_sim_node"]
        gated = not hasattr(mon, "open_gate")
        last_prog = 0.0
        while ctx.ok():
            if not gated and not mon.unmatched():
                mon.open_gate()  # every publisher is matched: let the simulator start
                gated = True
            try:
                executor.spin_once(timeout_sec=0.1)
            except NodeExit as exc:
                reason, code = str(exc), 1
                codes["quad_sim_node"] = exc.code
                break
            if sim.done:
                break
            now = time.monotonic()
            if mon.first_clock_wall is None and now - t0 > start_timeout_s:
                reason, code = f"no /clock after {start_timeout_s:g} s: graph did not start", 1
                break
            if progress is not None and now - last_prog > 0.5:
                last_prog = now
                progress(max(mon.clock_ns, 0) * 1e-9, _wall(mon))
        # the last tick's telemetry is queued already: deliver it
        deadline = time.monotonic() + 0.2
        while code == 0 and time.monotonic() < deadline and mon.clock_ns < end_ns:
            executor.spin_once(timeout_sec=0.01)
        for _ in range(200):
            executor.spin_once(timeout_sec=0.0)
    finally:
        for name in codes:
            if codes[name] is None:
                codes[name] = 0
        if executor is not None:
            try:
                executor.shutdown()
            except Exception:  # noqa: BLE001
                pass
        for n in nodes.values():
            n.destroy_node()
        if mon is not None:
            mon.destroy_node()
        rclpy.try_shutdown(context=ctx)
        if claim is not None:
            claim.release()
    sim_s = max(mon.clock_ns, 0) * 1e-9
    wall = _wall(mon)
    if progress is not None:
        progress(sim_s, wall)
    res = RunResult(code, reason, wall_s=wall, sim_s=sim_s, exit_codes=codes,
                    counts=dict(mon.counts), workdir="", monitor=mon)
    if sim_s > 0:
        fill_results(res, mon, ns, sc, end_ns)
    return res


def _wall(mon):
    if mon.first_clock_wall is None:
        return 0.0
    return (mon.clock_wall or time.monotonic()) - mon.first_clock_wall


def main_composed(scenario=None, *, duration_s=None, namespace="/quad", domain_id=None,
                  quiet=False, json_path=None, plot_path=None, scenario_overrides=None) -> int:
    """``quad-sitl run --compose``: :func:`run_composed`, printed and written as ``quad-sitl run``
    does; returns the exit code."""
    sc = scenario_mod.load(scenario_mod.resolve(scenario), scenario_overrides)
    dur = float(duration_s or sc.duration_s)
    print(f"quad-sitl run: {sc.name}, lockstep, composed in one process, namespace "
          f"{namespace}", flush=True)
    res = run_composed(scenario, duration_s=dur, namespace=namespace,
                       domain_id=domain_from_env(domain_id), progress=None if quiet else
                       progress_printer(dur, label="composed"),
                       scenario_overrides=scenario_overrides)
    if not print_end(res):
        return res.exit_code
    if res.results is None:
        return 1
    write_outputs(res.results, res.data, sc, "composed graph", json_path=json_path,
                  plot_path=plot_path)
    return 0
