# asmc/adrc tuned by quad_sitl.compare.tune (docs/baselines.md, "Comparison protocol"):
#   .venv/bin/python bench/tune_controllers.py --pairing asmc/adrc --budget 256 --duration 90 --seed 0 --scenario realistic --write
# 256 evaluations, log-uniform over compare.SPACE (member 0: the laws' defaults),
# on the realistic scenario, 0-90 s; objective J = 0.02020 (max steady-state axis error 0.01112 m, event excursion 0.0504 m, attitude 4.046 deg)
# 179 of 256 candidates diverged; 525 s of wall time.
base: realistic
name: compare_asmc_adrc
description: The realistic scenario flown by asmc/adrc with its sweep-tuned gains (quad_sitl.compare).
controller: asmc/adrc
asmc:
  lambda_: [0.9845, 0.9845, 2.529]
  k: [3.588, 3.588, 9.445]
  gamma1: [18.85, 18.85, 14.89]
  gamma2: 0.05861
adrc:
  omega_o_rad_s: [32.72, 32.72, 15.75]
  omega_c_rad_s: [10.98, 10.98, 28.5]
