# test_campaign.py's campaign: 1 s flights, two controllers, a wind escalation and the delay
# margin on three levels
name: tiny
base: paper
scenario:
  duration_s: 1.0
  payload:
    events: [{t_s: 0.5, delta_kg: -1.0}]
  metrics: {steady_start_s: 0.2, exclude_after_event_s: 0.2}
seed: 7
seeds: 5
chunk_size: 4
matrix:
  controllers: [asmc/adrc, pid/pid]
  levels:
    calm: {}
    windy: {factors: {wind_mean_m_s: {dist: uniform, low: [1, 0, 0], high: [3, 1, 0]}}}
factors:
  payload_ratio: {dist: uniform, low: 0.8, high: 1.2}
  com_offset_m: {dist: normal, mean: 0.0, std: 0.01}
  inertia_scale: {dist: uniform, low: 0.9, high: 1.1}
  thrust_scale: {dist: normal, mean: 1.0, std: 0.02}
  pos_noise_m: {dist: uniform, low: 0.0, high: 0.01}
  wind_mean_m_s: 0.0
  gust_sigma_m_s: {dist: constant, value: [0.3, 0.3, 0.1]}
  sensor_delay_s: 0.0
  initial_position_m: {dist: uniform, low: [-0.05, -0.05, 0], high: [0.05, 0.05, 0]}
success: {max_error_m: 0.5, no_divergence: true}
escalations:
  - {name: wind, factor: wind_mean_m_s, levels: [[0, 0, 0], [8, 0, 0]], threshold: 0.8, seeds: 3}
  - {name: delay, delay_margin: true, levels: [0.0, 0.05, 0.2], seeds: 3}
