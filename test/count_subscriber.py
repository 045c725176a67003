"""An independent subscriber for the play tests: counts the messages that arrive per topic.

    python test/count_subscriber.py --domain 17 --idle 2 --timeout 60 \
        /chatter=std_msgs/msg/String[:reliability=reliable,durability=volatile,history=keep_all]

Prints ``READY`` once its subscriptions exist, then, after ``--idle`` seconds without a message
(once one arrived) or at ``--timeout``, one JSON line ``{topic: count}`` and exits 0. Uses only
rclpy (its own process, its own context), none of quad_sitl's player code.
"""

import argparse
import importlib
import json
import sys
import time

import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions


def _cls(type_name):
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def _qos(spec):
    kw = dict(item.split("=", 1) for item in spec.split(",") if item)
    history = HistoryPolicy[kw.get("history", "keep_all").upper()]
    return QoSProfile(history=history, depth=int(kw.get("depth", 1000)),
                      reliability=ReliabilityPolicy[kw.get("reliability", "reliable").upper()],
                      durability=DurabilityPolicy[kw.get("durability", "volatile").upper()])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--idle", type=float, default=2.0)
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("topics", nargs="+", help="NAME=pkg/msg/Type[:qos]")
    a = ap.parse_args()
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=a.domain, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("count_subscriber", context=ctx)
    counts, last = {}, [None]

    def cb(topic):
        def on(_msg):
            counts[topic] = counts.get(topic, 0) + 1
            last[0] = time.monotonic()
        return on

    for spec in a.topics:
        name, rest = spec.split("=", 1)
        type_name, _, qos = rest.partition(":")
        counts[name] = 0
        node.create_subscription(_cls(type_name), name, cb(name), _qos(qos))
    ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    print("READY", flush=True)
    t_end = time.monotonic() + a.timeout
    while time.monotonic() < t_end:
        ex.spin_once(timeout_sec=0.05)
        if last[0] is not None and time.monotonic() - last[0] > a.idle:
            break
    print(json.dumps(counts), flush=True)
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)
    return 0


if __name__ == "__main__":
    sys.exit(main())
