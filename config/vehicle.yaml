# The default vehicle: the paper's parameter table (empty quadrotor, plus configuration).
# Units are in the key names; see docs/interfaces.md for frames and the rotor layout.
vehicle:
  mass_kg: 0.875                # m0
  ixx_kg_m2: 9.506e-3
  iyy_kg_m2: 9.506e-3
  izz_kg_m2: 1.658e-2
  thrust_coeff_n_s2: 1.079e-5   # b
  drag_coeff_nm_s2: 1.899e-7    # d
  rotor_inertia_kg_m2: 6.0e-5   # J_r
  arm_length_m: 0.225           # l
  gravity_m_s2: 9.81
  actuator_model: ideal         # the paper's results need ideal actuators (docs/architecture.md)
  rotor_speed_min_rad_s: 0.0
  rotor_speed_max_rad_s: 1100.0 # 4 b Omega_max^2 = 52 N, about 1.4x the heaviest take-off weight
  max_takeoff_mass_kg: 5.0      # the paper's m_max
