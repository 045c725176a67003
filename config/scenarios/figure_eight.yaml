# A figure eight with payload steps: the paper's vehicle, disturbances and payload schedule on a
# faster, planar path (the comparison's third scenario, docs/comparison.md). Ideal actuators and
# sensors, no payload feed-forward, as paper.yaml. No base: (a base's helix keys would merge into
# the trajectory); the ASMC/ADRC gains are paper.yaml's.
name: figure_eight
description: >-
  Figure eight X = 2 sin 0.4t, Y = sin 0.8t at Z = 2 m (peak 0.8 m/s, 0.64 m/s^2 laterally) after
  the take-off, the paper's sinusoidal force and torque disturbances, 3 kg payload at start,
  -1.5 kg at 30 s, +1 kg at 55 s, -2.5 kg at 80 s, ideal actuators.
duration_s: 120.0
rates: {physics_hz: 1000, inner_hz: 500, outer_hz: 100}
payload:
  initial_kg: 3.0
  events:
    - {t_s: 30.0, delta_kg: -1.5}
    - {t_s: 55.0, delta_kg: 1.0}
    - {t_s: 80.0, delta_kg: -2.5}
disturbances:
  force:                         # world frame, N
    - {amplitude: [1.0, 1.0, 1.0], omega_rad_s: 0.1}
  torque:                        # body frame, N m
    - {amplitude: [0.3, 0.3, 0.5], omega_rad_s: 0.1}
trajectory:
  type: figure_eight
  a_m: 2.0
  b_m: 2.0
  omega_rad_s: 0.4
  z0_m: 2.0
  join_s: 15.0
asmc:                            # paper.yaml's
  lambda_: [2.0, 2.0, 7.0]
  k: [4.0, 4.0, 16.0]
  gamma1: [20.0, 20.0, 300.0]
  gamma2: 0.8
  mass_min_kg: 0.875
  mass_max_kg: 5.0
  initial_mass_kg: 3.875
  delta_max_n: 1.0
adrc:                            # paper.yaml's
  omega_o_rad_s: [70.0, 70.0, 80.0]
  omega_c_rad_s: [20.0, 20.0, 20.0]
