# asmc/indi tuned by quad_sitl.compare.tune (docs/baselines.md, "Comparison protocol"):
#   .venv/bin/python bench/tune_controllers.py --pairing asmc/indi --budget 256 --duration 90 --seed 0 --scenario realistic --write
# 256 evaluations, log-uniform over compare.SPACE (member 0: the laws' defaults),
# on the realistic scenario, 0-90 s; objective J = 0.02103 (max steady-state axis error 0.01147 m, event excursion 0.0478 m, attitude 4.778 deg)
# 202 of 256 candidates diverged; 344 s of wall time.
base: realistic
name: compare_asmc_indi
description: The realistic scenario flown by asmc/indi with its sweep-tuned gains (quad_sitl.compare).
controller: asmc/indi
asmc:
  lambda_: [1.54, 1.54, 4.086]
  k: [4.994, 4.994, 9.234]
  gamma1: [10.04, 10.04, 17.88]
  gamma2: 0.1805
indi:
  k_eta: [268.2, 268.2, 17.53]
  k_omega: [47.59, 47.59, 67.25]
