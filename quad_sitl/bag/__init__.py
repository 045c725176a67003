"""Write and read ROS 2 bags in rosbag2's (Jazzy) MCAP folder layout, without rosbag2.

A bag is a folder ``<name>/`` holding ``metadata.yaml`` (rosbag2 metadata version 9) and
``<name>_0.mcap`` (MCAP, profile ``ros2``, ``ros2msg`` schemas, ``cdr`` messages). Bags
written here open in ``ros2 bag info/play``, Foxglove, ``rosbags`` and ``mcap_ros2``; bags
written by those tools open here.

Quick use (all times are integer nanoseconds)::

    from rclpy.serialization import serialize_message
    from quad_sitl.bag import BagReader, BagWriter

    with BagWriter("/tmp/run1") as bag:
        bag.create_topic("/odom", "nav_msgs/msg/Odometry")
        bag.write("/odom", serialize_message(odom), log_time_ns=t_ns)

    reader = BagReader("/tmp/run1")
    for msg in reader.messages(topics=["/odom"]):
        odom = msg.deserialize()          # rclpy message, needs rclpy
"""

from .msgdefs import (
    BagError,
    MessageDefinition,
    MessageDefinitionSource,
    get_message_definition,
    get_type_hash,
    parse_msg_fields,
)
from .qos import (
    default_qos_profile,
    make_qos_profile,
    normalize_qos_profile,
    qos_from_rclpy,
    qos_profiles_from_yaml,
    qos_profiles_to_yaml,
    qos_to_rclpy,
)
from .reader import (
    BagMessage,
    BagReader,
    BagTruncatedWarning,
    TopicInfo,
    deserialize_message,
    get_message_class,
)
from .writer import BagWriter

__all__ = [
    "BagError",
    "BagMessage",
    "BagReader",
    "BagTruncatedWarning",
    "BagWriter",
    "MessageDefinition",
    "MessageDefinitionSource",
    "TopicInfo",
    "default_qos_profile",
    "deserialize_message",
    "get_message_class",
    "get_message_definition",
    "get_type_hash",
    "make_qos_profile",
    "normalize_qos_profile",
    "parse_msg_fields",
    "qos_from_rclpy",
    "qos_profiles_from_yaml",
    "qos_profiles_to_yaml",
    "qos_to_rclpy",
]
