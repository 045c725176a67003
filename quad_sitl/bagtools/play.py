"""``quad-sitl play BAG``: publish a bag's messages with their recorded timing and QoS.

Each topic gets a publisher of its recorded type with the first of its recorded
``offered_qos_profiles`` (a bag without profiles: reliable, keep last 10, volatile); messages go
out as the recorded CDR bytes, in log-time order, the message logged at ``t`` at wall time
``(t - start - start_offset) / rate`` after the start, ``start`` being the bag's first log time.
``--topics`` plays a subset (on the bag's time line), ``--loop`` starts over at the end until
Ctrl-C / SIGTERM.

``--clock [HZ]`` publishes ``rosgraph_msgs/Clock`` on /clock at HZ (wall rate, default 100) with
the current bag time, as ``ros2 bag play --clock`` does, so that nodes with ``use_sim_time`` run on
the bag's time; the recorded /clock topic is then not played (it would fight the generated one).
For a lockstep bag the bag time *is* the sim time of the run (docs/bags.md), so a sim-time node
sees the stamps it would have seen live.

Messages published before a subscriber has matched are lost (volatile topics), as with any
publisher: ``--delay`` (default 0.5 s) waits for discovery after the publishers are created, and
``--wait-for-subscribers [TIMEOUT]`` first waits until every played topic has a subscriber.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

from quad_common.ros import interface
from quad_sitl.bag import BagError, default_qos_profile, get_message_class, qos_to_rclpy
from quad_sitl.bagtools.source import open_bag
from quad_sitl.progress import progress_printer


def plan(reader, topics=None, clock=False):
    """``(selected topics [(name, type, profile)], start_ns)``; raises BagError on bad input."""
    names = {t.name: t for t in reader.topics}
    if topics:
        unknown = [t for t in topics if t not in names]
        if unknown:
            raise BagError(f"topic(s) not in bag {reader.path}: {', '.join(unknown)} "
                           f"(it has {', '.join(sorted(names))})")
        chosen = [names[t] for t in dict.fromkeys(topics)]
    else:
        chosen = list(names.values())
    if clock:
        chosen = [t for t in chosen if t.name != interface.CLOCK]
    out = []
    for t in chosen:
        get_message_class(t.type)  # unknown type: BagError
        profile = t.offered_qos_profiles[0] if t.offered_qos_profiles else default_qos_profile()
        out.append((t.name, t.type, profile))
    if not out:
        raise BagError(f"bag {reader.path}: nothing to play")
    start = reader.metadata.get("starting_time", {}).get("nanoseconds_since_epoch")
    if not isinstance(start, int) or start >= 2**63 - 1:
        start = None
    return out, start


def _adapt(profile):
    """rclpy QoS of a recorded profile; unset (0) or 'infinite' durations become defaults."""
    from rclpy.duration import Duration

    p = qos_to_rclpy(profile)
    inf = 2**63 - 1
    for attr in ("deadline", "lifespan", "liveliness_lease_duration"):
        if getattr(p, attr).nanoseconds >= inf:
            setattr(p, attr, Duration(nanoseconds=0))
    return p


def main_play(bag, *, rate=1.0, start_offset=0.0, topics=None, loop=False, clock=None,
              delay=0.5, wait_for_subscribers=None, domain_id=None, quiet=False) -> int:
    """``quad-sitl play``: publish ``bag`` (see the module docstring); ``clock``: the /clock rate
    in Hz (None: no /clock), ``wait_for_subscribers``: a timeout in s (None: do not wait)."""
    if not (float(rate) > 0.0) or float(rate) == float("inf"):
        raise BagError(f"--rate {rate!r}: must be a positive number")
    rate = float(rate)
    if not (start_offset >= 0.0):
        raise BagError(f"--start-offset {start_offset!r}: must be >= 0")
    if clock is not None and not (clock > 0.0):
        raise BagError(f"--clock {clock!r}: the /clock rate must be > 0 Hz")
    reader = open_bag(bag)
    if reader.truncated:
        print(f"quad-sitl play: warning: bag {reader.path} is truncated "
              f"({'; '.join(reader.problems)}): playing its complete messages", file=sys.stderr)
    selected, start = plan(reader, topics, clock=clock is not None)
    names = [n for n, _, _ in selected]
    # the selected messages, read before playing: decompressing a chunk takes tens of ms, which
    # would show as a hole in the timing if done on the way
    base_off = int(round(start_offset * 1e9))
    msgs = [(m.log_time_ns, m.topic, m.data) for m in reader.messages(names)]
    if start is None:
        start = msgs[0][0] if msgs else 0
    base = start + base_off
    msgs = [m for m in msgs if m[0] >= base]
    if not msgs:
        raise BagError(f"--start-offset {start_offset:g} s: no message of the selected "
                       f"topics from there on in bag {reader.path}")
    end = msgs[-1][0]

    import rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions
    from rosgraph_msgs.msg import Clock

    domain = domain_id
    if domain is None and os.environ.get("ROS_DOMAIN_ID"):
        domain = int(os.environ["ROS_DOMAIN_ID"])
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    ctx = rclpy.context.Context()
    kw = {"domain_id": domain} if domain is not None else {}
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO, **kw)
    stop = threading.Event()

    def on_signal(signum, _frame):
        stop.set()

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    node = Node("quad_sitl_player", context=ctx)
    pubs = {}
    try:
        for name, type_str, profile in selected:
            pubs[name] = node.create_publisher(get_message_class(type_str), name,
                                               _adapt(profile))
        pub_clock = None
        if clock is not None:
            pub_clock = node.create_publisher(Clock, interface.CLOCK, interface.CLOCK_QOS)
        total_s = max(end - base, 0) * 1e-9
        prog = None if quiet else progress_printer(total_s, label="play")
        print(f"quad-sitl play: {reader.path}: {len(pubs)} topics from t = "
              f"{(base - start) * 1e-9:.3f} s, rate {rate:g}"
              + (f", /clock at {clock:g} Hz" if pub_clock else "")
              + (", looping" if loop else ""), flush=True)
        wait = wait_for_subscribers
        if wait is not None:
            deadline = time.monotonic() + max(float(wait), 0.0)
            alone = list(pubs)
            while alone and not stop.is_set() and time.monotonic() < deadline:
                alone = [n for n, p in pubs.items() if p.get_subscription_count() == 0]
                stop.wait(0.05)
            if alone:
                print(f"quad-sitl play: warning: no subscriber after {wait:g} s on "
                      f"{', '.join(alone)}; playing anyway", file=sys.stderr)
        if delay > 0:
            stop.wait(delay)
        n_sent, loops, t_wall0, last = 0, 0, time.monotonic(), None
        clock_msg = Clock()
        period = 1.0 / clock if pub_clock else None
        while not stop.is_set():
            loops += 1
            t0 = time.monotonic()
            next_clock = t0
            last_prog = t0
            for log_ns, topic, data in msgs:
                target = t0 + (log_ns - base) * 1e-9 / rate
                while not stop.is_set():
                    now = time.monotonic()
                    if pub_clock is not None and now >= next_clock:
                        bag_ns = base + int((now - t0) * rate * 1e9)
                        clock_msg.clock.sec, clock_msg.clock.nanosec = divmod(bag_ns, 10**9)
                        pub_clock.publish(clock_msg)
                        next_clock += period
                        if next_clock < now:  # fell behind: do not burst
                            next_clock = now + period
                    if now >= target:
                        break
                    wake = min(target, next_clock) if pub_clock is not None else target
                    stop.wait(max(0.0, wake - now))
                if stop.is_set():
                    break
                pubs[topic].publish(data)
                n_sent += 1
                last = log_ns
                if prog is not None and target - last_prog > 1.0:
                    last_prog = target
                    prog((log_ns - base) * 1e-9, time.monotonic() - t0)
            if pub_clock is not None and last is not None and not stop.is_set():
                clock_msg.clock.sec, clock_msg.clock.nanosec = divmod(last, 10**9)
                pub_clock.publish(clock_msg)
            if not loop:
                break
        wall = time.monotonic() - t_wall0
        if prog is not None and not stop.is_set():
            prog(total_s, wall)
        how = "stopped" if stop.is_set() else "done"
        print(f"quad-sitl play: {how}: {n_sent} messages on {len(pubs)} topics in {wall:.1f} s "
              f"wall ({loops} pass{'es' if loops > 1 else ''}, rate {rate:g})", flush=True)
        time.sleep(0.2)  # let reliable writers deliver the last samples
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    return 0
