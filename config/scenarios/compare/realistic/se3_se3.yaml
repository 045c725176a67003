# se3/se3 tuned by quad_sitl.compare.tune (docs/baselines.md, "Comparison protocol"):
#   .venv/bin/python bench/tune_controllers.py --pairing se3/se3 --budget 256 --duration 90 --seed 0 --scenario realistic --write
# 256 evaluations, log-uniform over compare.SPACE (member 0: the laws' defaults),
# on the realistic scenario, 0-90 s; objective J = 0.02686 (max steady-state axis error 0.01349 m, event excursion 0.0886 m, attitude 4.508 deg)
# 222 of 256 candidates diverged; 257 s of wall time.
base: realistic
name: compare_se3_se3
description: The realistic scenario flown by se3/se3 with its sweep-tuned gains (quad_sitl.compare).
controller: se3/se3
se3_position:
  kx: [8.0, 8.0, 32.0]
  kv: [6.0, 6.0, 12.0]
  ki: [4.0, 4.0, 16.0]
se3_attitude:
  k_r: [324.0, 324.0, 100.0]
  k_omega: [42.0, 42.0, 24.0]
  k_i: [216.0, 216.0, 80.0]
