"""quad_control: ASMC position + ADRC attitude control of a quadrotor with a time-varying payload.

``quad_control.core`` is the ROS-free mathematics (numpy/floats only); the ROS nodes, launcher,
bag tools and command line sit beside it and call it.
"""

__version__ = "0.1.0"
