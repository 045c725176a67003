"""ROS-free vehicle model: rigid-body dynamics, rotors, payload, disturbances, RK4 plant, and
``vehicle_sim`` (the vehicle the simulator node and the in-process runner fly)."""
