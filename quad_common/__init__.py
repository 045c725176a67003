"""quad_common: what the controllers (quad_control) and the vehicle (quad_sim_node) share.

The bottom layer: it imports nothing else of this project. ROS-free mathematics and rules
(array back-ends, parameter declarations, frames, input validation, the time grid, the scenario
file) and, in ``quad_common.ros``, the ROS plumbing of every node (the topic contract, CDR
conversions, parameters, the node skeleton). Both sides import it; neither imports the other.
"""
