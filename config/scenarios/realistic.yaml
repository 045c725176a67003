# The paper's scenario on a vehicle closer to a real one (every option of the paper's ideal model
# turned on), flown through the same controllers. Where each value comes from: the comments, and
# docs/tuning.md "Realistic vehicle".
base: paper.yaml
name: realistic
description: >-
  The paper's helix and payload schedule on rotors with 25 ms lag and 0 <= Omega <= Omega_max
  (max thrust twice the heaviest take-off weight), an off-centre payload, mean wind with Dryden
  gusts besides the paper's sinusoids, and odometry with noise, bias and a 5 ms delay.
vehicle:
  actuator_model: rotors
  rotor_speed_min_rad_s: 0.0
  # 4 b Omega_max^2 = 76 N = 2.0 x the heaviest take-off weight (3.875 kg x 9.81 = 38 N):
  # the thrust-to-weight ratio of a loaded cargo multirotor
  rotor_speed_max_rad_s: 1327.0
  # 25 ms: the mechanical time constant of a 10-13 in propeller on its motor (20-30 ms typical)
  motor_time_constant_s: 0.025
payload:
  # the payload hangs 8 cm below the centre and 1 cm off to the front-right: moves the centre of
  # gravity (a weight moment of up to 0.4 N m at 3 kg) and adds m_p (|r|^2 E - r r^T) of inertia
  offset_b_m: [0.01, -0.01, -0.08]
disturbances:
  force:                         # world frame, N: the paper's sinusoids, kept
    - {amplitude: [1.0, 1.0, 1.0], omega_rad_s: 0.1}
  torque:                        # body frame, N m: the paper's roll/pitch; yaw 0.05 N m, a third
    # of the yaw authority d T / b = 0.0176 T at the lightest mass (0.15 N m at 0.875 kg; the
    # paper's 0.5 N m needs T >= 28 N, i.e. m >= 2.9 kg). Yaw is the rotors' last priority: with
    # the roll/pitch torques that the gusts and the payload moment ask for, 0.1 N m is already
    # more than is left at 0.875 kg, and yaw runs away (measured).
    - {amplitude: [0.3, 0.3, 0.05], omega_rad_s: 0.1}
  wind:
    mean_m_s: [2.0, 1.0, 0.0]    # a light breeze (Beaufort 2: 1.6-3.3 m/s)
    # Dryden low altitude (MIL-F-8785C, h = 6 m): sigma_w = 0.1 W_20 with W_20 ~ 2.5 m/s;
    # sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h[ft])^0.4 = 1.9 sigma_w
    sigma_m_s: [0.5, 0.5, 0.25]
    length_scale_m: [44.0, 44.0, 6.0]   # L_u = L_v = h / (0.177 + 0.000823 h)^1.2, L_w = h
    airspeed_m_s: 2.2
    drag_area_m2: [0.1, 0.1, 0.15]      # C_d A of a 0.45 m frame with a boxed payload
    seed: 1
# a cargo drone commands its own gripper: m_hat is stepped by the known mass change at each
# event (in the graph: from payload/inertia, docs/interfaces.md). Without it the figures still
# hold, with a larger 80 s transient (docs/tuning.md "Realistic vehicle").
feedforward_payload: true
sensors:
  # a motion-capture / RTK-GNSS + IMU state estimate
  pos_noise_m: 0.01              # 1 cm
  vel_noise_m_s: 0.02            # 2 cm/s
  att_noise_rad: 0.0035          # 0.2 deg
  rate_noise_rad_s: 0.005        # gyro white noise at 500 Hz
  att_bias_rad: [0.0017, -0.0017, 0.0]   # 0.1 deg of residual misalignment
  rate_bias_rad_s: [0.002, -0.002, 0.001]
  delay_s: 0.005                 # 5 ms transport delay
  seed: 1
asmc:
  max_thrust_n: 70.0             # 76 N of the rotors less a margin for the torques
  # z softer than paper.yaml's (7, 16, 300): with 1 cm / 2 cm/s of odometry noise those put
  # +-5 N of noise on the thrust of the 0.875 kg vehicle, whose rotors then have no roll/pitch/yaw
  # authority left when the thrust dips (measured: divergence after the 80 s release)
  # x, y softer too (paper.yaml: 2, 4): 0.5 cm more error at the stated noise, but the design
  # then holds 10 ms of delay or twice the noise, which (2, 4) does not (docs/tuning.md)
  lambda_: [1.5, 1.5, 3.0]
  k: [2.5, 2.5, 6.0]
  gamma1: [20.0, 20.0, 100.0]
  delta_max_n: 2.0               # the known bound of F_ext: 1 N of sinusoid + up to ~0.6 N of wind
adrc:
  # the 25 ms rotor lag: omega_c 20 rad/s (paper.yaml) is unstable, 13 is marginal, 6-10 work
  omega_o_rad_s: [40.0, 40.0, 40.0]
  omega_c_rad_s: [8.0, 8.0, 8.0]
  torque_max_nm: [2.0, 2.0, 0.3]
  use_applied_torque: true       # the ESO integrates the torque the lagged rotors applied
