"""ROS-free flight core: controllers, trajectories, scenarios and metrics (no rclpy here)."""
