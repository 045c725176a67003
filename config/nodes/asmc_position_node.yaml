# asmc_position_node: the ROS 2 parameters that fly config/scenarios/paper.yaml (lockstep).
# Generated from the node's declarations by `.venv/bin/python -m quad_sitl.nodeparams`;
# do not edit (test/test_nodeparams.py compares). Comments: what ([lo, hi] unit).
#   ros2 run quad_control asmc_position_node --ros-args -r __ns:=/quad -r odom:=odom_outer \
#     --params-file config/nodes/asmc_position_node.yaml
# Realtime: -p mode:=realtime -p use_sim_time:=false (and no remap).
/**:
  ros__parameters:
    # take time from /clock (the simulator's) instead of the wall clock
    use_sim_time: true
    # position controller (one of ['asmc', 'se3', 'pid'])
    controller: asmc
    # Lambda, sliding-surface slope ([0.001, 100.0] 1/s)
    lambda_: [2.0, 2.0, 7.0]
    # K, reaching gain ([0.0, 1000.0] 1/s)
    k: [4.0, 4.0, 16.0]
    # Gamma_1, Delta_1 adaptation gain ([0.0, 10000.0] N/m)
    gamma1: [20.0, 20.0, 300.0]
    # gamma_2, mass adaptation gain ([0.0, 1000.0] kg s/m^2)
    gamma2: 0.8
    # m_min, projection lower bound ([0.01, 1000.0] kg)
    mass_min_kg: 0.875
    # m_max, projection upper bound ([0.01, 1000.0] kg)
    mass_max_kg: 5.0
    # g ([0.0, 30.0] m/s^2)
    gravity_m_s2: 9.81
    # largest tilt of U_1 from vertical ([0.01, 1.5] rad)
    max_tilt_rad: 0.6
    # floor of U_1z (keeps the extraction defined) ([0.001, 1000.0] N)
    min_thrust_n: 0.5
    # largest collective thrust |U_1| (the rotors' limit) ([0.001, 100000.0] N)
    max_thrust_n: 1000.0
    # bound on each component of Delta_1_hat ([0.0, 10000.0] N)
    delta_max_n: 1.0
    # m_hat at start (clipped to bounds) ([0.01, 1000.0] kg)
    initial_mass_kg: 3.875
    # gamma_2 multiplier after a detected payload event (1: off) ([1.0, 1000.0])
    event_gamma2_boost: 1.0
    # |s_z| above this marks a payload event ([0.001, 100.0] m/s)
    event_threshold_m_s: 0.1
    # how long the boost lasts after |s_z| last exceeded the threshold ([0.0, 60.0] s)
    event_window_s: 2.0
    # U_1z is at least this fraction of the hover thrust m_hat g - Delta_hat_z (0: only min_thrust_n) ([0.0, 1.0])
    thrust_floor_frac: 0.0
    # the tilt of the attitude setpoint is that of U_1 with U_1z >= this fraction of the hover thrust m_hat g - Delta_hat_z (0: the paper's extraction) ([0.0, 1.0])
    tilt_floor_frac: 0.0
    # for tilt_margin_s after a thrust dip (U_1z below half the hover thrust), U_1's horizontal part is its equilibrium m_hat xi_d'' - Delta_hat plus at most this tilt (tan, of the hover thrust) (0: off) ([0.0, 1.5] rad)
    tilt_margin_rad: 0.0
    # with tilt_margin_rad: that deviation (tan, per world axis) moves at most this fast, also after the window until it has caught up (0: no limit) ([0.0, 100.0] rad/s)
    tilt_rate_rad_s: 0.0
    # tilt_margin_rad: how long after U_1z was last below half the hover thrust ([0.0, 60.0] s)
    tilt_margin_s: 1.0
    # mass estimator: paper (sliding-variable gradient), composite (+ prediction error, Slotine-Li), reid (event-triggered least squares re-identification) (one of ['paper', 'composite', 'reid'])
    estimator: paper
    # transport delay of the odometry, as the estimator models it (at most one outer period) ([0.0, 1.0] s)
    odom_delay_s: 0.0
    # first-order lag of the applied thrust behind the command, as the estimator models it (0: none) ([0.0, 1.0] s)
    thrust_lag_s: 0.0
    # composite: weight of the prediction error (per unit mass, m/s^2) beside s in both adaptive laws ([0.0, 100.0] s)
    composite_gain: 0.0
    # reid: |filtered unexplained vertical acceleration| above this opens a window ([0.001, 1000.0] m/s^2)
    reid_threshold_m_s2: 1.5
    # reid: time constant of the residual filter of the detector ([0.0, 10.0] s)
    reid_detect_filter_s: 0.03
    # reid: length of the re-identification window after the residual last exceeded the threshold ([0.0, 60.0] s)
    reid_window_s: 1.0
    # reid: standard deviation of the mass step assumed at a reset (covariance resetting) ([1e-06, 1000.0] kg)
    reid_mass_sd_kg: 2.0
    # reid: standard deviation of the force step assumed at a reset (the wind is smooth: small) ([1e-06, 1000.0] N)
    reid_force_sd_n: 0.5
    # reid: noise of one measured acceleration sample (weights the data against the prior) ([1e-06, 1000.0] m/s^2)
    reid_noise_sd_m_s2: 1.0
    # reid: forgetting time constant inside a window (0: none, plain least squares) ([0.0, 1000.0] s)
    reid_forget_s: 0.0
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

    # outer-loop rate ([0.1, 10000.0] Hz)
    rate_hz: 100.0
    # step m_hat by the mass change reported on payload/inertia (a known payload event)
    feedforward_payload: false
