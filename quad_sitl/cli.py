"""The ``quad-sitl`` command line (also ``python -m quad_sitl``).

Subcommands: sim, sweep, run (``--record`` a bag, ``--vehicle``), vehicle (the vehicle process
alone), check-vehicle, play, info, report, replay-check (docs/bags.md).
Exit codes: 0 success, 1 a run failed (a node died, a check did not pass), 2 bad input
(scenario, parameter, bag) with one line naming the problem.
"""

from __future__ import annotations

import argparse
import sys
import time

from quad_common.params import ParamError
from quad_common.ros import contract
from quad_sitl import overrides, scenario, sim, sweep, vehicle_check
from quad_sitl.bag import BagError
from quad_sitl.campaign.cli import add_parser as add_campaign_parser
from quad_sitl.extras import check_vehicle
from quad_sitl.progress import progress_printer
from quad_sitl.results import trace_results, write_outputs


def _controller(args) -> dict | None:
    """``--controller POSITION[/ATTITUDE]`` as a scenario override (None: the scenario's)."""
    return {"controller": args.controller} if args.controller else None


def cmd_sim(args):
    sc = scenario.load(args.scenario, _controller(args))
    dur = args.duration or sc.duration_s
    prog = None if args.quiet else progress_printer(dur)
    trace = sim.run(sc, duration_s=args.duration, progress=prog,
                    attitude_loop=args.attitude_loop)
    res = trace_results(trace, sc)
    if args.trace:
        trace.write_csv(args.trace)
        print(f"wrote {args.trace}")
    write_outputs(res, trace.data, sc, "in-process", json_path=args.json, plot_path=args.plot)
    return 0


def cmd_sweep(args):
    sc = scenario.load(args.scenario, _controller(args))
    grid = ([overrides.parse_grid_item(g) for g in args.grid] if args.grid
            else list(sweep.DEFAULT_GRID))
    n = 1
    for _, v in grid:
        n *= len(v)
    dur = args.duration or sc.duration_s
    print(f"sweep: {n} combinations of {', '.join(k for k, _ in grid)} over {sc.name} "
          f"({dur:g} s each, one batched simulation)")
    prog = None if args.quiet else progress_printer(dur, label=f"sweep N={n}")
    t0 = time.perf_counter()
    keys, combos, res, tr = sweep.run_grid(sc, grid, duration_s=args.duration, progress=prog)
    wall = time.perf_counter() - t0
    rows = sweep.ranked_rows(keys, combos, res)
    print(sweep.format_ranked(keys, rows, args.top))
    print(f"\n{n} runs x {dur:g} s in {wall:.1f} s wall = "
          f"{n * dur / wall:.0f} simulated s per wall s")
    return 0


def _seconds(text: str) -> float:
    """argparse type of --duration: a finite number of seconds > 0 (0 used to mean "the
    scenario's", silently)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not (v > 0 and v < float("inf")):
        raise argparse.ArgumentTypeError(f"{text} s: a duration must be a finite number > 0 "
                                         "(leave it out for the scenario's)")
    return v


def _add_controller(s):
    s.add_argument("--controller", default=None, metavar="POSITION[/ATTITUDE]",
                   help="the controllers to fly, e.g. se3/se3, pid/pid, asmc/indi (registered: "
                        "quad_control.core.controllers; default: the scenario's, asmc/adrc)")


def build_parser():
    p = argparse.ArgumentParser(prog="quad-sitl", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)

    s = sub.add_parser("sim", help="fly a scenario in-process (no ROS) and print its results")
    s.add_argument("scenario", nargs="?", default=None,
                   help="scenario file or name in config/scenarios (default: paper)")
    s.add_argument("--duration", type=_seconds, default=None, help="stop after SECONDS")
    s.add_argument("--json", help="write the results as JSON")
    s.add_argument("--trace", help="write the outer-loop trace as CSV")
    s.add_argument("--plot", help="write the overview figure as PNG")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.add_argument("--attitude-loop", choices=("controller", "vehicle"), default="controller",
                   help="controller: the scenario's attitude controller (default); vehicle: the "
                        "vehicle's own PX4-style onboard loop, as --vehicle attitude flies it")
    _add_controller(s)
    s.set_defaults(func=cmd_sim)

    s = sub.add_parser("sweep", help="fly a grid of gains as one batched simulation, ranked")
    s.add_argument("scenario", nargs="?", default=None)
    s.add_argument("--grid", action="append",
                   help="KEY=V1,V2,... e.g. 'asmc.k[0,1]=2,4,6' (repeat; default: a 256 grid)")
    s.add_argument("--duration", type=_seconds, default=None)
    s.add_argument("--top", type=int, default=15)
    s.add_argument("--quiet", action="store_true")
    _add_controller(s)
    s.set_defaults(func=cmd_sweep)

    s = sub.add_parser("run", help="fly a scenario through the four-process ROS 2 node graph")
    s.add_argument("scenario", nargs="?", default=None)
    s.add_argument("--namespace", default="/quad", help="vehicle namespace (default /quad)")
    s.add_argument("--domain-id", type=int, default=None,
                   help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else a private one, claimed)")
    s.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    s.add_argument("--duration", type=_seconds, default=None, help="stop after SECONDS")
    s.add_argument("--workdir", default=None, help="where params.yaml and node logs go")
    s.add_argument("--nodes", default="all", metavar="WHICH",
                   help="start only part of the graph: vehicle, controllers, or node names "
                        "(comma-separated); the rest runs elsewhere, e.g. on another host in "
                        "realtime mode (default: all)")
    s.add_argument("--json", help="write the results as JSON")
    s.add_argument("--plot", help="write the overview figure as PNG")
    s.add_argument("--quiet", action="store_true")
    s.add_argument("--record", nargs="?", const="", default=None, metavar="DIR",
                   help="record every topic to a rosbag2 MCAP bag folder DIR (default "
                        "bags/<scenario>-<YYYYmmdd-HHMMSS>) and write its report in DIR/report")
    s.add_argument("--record-topics", action="append", metavar="T1,T2",
                   help="record only these topics (relative to the namespace, or absolute; "
                        "repeat or comma-separate; default: all of the interface)")
    s.add_argument("--no-report", action="store_true", help="with --record: no report")
    s.add_argument("--compose", action="store_true",
                   help="lockstep: the four nodes in this one process, on one executor (same "
                   "topics and results, faster; no per-node processes)")
    s.add_argument("--vehicle", default=None, metavar="NAME",
                   help="the vehicle process: sim (default), mujoco, an entry point of "
                        "'quad_control.vehicles', or an executable (docs/interfaces.md)")
    s.add_argument("--vehicle-accepts", choices=("wrench", "attitude"), default=None,
                   help="what the vehicle takes: wrench (wrench_cmd, default) or attitude "
                        "(attitude_setpoint + thrust_setpoint: a vehicle with its own attitude "
                        "controller; no attitude controller is started). Built-in vehicles "
                        "declare it (attitude: attitude)")
    _add_controller(s)
    s.add_argument("--foxglove", nargs="?", type=int, const=8765, default=None, metavar="PORT",
                   help="serve the flight live to Foxglove (ws://127.0.0.1:PORT, default 8765; "
                        "layout config/foxglove/quad_sitl.json; needs quad_control[foxglove])")
    _vehicle_param_arg(s)
    s.add_argument("--start-timeout", type=float, default=60.0, metavar="SECONDS",
                   help="give up when the graph (the vehicle's required topics, "
                        "docs/interfaces.md) is not up after SECONDS of wall time (default 60)")
    s.set_defaults(func=cmd_run)

    s = sub.add_parser("vehicle", help="start only the vehicle process (for check-vehicle or "
                                       "your own controller); Ctrl-C stops it")
    s.add_argument("scenario", nargs="?", default="check",
                   help="scenario of the vehicle (default: check, calm air)")
    s.add_argument("--vehicle", default=None, metavar="NAME", help="as for run (default sim)")
    s.add_argument("--namespace", default="/quad")
    s.add_argument("--domain-id", type=int, default=None,
                   help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else a private one, claimed)")
    s.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    s.add_argument("--duration", type=_seconds, default=None, help="stop after SECONDS")
    s.add_argument("--workdir", default=None)
    _vehicle_param_arg(s)
    s.set_defaults(func=cmd_vehicle)

    s = sub.add_parser("check-vehicle",
                       help="conformance check of a running vehicle against the vehicle-bridge "
                            "contract: PASS/FAIL per item, exit 1 on any FAIL")
    s.add_argument("--namespace", default="/quad")
    s.add_argument("--domain-id", type=int, default=None,
                   help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else 0)")
    s.add_argument("--scenario", default=None,
                   help="mass, inertia and rates to expect when the vehicle does not publish "
                        "them (default: check, the paper's vehicle with 3 kg)")
    s.add_argument("--rate-hz", type=float, default=None,
                   help="configured odometry rate (default: the scenario's inner rate)")
    s.add_argument("--timeout", type=float, default=60.0,
                   help="give up after SECONDS of wall time (default 60)")
    s.add_argument("--mode", choices=("auto", "lockstep", "realtime"), default="auto",
                   help="the vehicle's time mode (default auto: lockstep if it publishes /clock)")
    s.set_defaults(func=cmd_check_vehicle)

    s = sub.add_parser("play", help="publish a bag with its recorded timing and QoS")
    s.add_argument("bag", help="bag folder (holds metadata.yaml)")
    s.add_argument("--rate", type=float, default=1.0, help="speed factor (default 1)")
    s.add_argument("--start-offset", type=float, default=0.0, metavar="SECONDS",
                   help="skip the first SECONDS of the bag")
    s.add_argument("--topics", nargs="+", metavar="TOPIC", help="only these topics")
    s.add_argument("--exclude", default=None, metavar="REGEX",
                   help="leave out the topics whose name matches REGEX (Python re.search)")
    s.add_argument("--remap", nargs="+", default=[], metavar="FROM:=TO",
                   help="publish topic FROM as TO (repeatable)")
    s.add_argument("--qos-profile-overrides-path", default=None, metavar="FILE",
                   help="YAML map of topic -> QoS profile to offer instead of the recorded one "
                        "(the format of ros2 bag play)")
    s.add_argument("--playback-duration", type=float, default=None, metavar="SECONDS",
                   help="stop after SECONDS of bag time (from the start offset)")
    s.add_argument("--start-paused", action="store_true",
                   help="start paused; on a terminal the space bar toggles pause")
    s.add_argument("--loop", action="store_true", help="play again from the start, until Ctrl-C")
    s.add_argument("--clock", nargs="?", type=float, const=100.0, default=None, metavar="HZ",
                   help="publish /clock from the bag's time at HZ (default 100) so that "
                        "use_sim_time nodes follow it (the recorded /clock is then not played)")
    s.add_argument("--delay", type=float, default=0.5, metavar="SECONDS",
                   help="wait this long after creating the publishers (discovery; default 0.5)")
    s.add_argument("--wait-for-subscribers", nargs="?", type=float, const=30.0, default=None,
                   metavar="TIMEOUT",
                   help="before playing, wait until every played topic has a subscriber "
                        "(at most TIMEOUT s, default 30), then --delay")
    s.add_argument("--domain-id", type=int, default=None,
                   help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else 0)")
    s.add_argument("--quiet", action="store_true")
    s.set_defaults(func=cmd_play)

    s = sub.add_parser("info", help="what a bag holds (as ros2 bag info prints it)")
    s.add_argument("bag", help="bag folder (holds metadata.yaml)")
    s.set_defaults(func=cmd_info)

    s = sub.add_parser("report", help="results table, JSON and figures of a bag")
    s.add_argument("bag", help="bag folder (ours, or any rosbag2 MCAP bag with the interface)")
    s.add_argument("--out", default=None, metavar="DIR", help="output folder (default BAG/report)")
    s.add_argument("--scenario", default=None,
                   help="scenario for the metrics windows and rates (default: the recorded one)")
    s.add_argument("--namespace", default=None, help="vehicle namespace (default: detected)")
    s.set_defaults(func=cmd_report)

    s = sub.add_parser("replay-check",
                       help="recorded inputs through the controllers; outputs vs the recorded")
    s.add_argument("bag", help="bag folder of a lockstep run")
    s.add_argument("--scenario", default=None,
                   help="take the controller gains and rates from this scenario "
                        "(default: the recorded one)")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a gain, e.g. asmc.gamma2=0.5, 'adrc.omega_c_rad_s=20,20,15', "
                        "'asmc.k[2]=12' (repeatable)")
    s.add_argument("--tolerance", type=float, default=1e-9,
                   help="largest allowed |replayed - recorded| (absolute, in SI units; "
                        "default 1e-9)")
    s.add_argument("--nodes", action="store_true",
                   help="run the real controller node processes (slower) instead of the cores")
    s.add_argument("--namespace", default=None, help="vehicle namespace (default: detected)")
    s.add_argument("--domain-id", type=int, default=None, help="with --nodes: ROS_DOMAIN_ID")
    s.set_defaults(func=cmd_replay_check)
    add_campaign_parser(sub)  # quad_sitl.campaign (issue 17)
    return p


def _vehicle_param_arg(s):
    s.add_argument("--vehicle-param", action="append", default=[], metavar="KEY=VALUE",
                   help="a parameter of the vehicle's own (repeatable; VALUE is YAML: 3.4, "
                        "true, [0.4, -0.3, 0]); written into params.yaml for the vehicle node")


#: parameters of the vehicle node the launcher sets itself (specs.node_specs)
_LAUNCHER_VEHICLE_KEYS = contract.LAUNCHER_VEHICLE_PARAMETERS


def vehicle_params(items) -> dict:
    """``--vehicle-param KEY=VALUE`` items as a mapping; ParamError (exit 2) naming a bad one."""
    import yaml

    out = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ParamError(f"--vehicle-param {item!r}: expected KEY=VALUE")
        if key in _LAUNCHER_VEHICLE_KEYS:
            raise ParamError(f"--vehicle-param {key}: set by the launcher (--mode, --duration, "
                             "the scenario), not a vehicle parameter")
        try:
            val = yaml.safe_load(value)
        except yaml.YAMLError as exc:
            raise ParamError(f"--vehicle-param {key}: {value!r} is not a YAML value "
                             f"({exc.__class__.__name__})") from None
        if isinstance(val, list):
            kinds = {bool if isinstance(v, bool) else float if isinstance(v, (int, float))
                     else type(v) for v in val}
            if len(kinds) != 1 or not kinds <= {bool, float, str}:
                raise ParamError(f"--vehicle-param {key}: a list must be non-empty and of one "
                                 "type: numbers, bools or strings (a ROS parameter array)")
            if kinds == {float} and any(isinstance(v, float) for v in val):
                val = [float(v) for v in val]
        elif val is None or isinstance(val, dict):
            raise ParamError(f"--vehicle-param {key}: {value!r} is not a parameter value "
                             "(a number, a string, a bool or a list)")
        out[key] = val
    return out


# run, play, report and replay-check need rclpy (their modules import it): imported when they
# run, so that the other commands start without it.
def cmd_run(args):
    vparams = vehicle_params(args.vehicle_param)
    if args.compose:
        from quad_sitl.launch.compose import main_composed

        if (args.vehicle or "sim") != "sim" or vparams:
            print(f"quad-sitl run: error: --compose hosts only the built-in vehicle 'sim' (its "
                  f"node class in this process), not --vehicle {args.vehicle}"
                  + (" with --vehicle-param" if vparams else "")
                  + ": run it without --compose", file=sys.stderr)
            return 2

        if args.mode != "lockstep" or args.record is not None:
            print("quad-sitl run: error: --compose runs lockstep only, without --record",
                  file=sys.stderr)
            return 2
        return main_composed(args.scenario, duration_s=args.duration, namespace=args.namespace,
                             domain_id=args.domain_id, quiet=args.quiet, json_path=args.json,
                             plot_path=args.plot, scenario_overrides=_controller(args))
    from quad_sitl.launch import vehicles
    from quad_sitl.launch.run import RunOptions, main_run

    check_vehicle(args.vehicle)
    vehicles.resolve(args.vehicle, args.vehicle_accepts)  # a bad pair: one line, exit 2
    opts = RunOptions(namespace=args.namespace, domain_id=args.domain_id, mode=args.mode,
                      duration_s=args.duration, workdir=args.workdir, vehicle=args.vehicle,
                      vehicle_accepts=args.vehicle_accepts,
                      nodes=args.nodes, plots=bool(args.plot),
                      scenario_overrides=_controller(args),
                      start_timeout_s=args.start_timeout,
                      node_params={"quad_sim_node": vparams} if vparams else None)
    return main_run(args.scenario, opts, json_path=args.json, plot_path=args.plot,
                    quiet=args.quiet, record=args.record, record_topics=args.record_topics,
                    report_bag=not args.no_report, foxglove_port=args.foxglove)


def cmd_vehicle(args):
    check_vehicle(args.vehicle)
    return vehicle_check.main_vehicle(args.vehicle, args.scenario, namespace=args.namespace,
                                      domain_id=args.domain_id, mode=args.mode,
                                      duration_s=args.duration, workdir=args.workdir,
                                      params=vehicle_params(args.vehicle_param))


def cmd_check_vehicle(args):
    return vehicle_check.main_check(args.namespace, domain_id=args.domain_id,
                                    scenario=args.scenario, rate_hz=args.rate_hz,
                                    timeout_s=args.timeout,
                                    mode=None if args.mode == "auto" else args.mode)


def cmd_play(args):
    from quad_sitl.bagtools.play import main_play

    return main_play(args.bag, rate=args.rate, start_offset=args.start_offset,
                     topics=args.topics, loop=args.loop, clock=args.clock, delay=args.delay,
                     wait_for_subscribers=args.wait_for_subscribers, domain_id=args.domain_id,
                     quiet=args.quiet, exclude=args.exclude, remap=args.remap,
                     qos_profile_overrides_path=args.qos_profile_overrides_path,
                     playback_duration=args.playback_duration, start_paused=args.start_paused)


def cmd_info(args):
    from quad_sitl.bagtools import info

    return info.main_info(args.bag)


def cmd_report(args):
    from quad_sitl.bagtools import report

    report.run_report(args.bag, args.out, scenario=args.scenario, namespace=args.namespace)
    return 0


def cmd_replay_check(args):
    from quad_sitl.bagtools.replay import main_replay_check

    return main_replay_check(args.bag, scenario=args.scenario, overrides=args.set,
                             tolerance=args.tolerance, nodes=args.nodes,
                             namespace=args.namespace, domain_id=args.domain_id)


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ParamError, BagError) as exc:
        print(f"quad-sitl: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
