"""ROS-free vehicle model: rigid-body dynamics, rotors, payload, disturbances, RK4 plant."""
