# A small campaign (docs/campaigns.md): three controller pairs on the paper vehicle, calm and
# windy, random payload and vehicle, a wind escalation and the delay margin, 426 six-second
# trials: quad-sitl campaign config/campaigns/example.yaml --workers 2
# Every condition has the same factors (the wind and the delay are factors of the calm cells
# too, at 0), so each controller's trials form one family and fly as one batch.
name: example
description: >-
  ASMC-ADRC against the SE(3) and PID baselines on 6 s of the paper's take-off with one
  payload release at 3 s, over random payload mass, payload position, inertia, rotor
  effectiveness, odometry noise and initial position.
base: paper
scenario:                      # overrides merged on the base scenario
  duration_s: 6.0
  payload:
    events: [{t_s: 3.0, delta_kg: -1.5}]
  metrics: {steady_start_s: 1.5, exclude_after_event_s: 1.5}
seed: 2026                     # root entropy of every trial's SeedSequence
seeds: 8                       # trials per cell
chunk_size: 256
matrix:
  controllers: [asmc/adrc, se3/se3, pid/pid]
  levels:
    calm: {}
    windy:
      factors:
        wind_mean_m_s: {dist: uniform, low: [2.0, 0.0, 0.0], high: [4.0, 1.0, 0.0]}
        gust_sigma_m_s: {dist: constant, value: [0.5, 0.5, 0.25]}
factors:
  wind_mean_m_s: 0.0                                       # calm (the windy level overrides)
  gust_sigma_m_s: 0.0
  sensor_delay_s: 0.0                                      # the delay escalation sets it
  payload_ratio: {dist: uniform, low: 0.8, high: 1.2}      # initial payload and the release
  com_offset_m: {dist: normal, mean: 0.0, std: 0.01}       # per axis, clipped to +-1 m
  inertia_scale: {dist: uniform, low: 0.9, high: 1.1}
  thrust_scale: {dist: normal, mean: 1.0, std: 0.03}
  pos_noise_m: {dist: uniform, low: 0.0, high: 0.01}
  att_noise_rad: {dist: uniform, low: 0.0, high: 0.003}
  initial_position_m: {dist: uniform, low: [-0.1, -0.1, 0.0], high: [0.1, 0.1, 0.0]}
success:
  max_error_m: 0.5             # steady-state max position error, every axis
  max_attitude_deg: 20.0
  no_divergence: true
metrics: [rms_error_m, max_error_m, max_attitude_deg, flight_max_error_m, excursion_m,
          mass_error_kg, settle_s]
escalations:
  - name: wind                 # when does it fail: mean wind along x, level by level
    factor: wind_mean_m_s
    levels: [[0, 0, 0], [4, 0, 0], [8, 0, 0], [12, 0, 0]]
    threshold: 0.8
    seeds: 6
  - name: delay                # AdaptiveQuadBench: 0-0.5 s by 10 ms, failure at 1 m
    delay_margin: true
    seeds: 2
