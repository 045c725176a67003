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
  # 80 s release overshoot / X, Y steady state (docs/mass_estimation.md): 0.8 11.0 deg,
  # 20.9 / 17.2 mm; 0.99 8.8 deg, 16.0 / 14.6 mm (7.8 deg with the ADRC's td_reference below)
  tilt_floor_frac: 0.99
  # after the thrust dip of a release (U_1z below half the hover thrust), for 0.6 s: the
  # horizontal command is its new equilibrium (-Delta_hat, reached at once) plus at most 2 deg
  # of tilt, that deviation moving at most 0.3 rad/s (and released at that rate): 80 s overshoot
  # 7.8 -> 2.8 deg, X/Y transient 33/34 -> 71/78 mm (docs/mass_estimation.md)
  tilt_margin_rad: 0.035
  tilt_rate_rad_s: 0.3
  tilt_margin_s: 0.6
  # odometry noise (2 cm/s at 100 Hz: 2.8 m/s^2 per differenced sample): a slower detector
  reid_detect_filter_s: 0.1
  reid_noise_sd_m_s2: 3.0       # 2.8 m/s^2 per differenced sample (1.5: m_hat 5.2 % low at 55 s)
adrc:
  # P on the TD's profile x1, D on x2: the 80 s release overshoot 8.8 -> 7.8 deg. Without its
  # acceleration fed forward: that of the noisy setpoint put 1.1 N m RMS of chatter on the
  # torques (measured on the shortened schedule)
  td_reference: true
  td_feedforward: false
