"""Benchmark of the node graph (not a test): how fast the lockstep graph runs, against its floor.

Measured in one run on this machine and printed as a plain-text table:

1. the scenario in-process (``quad_sitl.sim.run``, no ROS): the ceiling of the Python core;
2. the same scenario through the four-process lockstep graph
   (``quad_sitl.launch.run.Runner``, what ``quad-sitl run`` and ``test/test_graph.py`` run),
   with the CPU seconds and context switches of every process read from ``/proc/<pid>/`` at the
   first /clock and just before the processes are stopped; and once more with a recorder on
   the listener (``quad-sitl run --record``, what ``make run`` does: every topic to a bag);
3. the same four node classes composed in one process on one executor
   (``quad_sitl.launch.compose.run_composed``);
4. the floor that DDS sets: a bare ping-pong between two processes with the graph's message types
   (nav_msgs/Odometry one way, geometry_msgs/WrenchStamped back), the same executor
   (quad_common.ros.runtime), the same QoS (``interface.CONTROL_QOS``), the same environment
   (``graph.child_env``: synchronous publication) and scheduling (``sched.rt_priority``), and
   the same raw-CDR path as the nodes (quad_common.ros.convert). Each round trip counts as 2 ms
   of simulated time (one 500 Hz inner-loop tick);
5. the same ping-pong with rclpy message objects both ways (what the nodes did before), to show
   what the conversions cost.

The graph runs as ``quad-sitl run`` runs it: in lockstep the sim, the ADRC and the ASMC share one
CPU (``sched.cpu_plan``) at SCHED_BATCH (``sched.pin_policy``), and the floor ping-pong's two
processes share one CPU the same way. The
"unpinned" rows are the same with ``QUAD_CPU_PIN=off``: what the pinning buys, side by side; the
"SCHED_OTHER" row the pinned graph with ``QUAD_PIN_SCHED=other``: what SCHED_BATCH buys.

Real-time factor = simulated seconds / wall seconds. For the graph, the wall time runs from the
first to the last /clock the launcher's monitor receives (start-up and discovery not included).
``--repeat N`` runs the whole set N times, interleaved (in-process, graph, composed, ping-pongs,
...), so that each kind sees the same machine; the table gives the median and the range. The load
average and the number of other graph / pytest processes are printed with every run: the
reference machine has 2 CPUs and is shared, so compare only figures of one run.

Usage (from the repository root)::

    PYTHONPATH=. python bench/bench_graph.py              # 120 s paper scenario: ~2 min a repeat
    PYTHONPATH=. python bench/bench_graph.py --quick      # 30 s of it
    PYTHONPATH=. python bench/bench_graph.py --repeat 3 --skip inprocess,objects
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

KEYS = ("inprocess", "graph", "graph_record", "graph_other", "graph_unpinned", "compose",
        "pingpong", "pingpong_unpinned", "pingpong_rt", "objects")
INNER_DT_S = 0.002  #: simulated time per ping-pong round trip (one 500 Hz inner-loop tick)
CLK_TCK = os.sysconf("SC_CLK_TCK")


# ---------------------------------------------------------------------------- /proc helpers
def cpu_seconds(pid) -> float | None:
    """utime + stime of a process (s), from /proc/<pid>/stat; None if it is gone."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            stat = f.read()
    except OSError:
        return None
    fields = stat[stat.rindex(")") + 2:].split()  # after "pid (comm) "
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def context_switches(pid) -> int | None:
    """Voluntary + involuntary context switches of every thread of a process so far."""
    total = 0
    try:
        tids = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return None
    for tid in tids:
        try:
            with open(f"/proc/{pid}/task/{tid}/status") as f:
                for line in f:
                    if "ctxt_switches" in line:  # voluntary_ and nonvoluntary_
                        total += int(line.split()[-1])
        except OSError:
            pass
    return total


def load_note(short=False) -> str:
    """The load average and how many other graph / pytest processes run (measure the noise)."""
    load = " ".join(f"{v:.2f}" for v in os.getloadavg())
    others = []
    me = {os.getpid(), os.getppid()}
    for d in os.listdir("/proc"):
        if not d.isdigit() or int(d) in me:
            continue
        try:
            cmd = Path(f"/proc/{d}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        text = b" ".join(cmd).decode(errors="replace")
        if ("quad_sim_node" in text or "pytest" in text or "quad_control" in text) and \
                "bench_graph" not in text:
            others.append(d)
    if short:
        return f"load {os.getloadavg()[0]:.2f}, {len(others)} other quad/pytest processes"
    return f"load average {load}" + (f"; {len(others)} other quad/pytest processes running"
                                      if others else "; no other graph or pytest running")


# ---------------------------------------------------------------------------- 1. in-process
def bench_inprocess(scenario_name, duration_s):
    from quad_sitl import scenario, sim

    sc = scenario.load(scenario_name)
    c0 = time.process_time()
    tr = sim.run(sc, duration_s=duration_s)
    return {"rtf": tr.real_time_factor, "wall_s": tr.wall_s, "sim_s": tr.sim_s,
            "cpu": {"in-process": time.process_time() - c0}}


# ---------------------------------------------------------------------------- 2. the graph
def bench_graph(scenario_name, duration_s, pin=True, policy=None, record=False):
    """``pin`` False: the same with QUAD_CPU_PIN=off (no CPU pinning, sched.cpu_plan);
    ``policy``: QUAD_PIN_SCHED for the pinned graph (sched.pin_policy; default batch);
    ``record``: with a bag recorder on the listener, as ``quad-sitl run --record`` (and
    ``make run``) has it: every topic, the 500 Hz streams too, into a temporary bag."""
    env = {"QUAD_CPU_PIN": None if pin else "off", "QUAD_PIN_SCHED": policy}
    saved = {k: os.environ.get(k) for k in env}
    for k, v in env.items():
        if v is not None:
            os.environ[k] = v
    try:
        if not record:
            return _bench_graph(scenario_name, duration_s)
        with tempfile.TemporaryDirectory(prefix="bench_graph_") as tmp:
            return _bench_graph(scenario_name, duration_s, Path(tmp) / "bag")
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _bench_graph(scenario_name, duration_s, bag=None):
    from quad_sitl.launch import run as run_mod
    from quad_sitl.launch.run import Runner, RunOptions
    from quad_sitl.testing import private_domain_id

    runner = Runner(scenario_name, RunOptions(duration_s=duration_s,
                                              domain_id=private_domain_id()))
    recorder = run_mod._make_recorder(runner, str(bag)) if bag is not None else None
    graph = runner.graph
    first, last = {}, {}
    stop_orig = graph.stop
    me = os.getpid()
    me_cpu0 = cpu_seconds(me)  # the launcher's "total": since this run's start, not the bench's
    done = threading.Event()

    def sample():
        out = {p.spec.name: (cpu_seconds(p.pid), context_switches(p.pid)) for p in graph.procs}
        out["launcher (monitor)"] = (cpu_seconds(me), context_switches(me))
        return out

    def watch_first_clock():  # CPU at the first /clock: start-up excluded from "run" figures
        while not done.is_set():
            mon = runner.monitor
            if mon is not None and mon.first_clock_wall is not None:
                first.update(sample())
                return
            time.sleep(0.005)

    def stop(*a, **kw):
        if not last:
            last.update(sample())
        return stop_orig(*a, **kw)

    graph.stop = stop
    th = threading.Thread(target=watch_first_clock, daemon=True)
    th.start()
    res = None
    try:
        res = runner.run()
    finally:
        done.set()
        th.join(1.0)
        if recorder is not None:
            stats = run_mod._close_recorder(recorder, runner, res)
    if recorder is not None and (stats.dropped or recorder.missing_final_tick):
        raise RuntimeError(f"recorded run lost messages: dropped {stats.dropped}, "
                           f"final tick missing {recorder.missing_final_tick}")
    if res.exit_code != 0:
        raise RuntimeError(f"graph run failed: {res.reason}")
    nan = float("nan")
    cpu = {k: v[0] - first.get(k, (0.0, 0))[0] if v[0] is not None else nan
           for k, v in last.items()}
    cs = {k: v[1] - first.get(k, (0.0, 0))[1] if v[1] is not None else nan
          for k, v in last.items()}
    total = {k: v[0] if v[0] is not None else nan for k, v in last.items()}
    total["launcher (monitor)"] -= me_cpu0
    return {"rtf": res.real_time_factor, "wall_s": res.wall_s, "sim_s": res.sim_s,
            "cpu": cpu, "cpu_total": total, "ctx": cs, **_rows(res, runner.sc)}


def _rows(res, sc):
    """Outer ticks carried (trace rows) and expected: the run must lose nothing."""
    return {"rows": len(res.data["t_s"]) if res.data else 0,
            "rows_expected": int(round(res.sim_s * sc.rates.outer_hz))}


# ---------------------------------------------------------------------------- 3. composed
def bench_compose(scenario_name, duration_s):
    from quad_sitl.launch.compose import run_composed
    from quad_sitl.testing import private_domain_id

    c0 = time.process_time()
    res = run_composed(scenario_name, duration_s=duration_s, domain_id=private_domain_id())
    if res.exit_code != 0:
        raise RuntimeError(f"composed run failed: {res.reason}")
    from quad_sitl import scenario

    return {"rtf": res.real_time_factor, "wall_s": res.wall_s, "sim_s": res.sim_s,
            "cpu": {"composed process": time.process_time() - c0},
            **_rows(res, scenario.load(scenario_name))}


# ---------------------------------------------------------------------------- 4. ping-pong
def _pingpong_child(role, rounds, objects, realtime):
    """One side of the ping-pong, in its own process (argv: --role ping|pong).

    ``objects`` False: raw subscriptions and CDR bytes (quad_common.ros.convert), as the nodes
    do; True: rclpy message objects both ways (what the nodes did before; for comparison).
    ``realtime``: the SCHED_FIFO priority the launcher gives the sim and the ADRC.
    """
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node

    from quad_common.ros import convert as cv
    from quad_common.ros import interface as q
    from quad_common.ros.runtime import make_executor, spin
    from quad_sitl.launch import sched

    if realtime:  # the scheduling the launcher gives the node this side plays
        sched.set_realtime(sched.rt_priority("quad_sim_node" if role == "ping"
                                             else "adrc_attitude_node"))
    rclpy.init()
    node = Node(f"bench_{role}", namespace="/bench")
    state = {"k": 0, "t0": None, "t1": None, "done": False, "sent": 0.0, "resent": 0}
    raw = not objects
    if role == "ping":  # plays quad_sim_node: odom out, wrench_cmd in
        pub = node.create_publisher(Odometry, q.ODOM, q.CONTROL_QOS)
        writer = cv.OdometryWriter(q.WORLD_FRAME, q.BODY_FRAME)
        m = Odometry()
        m.header.frame_id, m.child_frame_id = q.WORLD_FRAME, q.BODY_FRAME
        m.pose.pose.orientation.w = 1.0

        def send():
            state["sent"] = time.perf_counter()
            t_ns, x = state["k"] * 2_000_000, state["k"] * 1e-3
            if raw:
                pub.publish(writer.pack(t_ns, (x, 0.0, 1.0), (1.0, 0.0, 0.0, 0.0),
                                        (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
            else:
                cv.ns_to_stamp(t_ns, m.header.stamp)
                m.pose.pose.position.x = x
                pub.publish(m)

        def on_wrench(msg):
            t_ns = cv.read_wrench(msg)[0] if raw else cv.stamp_to_ns(msg.header.stamp)
            if t_ns != state["k"] * 2_000_000 or state["done"]:
                return
            state["k"] += 1
            if state["k"] >= rounds:
                state["t1"] = time.perf_counter()
                state["done"] = True
                return
            send()

        node.create_subscription(WrenchStamped, q.WRENCH_CMD, on_wrench, q.CONTROL_QOS, raw=raw)

        def on_timer():  # start once the other side is matched both ways
            if state["t0"] is None and pub.get_subscription_count() >= 1 and \
                    node.count_publishers("/bench/" + q.WRENCH_CMD) >= 1:
                time.sleep(0.5)  # let the reverse match settle
                state["t0"] = time.perf_counter()
                send()
            elif state["t0"] is not None and not state["done"] and \
                    time.perf_counter() - state["sent"] > 1.0:
                state["resent"] += 1  # no answer for 1 s: re-send, as the simulator does
                send()

        timer = node.create_timer(0.02, on_timer)
    else:  # plays adrc_attitude_node: odom in, wrench_cmd out
        pub = node.create_publisher(WrenchStamped, q.WRENCH_CMD, q.CONTROL_QOS)
        writer = cv.StampedWriter(q.BODY_FRAME, 6)
        w = WrenchStamped()
        w.header.frame_id = q.BODY_FRAME

        def on_odom(msg):  # answers until the parent stops this process (SIGINT)
            if raw:
                t_ns, pos, _quat, _lin, _ang = cv.read_odometry(msg)
                pub.publish(writer.pack(t_ns, 0.0, 0.0, 38.0 + pos[0], 0.0, 0.0, 0.0))
            else:
                w.header.stamp = msg.header.stamp
                w.wrench.force.z = 38.0 + msg.pose.pose.position.x
                pub.publish(w)

        node.create_subscription(Odometry, q.ODOM, on_odom, q.CONTROL_QOS, raw=raw)
        timer = None
    ex = make_executor()
    ex.add_node(node)
    c0 = time.process_time()
    try:
        spin(ex, node.context, stop=lambda: state["done"])
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    cpu = time.process_time() - c0
    if role == "ping" and state["t1"] is not None:
        print(json.dumps({"rounds": rounds, "wall_s": state["t1"] - state["t0"], "cpu_s": cpu,
                          "resent": state["resent"]}), flush=True)
    else:
        print(json.dumps({"cpu_s": cpu}), flush=True)
    if timer is not None:
        timer.cancel()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def bench_pingpong(rounds, objects=False, realtime=False, timeout_s=600.0, pin=True):
    """``pin``: both sides on the one CPU the graph's critical path gets (sched.cpu_plan), as
    the sim and the ADRC are; False: wherever the kernel puts them."""
    from quad_sitl.launch.graph import child_env
    from quad_sitl.launch.sched import cpu_plan, pin_policy, set_pinned_policy
    from quad_sitl.testing import private_domain_id

    env = child_env(private_domain_id())
    plan = cpu_plan("lockstep") if pin else None
    cpus = {plan.critical} if plan is not None else None
    if plan is not None:
        plan.release()
    policy = pin_policy()

    def pinned():  # the graph's pinned nodes' CPU and scheduling (sched.child_scheduling)
        os.sched_setaffinity(0, cpus)
        set_pinned_policy(policy)

    cmd = [sys.executable, str(Path(__file__).resolve()), "--rounds", str(rounds)]
    if objects:
        cmd.append("--objects")
    if realtime:
        cmd.append("--realtime")
    pong_p, ping_p = (subprocess.Popen(cmd + ["--role", role], env=env, stdout=subprocess.PIPE,
                                       text=True, stdin=subprocess.DEVNULL,
                                       preexec_fn=pinned if cpus else None)
                      for role in ("pong", "ping"))
    try:
        ping_out = ping_p.communicate(timeout=timeout_s)[0]
        pong_p.send_signal(signal.SIGINT)  # the ping is done: stop the pong, read its CPU
        pong_out = pong_p.communicate(timeout=30)[0]
    finally:
        for p in (ping_p, pong_p):
            if p.poll() is None:
                p.terminate()
                p.wait(5)
    ping, pong = (json.loads(o.strip().splitlines()[-1]) for o in (ping_out, pong_out))
    wall = ping["wall_s"]
    return {"rtf": rounds * INNER_DT_S / wall, "wall_s": wall, "sim_s": rounds * INNER_DT_S,
            "cpu": {"ping (Odometry out)": ping["cpu_s"], "pong (Wrench out)": pong["cpu_s"]},
            "rtt_us": 1e6 * wall / rounds, "resent": ping.get("resent", 0)}


# ---------------------------------------------------------------------------- report
def _policy_name(policy):
    return {os.SCHED_BATCH: "SCHED_BATCH", os.SCHED_OTHER: "SCHED_OTHER"}.get(policy, str(policy))


def _med(xs):
    return statistics.median(xs) if xs else float("nan")


def _rng(xs):
    return f"{min(xs):.2f}-{max(xs):.2f}" if len(xs) > 1 else ""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=120.0,
                    help="simulated seconds for each run (default 120, the paper scenario)")
    ap.add_argument("--quick", action="store_true", help="30 s runs")
    ap.add_argument("--repeat", type=int, default=1, help="interleaved repetitions (median)")
    ap.add_argument("--scenario", default="paper")
    ap.add_argument("--skip", default="",
                    help="comma list of " + ",".join(KEYS) + " to leave out")
    ap.add_argument("--json", help="also write every measurement to this JSON file")
    ap.add_argument("--role", choices=("ping", "pong"), help=argparse.SUPPRESS)
    ap.add_argument("--rounds", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--objects", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--realtime", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.role:
        return _pingpong_child(args.role, args.rounds, args.objects, args.realtime)
    dur = 30.0 if args.quick else args.duration
    rounds = int(round(dur / INNER_DT_S))
    skip = set(filter(None, args.skip.split(",")))

    from quad_sitl.launch import graph as graph_mod
    from quad_sitl.launch import sched

    env = graph_mod.child_env(0)
    rt = {n: sched.rt_priority(n) for n in sched.RT_NODES}
    print("quad_control graph benchmark" + (" (--quick)" if args.quick else ""))
    print(f"machine: {platform.machine()}, {os.cpu_count()} CPUs, Python "
          f"{platform.python_version()}; {load_note()}")
    print(f"scenario {args.scenario}, {dur:g} s simulated per run; ping-pong {rounds} round "
          f"trips (x {INNER_DT_S * 1e3:g} ms); {args.repeat} interleaved repetition(s)")
    print("child environment: " + ", ".join(
        f"{k}={env[k]}" for k in sorted(env) if k.startswith(("RMW_", "FASTRTPS", "FASTDDS",
                                                               "QUAD_", "ROS_AUTOMATIC"))))
    print("real-time priority (SCHED_FIFO) of the graph's critical-path nodes and listener "
          "when not pinned (pinned: no real-time, sched.pin_policy instead): "
          + (", ".join(f"{n} {p}" for n, p in rt.items()) if any(rt.values())
             else "off (QUAD_RT_PRIORITY=0)")
          + "; the unpinned floor ping-pong runs with normal scheduling (faster there)")
    plan = sched.cpu_plan("lockstep", claim=False)
    print("CPU pinning (QUAD_CPU_PIN, sched.cpu_plan): " + (
        f"{', '.join(sched.CPU_PIN_NODES)} on one CPU (e.g. {plan.critical}), the "
        f"trajectory node and the listener on the others; the floor ping-pong on one CPU too; "
        f"all of them {_policy_name(sched.pin_policy())} (QUAD_PIN_SCHED); "
        f"'unpinned' rows: QUAD_CPU_PIN=off" if plan is not None else "off"))
    print()
    kinds = [("in-process (sim.run)", bench_inprocess, (args.scenario, dur), "inprocess"),
             ("graph, 4 processes", bench_graph, (args.scenario, dur), "graph"),
             ("graph, --record (every topic to a bag)", bench_graph,
              (args.scenario, dur, True, None, True), "graph_record"),
             ("graph, pinned, SCHED_OTHER", bench_graph, (args.scenario, dur, True, "other"),
              "graph_other"),
             ("graph, 4 processes, unpinned", bench_graph, (args.scenario, dur, False),
              "graph_unpinned"),
             ("graph composed, 1 process", bench_compose, (args.scenario, dur), "compose"),
             ("floor: ping-pong, CDR bytes", bench_pingpong, (rounds,), "pingpong"),
             ("floor, unpinned", bench_pingpong, (rounds, False, False, 600.0, False),
              "pingpong_unpinned"),
             ("ping-pong, CDR, real-time priority", bench_pingpong, (rounds, False, True),
              "pingpong_rt"),
             ("ping-pong, rclpy message objects", bench_pingpong, (rounds, True), "objects")]
    kinds = [k for k in kinds if k[3] not in skip]
    results = {k[3]: [] for k in kinds}
    for rep in range(args.repeat):
        for label, fn, fargs, key in kinds:
            r = fn(*fargs)
            results[key].append(r)
            extra = ""
            if "rows" in r:
                extra = f", {r['rows']} of {r['rows_expected']} outer ticks carried"
            print(f"  [{rep + 1}/{args.repeat}] {label:34s} {r['rtf']:6.2f}x "
                  f"({r['sim_s']:.0f} s in {r['wall_s']:.1f} s{extra}; {load_note(short=True)})",
                  flush=True)
    print()
    print(f"{'run':36s} {'RTF median':>10s} {'range':>11s} {'wall s':>8s} {'us/tick':>8s}")
    for label, _fn, _a, key in kinds:
        rs = results[key]
        rtf = [r["rtf"] for r in rs]
        wall = _med([r["wall_s"] for r in rs])
        print(f"{label:36s} {_med(rtf):9.2f}x {_rng(rtf):>11s} {wall:8.1f} "
              f"{1e6 * INNER_DT_S / _med(rtf):8.0f}")
    for fkey, key, label in (("pingpong", "graph", "graph / floor"),
                             ("pingpong", "graph_record", "graph --record / floor"),
                             ("graph_other", "graph", "graph / graph at SCHED_OTHER"),
                             ("pingpong", "compose", "composed / floor"),
                             ("pingpong_unpinned", "graph_unpinned",
                              "unpinned graph / unpinned floor")):
        if fkey in results and key in results:
            f = _med([r["rtf"] for r in results[fkey]])
            g = _med([r["rtf"] for r in results[key]])
            print(f"{'ratio ' + label:36s} {g / f:9.2f}")
    print("(us/tick: wall time per 2 ms inner-loop tick, from the median)")
    print()
    for gkey in ("graph", "graph_record", "graph_other", "graph_unpinned"):
        if gkey not in results:
            continue
        rs = results[gkey]
        print(f"{gkey.replace('_', ', ')}: CPU seconds per process (median), during the "
              "lockstep run (first to last /clock) and in all (with start-up); context switches "
              "of all its threads")
        names = list(rs[0]["cpu"])
        wall = _med([r["wall_s"] for r in rs])
        print(f"  {'process':28s} {'run CPU s':>9s} {'% of wall':>9s} {'total CPU s':>11s} "
              f"{'CPU us/tick':>11s} {'switches/tick':>13s}")
        ticks = rs[0]["sim_s"] / INNER_DT_S
        tot = tot_cs = 0.0
        for n in names:
            c = _med([r["cpu"][n] for r in rs])
            t = _med([r["cpu_total"][n] for r in rs])
            cs = _med([r["ctx"][n] for r in rs]) / ticks
            tot += c
            tot_cs += cs
            print(f"  {n:28s} {c:9.2f} {100 * c / wall:8.0f}% {t:11.2f} {1e6 * c / ticks:11.0f} "
                  f"{cs:13.1f}")
        print(f"  {'sum':28s} {tot:9.2f} {100 * tot / wall:8.0f}% {'':11s} "
              f"{1e6 * tot / ticks:11.0f} {tot_cs:13.1f}   (of {os.cpu_count()} CPUs = "
              f"{100 * os.cpu_count()}%)")
    for key, label in (("compose", "composed"), ("inprocess", "in-process")):
        if key in results:
            rs = results[key]
            c = _med([next(iter(r["cpu"].values())) for r in rs])
            print(f"{label}: {c:.2f} CPU s in the one process "
                  f"({1e6 * c / (rs[0]['sim_s'] / INNER_DT_S):.0f} us per tick)")
    for key, label in (("pingpong", "ping-pong (CDR)"),
                       ("pingpong_unpinned", "ping-pong (CDR, unpinned)"),
                       ("pingpong_rt", "ping-pong (CDR, RT)"),
                       ("objects", "ping-pong (objects)")):
        if key in results:
            rs = results[key]
            resent = sum(r.get("resent", 0) for r in rs)
            print(f"{label}: round trip {_med([r['rtt_us'] for r in rs]):.0f} us (median); "
                  "CPU s " + ", ".join(f"{n} {_med([r['cpu'][n] for r in rs]):.2f}"
                                       for n in rs[0]["cpu"])
                  + (f"; {resent} round trips re-sent after 1 s without answer" if resent else ""))
    print(f"\nafter the run: {load_note()}")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
