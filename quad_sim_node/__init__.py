"""quad_sim_node: the simulated vehicle (plant) of quad_control.

``quad_sim_node.core`` is plain Python + numpy (no ROS); ``quad_sim_node.node`` wraps it in rclpy.
The controllers in ``quad_control`` never import this package: a vehicle bridge can replace it.
"""
