# quad_sim_node: the ROS 2 parameters that fly config/scenarios/paper.yaml (lockstep).
# Generated from the node's declarations by `.venv/bin/python -m quad_sitl.nodeparams`;
# do not edit (test/test_nodeparams.py compares). Comments: what ([lo, hi] unit).
#   ros2 run quad_control quad_sim_node --ros-args -r __ns:=/quad \
#     --params-file config/nodes/quad_sim_node.yaml
# Also for mujoco_sim_node (the same node name and parameters).
/**:
  ros__parameters:
    # take time from /clock (the simulator's) instead of the wall clock
    use_sim_time: false
    # scenario file or name
    scenario: paper
    # time mode (one of ['lockstep', 'realtime'])
    mode: lockstep
    # stop after this (0: the scenario's duration) ([0.0, 100000.0] s)
    duration_s: 0.0
    # lockstep starts once this many listen to odom and odom_outer together ([0, 100])
    expected_odom_subscribers: 2
    # lockstep starts once this many listen ([0, 100])
    expected_clock_subscribers: 4
    # give up if the graph is not up by then ([0.1, 3600.0] s)
    start_timeout_s: 60.0
    # lockstep: exit 3 if a step gets no wrench_cmd ([0.01, 3600.0] s)
    step_timeout_s: 10.0
    # lockstep: /clock rate (every subscriber costs each tick) ([0.1, 100000.0] Hz)
    clock_rate_hz: 20.0
    # lockstep: wait this long after the graph is up (discovery settles) before the first tick ([0.0, 60.0] s)
    start_delay_s: 0.5
    # lockstep: re-send the tick after this ([0.001, 60.0] s)
    resend_after_s: 0.5
    # publish wrench_applied at every odometry tick (for an ESO fed the applied torque), not only on outer ticks
    applied_every_tick: false
    # publish world -> <ns>/base_link on /tf (outer ticks, while someone listens), the rotor frames on /tf_static, the flown path and a vehicle marker
    publish_tf: true
    # lockstep: hold once the step at this sim time is answered, until set again (-1: no pause) ([-1.0, 100000.0] s)
    pause_at_s: -1.0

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
