# The paper's scenario with the controller gains exactly as printed.
# Kept to measure, not to tune: see docs/printed_gains.md.
name: paper_printed_gains
description: >-
  Helix with take-off, sinusoidal force and torque disturbances, 3 kg payload at start,
  -1.5 kg at 30 s, +1 kg at 55 s, -2.5 kg at 80 s, ideal actuators; the paper's printed gains.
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
  type: helix                    # X=2 sin 0.2t, Y=2 cos 0.2t, Z=2+0.05t, psi=0, joined at 15 s
  radius_m: 2.0
  omega_rad_s: 0.2
  z0_m: 2.0
  climb_rate_m_s: 0.05
  join_s: 15.0
asmc:
  lambda_: [0.1, 0.2, 2.3]
  k: [6.3, 6.1, 3.9]
  gamma1: [0.7, 0.7, 0.4]
  gamma2: 0.1
  mass_min_kg: 0.875
  mass_max_kg: 5.0
  initial_mass_kg: 3.875         # the take-off mass is known
adrc:
  omega_o_rad_s: [60.0, 60.0, 50.0]   # paper: 50-70 rad/s
  omega_c_rad_s: [18.0, 18.0, 15.0]   # paper: 15-20 rad/s roll/pitch, "slightly different" yaw
