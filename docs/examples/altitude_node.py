"""A user's own node: republishes the altitude of odom_outer as std_msgs/Float64 on altitude."""

import rclpy
from nav_msgs.msg import Odometry
from rclpy.node import Node
from std_msgs.msg import Float64


def main():
    rclpy.init()
    node = Node("altitude_node")
    pub = node.create_publisher(Float64, "altitude", 100)
    node.create_subscription(Odometry, "odom_outer",
                             lambda m: pub.publish(Float64(data=m.pose.pose.position.z)), 100)
    node.get_logger().info("altitude_node: up")
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass


if __name__ == "__main__":
    main()
