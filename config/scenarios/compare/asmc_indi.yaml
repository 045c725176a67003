# asmc/indi tuned by quad_sitl.compare.tune (docs/baselines.md, "Comparison protocol"):
#   .venv/bin/python bench/tune_controllers.py --pairing asmc/indi --budget 256 --duration 90 --seed 0 --scenario paper --write
# 256 evaluations, log-uniform over compare.SPACE (member 0: the laws' defaults),
# on the paper scenario, 0-90 s; objective J = 0.00226 (max steady-state axis error 0.00059 m, event excursion 0.0162 m, attitude 0.046 deg)
# 115 of 256 candidates diverged; 141 s of wall time.
base: paper
name: compare_asmc_indi
description: The paper scenario flown by asmc/indi with its sweep-tuned gains (quad_sitl.compare).
controller: asmc/indi
asmc:
  lambda_: [9.383, 9.383, 11.24]
  k: [2.839, 2.839, 55.21]
  gamma1: [87.12, 87.12, 32.44]
  gamma2: 1.606
indi:
  k_eta: [1948.0, 1948.0, 89.6]
  k_omega: [72.6, 72.6, 26.61]
