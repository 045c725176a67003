"""ROS 2 plumbing shared by the nodes: topic names and QoS, message conversions, parameters,
the node main() skeleton. The mathematics stays in quad_control.core / quad_sim_node.core."""
