# The realistic vehicle with the event-triggered least-squares mass estimator
# (docs/mass_estimation.md): no payload feed-forward, no bound on the disturbance.
base: realistic.yaml
name: realistic_reid
description: >-
  realistic.yaml with asmc.estimator reid and the payload feed-forward off: m_hat re-identified
  from the measured acceleration under the commanded thrust after each detected event.
feedforward_payload: false
asmc:
  estimator: reid
  gamma2: 0.0
  delta_max_n: 100.0
  thrust_lag_s: 0.025           # the rotors' time constant (motor_time_constant_s)
  # odom_delay_s: 0.005 (sensors.delay_s) with tilt_floor_frac 0.95 measured worse: m_hat
  # within 3.5-4.8 % after the 30 and 55 s events instead of 1.1-2.1 % (docs/mass_estimation.md)
  tilt_floor_frac: 0.8
  # odometry noise (2 cm/s at 100 Hz: 2.8 m/s^2 per differenced sample): a slower detector
  reid_detect_filter_s: 0.1
  reid_noise_sd_m_s2: 3.0       # 2.8 m/s^2 per differenced sample (1.5: m_hat 5.2 % low at 55 s)
# adrc.td_reference stays off here: the TD's acceleration of the noisy setpoint, fed forward,
# puts 1.1 N m RMS of chatter on the torques (measured on the shortened schedule)
