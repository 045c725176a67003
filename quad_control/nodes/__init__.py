"""The controller-side ROS 2 nodes: trajectory, ASMC position, ADRC attitude."""
