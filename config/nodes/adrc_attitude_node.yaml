# adrc_attitude_node: the ROS 2 parameters that fly config/scenarios/paper.yaml (lockstep).
# Generated from the node's declarations by `.venv/bin/python -m quad_sitl.nodeparams`;
# do not edit (test/test_nodeparams.py compares). Comments: what ([lo, hi] unit).
#   ros2 run quad_control adrc_attitude_node --ros-args -r __ns:=/quad \
#     --params-file config/nodes/adrc_attitude_node.yaml
# Realtime: -p mode:=realtime -p use_sim_time:=false.
/**:
  ros__parameters:
    # take time from /clock (the simulator's) instead of the wall clock
    use_sim_time: true
    # attitude controller (one of ['adrc', 'se3', 'pid', 'indi'])
    controller: adrc
    # ESO bandwidth omega_o ([0.1, 10000.0] rad/s)
    omega_o_rad_s: [70.0, 70.0, 80.0]
    # controller bandwidth ([0.1, 1000.0] rad/s)
    omega_c_rad_s: [20.0, 20.0, 20.0]
    # nominal I_ii; b_0 = 1 / I_ii ([1e-06, 10.0] kg m^2)
    inertia_kg_m2: [0.009506, 0.009506, 0.01658]
    # TD speed factor r ([0.001, 1000000.0] rad/s^2)
    td_r_rad_s2: [400.0, 400.0, 200.0]
    # TD filter horizon h0 ([1e-05, 1.0] s)
    td_h0_s: 0.01
    # |tau_i| limit ([0.0, 1000.0] N m)
    torque_max_nm: [5.0, 5.0, 5.0]
    # track the tracking differentiator's profile (P on x1, D on x2, its acceleration fed forward) instead of P on the raw setpoint: a setpoint step is followed without overshoot
    td_reference: false
    # with td_reference: feed the TD's acceleration forward (false: P on x1, D on x2 only, for a noisy setpoint whose differentiated profile would put chatter on the torques)
    td_feedforward: true
    # feed the ESO the torque the vehicle reports as applied (wrench_applied), not the one commanded
    use_applied_torque: false
    # time mode (one of ['lockstep', 'realtime'])
    mode: lockstep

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

    # odometry older than this is stale (realtime: wall clock) ([0.001, 60.0] s)
    failsafe.odom_timeout_s: 0.05
    # setpoints / reference older than this (node time) are stale ([0.001, 60.0] s)
    failsafe.setpoint_timeout_s: 0.05
    # lockstep: wall time a step waits for a missing input before it is declared silent (sim time does not advance meanwhile) ([0.01, 60.0] s)
    failsafe.lockstep_wait_s: 3.0
    # hold level at hover thrust this long, then descend ([0.0, 3600.0] s)
    failsafe.hold_s: 1.0
    # descent speed (velocity known) ([0.0, 10.0] m/s)
    failsafe.descent_rate_m_s: 0.5
    # k_v, vertical-speed feedback gain ([0.0, 100.0] 1/s)
    failsafe.descent_gain_1_s: 2.0
    # open-loop descent thrust / hover thrust (no velocity) ([0.5, 1.0])
    failsafe.descent_thrust_ratio: 0.95
    # consecutive fresh, valid inputs needed to leave the failsafe ([1, 100000])
    failsafe.recover_samples: 5

    # inner-loop rate = odometry rate ([1.0, 100000.0] Hz)
    rate_hz: 500.0
    # rate of the ASMC setpoints ([0.1, 100000.0] Hz)
    setpoint_rate_hz: 100.0
    # g, for the failsafe's hover thrust ([0.0, 30.0] m/s^2)
    gravity_m_s2: 9.81
