# The README's campaign (issue 17): ASMC-ADRC against the SE(3) and PID baselines on the
# realistic vehicle (config/scenarios/realistic.yaml: rotor lag and limits, off-centre payload,
# mean wind with Dryden gusts, noisy, biased and delayed odometry), 1000 seeds per controller:
#   nice -n 10 quad-sitl campaign config/campaigns/realistic_baselines.yaml --workers 2
# Shortened to the first payload release (30 s) and its transient, so that the 3000 trials fit
# in a shared 2-core machine's quarter hour; every trial draws its own gusts and odometry noise.
# Every factor is one a scenario file can say (no initial state, no thrust_scale), so any trial
# can be re-flown through the node graph: --through-graph K.
name: realistic_baselines
description: >-
  ASMC-ADRC against the SE(3) and PID baselines on the first 40 s of the realistic vehicle's
  helix (rotor lag and limits, off-centre payload, wind with Dryden gusts, noisy biased delayed
  odometry) with the payload release at 30 s, over random payload mass and position, inertia,
  rotor time constant, mean wind and odometry delay.
base: realistic
scenario:
  duration_s: 40.0
  payload:
    events: [{t_s: 30.0, delta_kg: -1.5}]   # the realistic schedule's first release
  metrics: {steady_start_s: 15.0, exclude_after_event_s: 5.0}
seed: 2027
seeds: 1000
chunk_size: 500
matrix:
  controllers: [asmc/adrc, se3/se3, pid/pid]
factors:
  payload_ratio: {dist: uniform, low: 0.8, high: 1.2}      # initial payload and the release
  com_offset_m: {dist: normal, mean: 0.0, std: 0.01}       # per axis, on the realistic offset
  inertia_scale: {dist: uniform, low: 0.9, high: 1.1}
  rotor_time_constant_s: {dist: uniform, low: 0.02, high: 0.03}
  wind_mean_m_s: {dist: uniform, low: [1.0, 0.0, 0.0], high: [3.0, 2.0, 0.0]}
  sensor_delay_s: {dist: uniform, low: 0.0, high: 0.01}
success:
  max_error_m: 0.1             # steady-state max position error, every axis
  max_attitude_deg: 10.0
  no_divergence: true
metrics: [rms_error_m, max_error_m, max_attitude_deg, flight_max_error_m, excursion_m,
          mass_error_kg, settle_s]
