"""A user's own node: republishes the altitude of odom_outer as std_msgs/Float64 on altitude."""

import signal

import rclpy
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Float64


def main():
    # SIGINT (how the launcher stops a node): finish the callback in hand, then exit with 0
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(True))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = Node("altitude_node")
    pub = node.create_publisher(Float64, "altitude", 100)
    node.create_subscription(Odometry, "odom_outer",
                             lambda m: pub.publish(Float64(data=m.pose.pose.position.z)), 100)
    node.get_logger().info("altitude_node: up")
    while not stop:
        rclpy.spin_once(node, timeout_sec=0.1)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
