# asmc/adrc tuned by quad_sitl.compare.tune (docs/baselines.md, "Comparison protocol"):
#   .venv/bin/python bench/tune_controllers.py --pairing asmc/adrc --budget 256 --duration 90 --seed 0 --scenario paper --write
# 256 evaluations, log-uniform over compare.SPACE (member 0: the laws' defaults),
# on the paper scenario, 0-90 s; objective J = 0.00825 (max steady-state axis error 0.00423 m, event excursion 0.0355 m, attitude 0.475 deg)
# 31 of 256 candidates diverged; 197 s of wall time.
base: paper
name: compare_asmc_adrc
description: The paper scenario flown by asmc/adrc with its sweep-tuned gains (quad_sitl.compare).
controller: asmc/adrc
asmc:
  lambda_: [1.092, 1.092, 4.357]
  k: [0.9544, 0.9544, 59.07]
  gamma1: [22.95, 22.95, 10.44]
  gamma2: 3.441
adrc:
  omega_o_rad_s: [77.35, 77.35, 32.3]
  omega_c_rad_s: [33.31, 33.31, 6.95]
