# The paper's scenario, flown with this project's tuned gains (the default of quad-sitl).
# How the gains were found, and their trade-offs: docs/tuning.md (why the printed ones miss the
# paper's table: docs/printed_gains.md).
base: paper_printed_gains.yaml
name: paper
description: >-
  The paper's helix, disturbances and payload schedule (3 kg at start, -1.5 kg at 30 s,
  +1 kg at 55 s, -2.5 kg at 80 s), ideal actuators, with this project's tuned gains.
asmc:
  lambda_: [2.0, 2.0, 7.0]      # x, y: 0.5 s error time constant; z: 0.14 s
  k: [4.0, 4.0, 16.0]
  gamma1: [20.0, 20.0, 300.0]   # Gamma_1; z: 300 >> gamma2 g^2 = 77, so m_hat takes 20 % of a
                                # vertical force and Delta_hat_z the rest (docs/printed_gains.md)
  gamma2: 0.8
  delta_max_n: 1.0              # |Delta_hat_i| <= 1 N, the known bound of F_ext: what lets
                                # m_hat, not Delta_hat_z, take up a payload step
adrc:
  omega_o_rad_s: [70.0, 70.0, 80.0]   # paper: 50-70 rad/s (omega_o h = 0.14-0.16 at 500 Hz)
  omega_c_rad_s: [20.0, 20.0, 20.0]   # paper: 15-20 rad/s
