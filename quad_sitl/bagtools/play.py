"""``quad-sitl play BAG``: publish a bag's messages with their recorded timing and QoS.

Each topic gets a publisher of its recorded type with the first of its recorded
``offered_qos_profiles`` (a bag without profiles: reliable, keep last 10, volatile); messages go
out as the recorded CDR bytes, in log-time order, the message logged at ``t`` at wall time
``(t - start - start_offset) / rate`` after the start, ``start`` being the bag's first log time.
``--topics`` plays a subset (on the bag's time line), ``--exclude REGEX`` leaves out the topics
it matches, ``--remap FROM:=TO`` publishes a topic under another name, ``--playback-duration S``
stops after S seconds of bag time, ``--loop`` starts over at the end until Ctrl-C / SIGTERM, and
``--start-paused`` waits for the space bar (stdin a terminal) before the first message; space
pauses and resumes at any time.

The offered QoS is rosbag2's (:func:`quad_sitl.bag.qos.playback_qos_profile`: the recorded
offer with keep_last 10, which also turns the ``history: 3`` / ``depth: 0`` of metadata versions
<= 8 into a valid profile), or the topic's entry of ``--qos-profile-overrides-path FILE``
(rosbag2's YAML). A topic whose type is not installed is skipped with one warning, the rest plays.
At the end the player waits (at most 10 s) until reliable subscribers acknowledged everything.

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
import re
import signal
import sys
import threading
import time

from quad_common.ros import interface
from quad_sitl.bag import BagError, get_message_class, qos_to_rclpy
from quad_sitl.bag.qos import load_qos_overrides, playback_qos_profile
from quad_sitl.bagtools.keyboard import PauseControl
from quad_sitl.bagtools.source import open_bag
from quad_sitl.progress import progress_printer


def parse_remaps(remaps) -> dict[str, str]:
    """``["FROM:=TO", ...]`` -> ``{"/FROM": "/TO"}`` (names made absolute); BagError if bad."""
    out = {}
    for item in remaps or ():
        src, sep, dst = str(item).partition(":=")
        if not sep or not src.strip() or not dst.strip():
            raise BagError(f"--remap {item!r}: expected FROM:=TO, e.g. /quad/odom:=/odom")
        out[_absolute(src)] = _absolute(dst)
    return out


def _absolute(name: str) -> str:
    return "/" + name.strip().lstrip("/")


def plan(reader, topics=None, clock=False, *, exclude=None, remap=None, qos_overrides=None,
         warn=None):
    """What to play: ``(selected, start_ns)``.

    ``selected`` is ``[(name, type, profile, published_as)]``: the bag's topics, or only
    ``topics``; without those matching the regex ``exclude``, without /clock when ``clock``;
    a topic whose type is not installed is left out with one ``warn(line)`` each (as ros2 bag
    play does). ``profile`` is ``qos_overrides[name]`` if given, else
    :func:`quad_sitl.bag.qos.playback_qos_profile` of the recorded offers; ``published_as``
    is the name after ``remap`` (``{from: to}``, absolute names).

    Raises:
        BagError: an unknown topic in ``topics``, a bad regex, nothing left to play.
    """
    warn = warn or (lambda line: print(f"quad-sitl play: warning: {line}", file=sys.stderr))
    names = {t.name: t for t in reader.topics}
    if topics:
        unknown = [t for t in topics if t not in names]
        if unknown:
            raise BagError(f"topic(s) not in bag {reader.path}: {', '.join(unknown)} "
                           f"(it has {', '.join(sorted(names))})")
        chosen = [names[t] for t in dict.fromkeys(topics)]
    else:
        chosen = list(names.values())
    if exclude:
        try:
            rx = re.compile(exclude)
        except re.error as exc:
            raise BagError(f"--exclude {exclude!r}: not a regular expression ({exc})") from None
        chosen = [t for t in chosen if not rx.search(t.name)]
    if clock:
        chosen = [t for t in chosen if _absolute(t.name) != interface.CLOCK]
    overrides = {_absolute(k): v for k, v in (qos_overrides or {}).items()}
    unused = set(overrides) - {_absolute(t.name) for t in chosen}
    if unused:
        warn(f"QoS override(s) for topic(s) not played: {', '.join(sorted(unused))}")
    remap = remap or {}
    out, skipped = [], []
    for t in chosen:
        try:
            get_message_class(t.type)
        except BagError as exc:
            skipped.append((t.name, t.type, str(exc)))
            continue
        profile = overrides.get(_absolute(t.name))
        if profile is None:
            profile, mixed = playback_qos_profile(t.offered_qos_profiles)
            if mixed:
                warn(f"topic {t.name}: {mixed}")
        out.append((t.name, t.type, profile, remap.get(_absolute(t.name), t.name)))
    if not out:
        why = (" (no selected topic's type is installed: "
               + ", ".join(f"{n} {ty}" for n, ty, _ in skipped) + ")" if skipped else "")
        raise BagError(f"bag {reader.path}: nothing to play{why}")
    for name, _, why in skipped:  # one warning each; the rest plays
        warn(f"skipping topic {name}: {why}")
    start = (reader.metadata.get("starting_time") or {}).get("nanoseconds_since_epoch")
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


def _drain(pubs, stop, timeout_s=10.0):
    """Before the node goes: wait until the reliable writers' samples are acknowledged (at most
    ``timeout_s`` in all; what a burst of a bag written in a few microseconds needs), as
    ``ros2 bag play --wait-for-all-acked`` does; best-effort writers get 0.2 s."""
    from rclpy.duration import Duration
    from rclpy.qos import ReliabilityPolicy

    time.sleep(0.2)
    deadline = time.monotonic() + timeout_s
    for pub in pubs.values():
        if stop.is_set() or pub.qos_profile.reliability != ReliabilityPolicy.RELIABLE:
            continue
        left = deadline - time.monotonic()
        if left <= 0:
            break
        try:
            pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
        except Exception:  # noqa: BLE001 - an RMW without acks: the sleep above has to do
            pass


def main_play(bag, *, rate=1.0, start_offset=0.0, topics=None, loop=False, clock=None,
              delay=0.5, wait_for_subscribers=None, domain_id=None, quiet=False, exclude=None,
              remap=None, qos_profile_overrides_path=None, playback_duration=None,
              start_paused=False) -> int:
    """``quad-sitl play``: publish ``bag`` (see the module docstring); ``clock``: the /clock rate
    in Hz (None: no /clock), ``wait_for_subscribers``: a timeout in s (None: do not wait);
    ``exclude`` a regex of topics left out, ``remap`` ``["FROM:=TO", ...]``,
    ``qos_profile_overrides_path`` a rosbag2 QoS override file, ``playback_duration`` seconds
    of the bag to play, ``start_paused`` (space toggles on a terminal)."""
    if not (float(rate) > 0.0) or float(rate) == float("inf"):
        raise BagError(f"--rate {rate!r}: must be a positive number")
    rate = float(rate)
    if not (start_offset >= 0.0):
        raise BagError(f"--start-offset {start_offset!r}: must be >= 0")
    if clock is not None and not (clock > 0.0):
        raise BagError(f"--clock {clock!r}: the /clock rate must be > 0 Hz")
    duration = playback_duration
    if duration is not None and not (duration > 0.0):
        raise BagError(f"--playback-duration {duration!r}: must be > 0 seconds")
    remap = parse_remaps(remap)
    overrides = load_qos_overrides(qos_profile_overrides_path) if qos_profile_overrides_path \
        else None
    reader = open_bag(bag)
    if reader.truncated:
        print(f"quad-sitl play: warning: bag {reader.path} is truncated "
              f"({'; '.join(reader.problems)}): playing its complete messages", file=sys.stderr)
    selected, start = plan(reader, topics, clock=clock is not None, exclude=exclude,
                           remap=remap, qos_overrides=overrides)
    names = [n for n, _, _, _ in selected]
    # the selected messages, read before playing: decompressing a chunk takes tens of ms, which
    # would show as a hole in the timing if done on the way
    base_off = int(round(start_offset * 1e9))
    msgs = [(m.log_time_ns, m.topic, m.data) for m in reader.messages(names)]
    if start is None:
        start = msgs[0][0] if msgs else 0
    elif msgs and msgs[0][0] < start:
        early = sum(1 for m in msgs if m[0] < start)
        print(f"quad-sitl play: warning: metadata.yaml's starting_time is "
              f"{start - msgs[0][0]} ns after the first message; playing from the first "
              f"message (ros2 bag play would skip the {early} earlier ones)", file=sys.stderr)
        start = msgs[0][0]
    base = start + base_off
    msgs = [m for m in msgs if m[0] >= base]
    if duration is not None:
        stop_ns = base + int(round(duration * 1e9))
        msgs = [m for m in msgs if m[0] <= stop_ns]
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
        for name, type_str, profile, out_name in selected:
            try:
                pubs[name] = node.create_publisher(get_message_class(type_str), out_name,
                                                   _adapt(profile))
            except Exception as exc:  # noqa: BLE001 - rclpy's RCLError & co: skip, as ros2 bag
                print(f"quad-sitl play: warning: skipping topic {name}: cannot create its "
                      f"publisher ({type(exc).__name__}: {' '.join(str(exc).split())[:200]})",
                      file=sys.stderr)
        if not pubs:
            raise BagError(f"bag {reader.path}: no publisher could be created")
        msgs = [m for m in msgs if m[1] in pubs]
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
        pause = PauseControl(paused=bool(start_paused), stop=stop)
        if pause.paused:
            print("quad-sitl play: paused" + (" (space: resume/pause)" if pause.interactive
                                             else " (stdin is not a terminal: Ctrl-C to stop)"),
                  flush=True)
        pause.start()
        n_sent, loops, t_wall0, last = 0, 0, time.monotonic(), None
        clock_msg = Clock()
        period = 1.0 / clock if pub_clock else None
        while not stop.is_set():
            loops += 1
            t0 = time.monotonic()
            next_clock = t0
            last_prog = t0
            for log_ns, topic, data in msgs:
                if pause.paused:  # the bag clock stands still while paused
                    t0 += pause.wait_resumed()
                    next_clock = time.monotonic()
                target = t0 + (log_ns - base) * 1e-9 / rate
                while not stop.is_set():
                    if pause.paused:
                        t0 += pause.wait_resumed()
                        target = t0 + (log_ns - base) * 1e-9 / rate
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
                    stop.wait(min(0.1, max(0.0, wake - now)))  # 0.1: pause reacts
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
        _drain(pubs, stop)
    finally:
        if "pause" in locals():
            pause.close()
        for s, h in old.items():
            signal.signal(s, h)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    return 0
