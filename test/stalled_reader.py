"""Writer and reader for test_fastdds_profile: a reliable stream at 1 kHz with the contract's
control QoS, and a reader that reports how late the messages came.

    python test/stalled_reader.py write SECONDS   # waits for its reader, publishes, prints "sent N"
    python test/stalled_reader.py read SECONDS    # prints READY, then one JSON line at the end

Each message carries its sequence number and the writer's monotonic time of sending (one machine:
one clock). Uses rclpy only, in its own process; the environment (ROS_DOMAIN_ID, the Fast DDS
profile) is the caller's.
"""

import json
import sys
import time

import rclpy
from std_msgs.msg import Float64MultiArray

from quad_common.ros import interface

TOPIC = "/stalled_reader_test"


def write(seconds):
    node = rclpy.create_node("stall_writer")
    pub = node.create_publisher(Float64MultiArray, TOPIC, interface.CONTROL_QOS)
    deadline = time.monotonic() + 30.0
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.3)
    k, end = 0, time.monotonic() + seconds
    while time.monotonic() < end:
        pub.publish(Float64MultiArray(data=[float(k), time.monotonic()]))
        k += 1
        time.sleep(0.001)
    print(f"sent {k}", flush=True)
    time.sleep(4.0)  # stay for the repairs


def read(seconds):
    node = rclpy.create_node("stall_reader")
    got = []
    node.create_subscription(Float64MultiArray, TOPIC,
                             lambda m: got.append((int(m.data[0]), m.data[1], time.monotonic())),
                             interface.CONTROL_QOS)
    print("READY", flush=True)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    seqs = {k for k, _, _ in got}
    late = [r - s for _, s, r in got]
    print(json.dumps({"received": len(got),
                      "missing": (max(seqs) + 1 - len(seqs)) if seqs else None,
                      "max_latency_s": max(late) if late else None}), flush=True)


if __name__ == "__main__":
    rclpy.init()
    {"write": write, "read": read}[sys.argv[1]](float(sys.argv[2]))
    rclpy.try_shutdown()
