# trajectory_node: the ROS 2 parameters that fly config/scenarios/paper.yaml (lockstep).
# Generated from the node's declarations by `.venv/bin/python -m quad_sitl.nodeparams`;
# do not edit (test/test_nodeparams.py compares). Comments: what ([lo, hi] unit).
#   ros2 run quad_control trajectory_node --ros-args -r __ns:=/quad \
#     --params-file config/nodes/trajectory_node.yaml
# Realtime: -p mode:=realtime -p use_sim_time:=false.
/**:
  ros__parameters:
    # take time from /clock (the simulator's) instead of the wall clock
    use_sim_time: true
    # scenario whose trajectory to fly
    scenario: paper
    # time mode (one of ['lockstep', 'realtime'])
    mode: lockstep
    # reference rate (= the ASMC rate) ([0.1, 10000.0] Hz)
    rate_hz: 100.0
    # lockstep: publish references this far ahead of /clock ([0.0, 60.0] s)
    lead_s: 0.2

    # largest |x|, |y|, |z| accepted ([1.0, 10000000.0] m)
    validation.max_abs_position_m: 1000.0
    # largest |v| component accepted ([0.1, 100000.0] m/s)
    validation.max_abs_velocity_m_s: 100.0
    # largest |a| component accepted (references) ([0.1, 100000.0] m/s^2)
    validation.max_abs_acceleration_m_s2: 100.0
    # largest |body rate| component accepted ([0.1, 10000.0] rad/s)
    validation.max_abs_rate_rad_s: 50.0
    # accepted | |q| - 1 | (quaternions are normalised) ([1e-12, 0.5])
    validation.quaternion_norm_tolerance: 0.001
    # largest thrust accepted ([0.1, 1000000.0] N)
    validation.max_thrust_n: 1000.0
    # largest |torque| component accepted ([0.01, 100000.0] N m)
    validation.max_abs_torque_nm: 100.0
