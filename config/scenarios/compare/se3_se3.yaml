# se3/se3 tuned by quad_sitl.compare.tune (docs/baselines.md, "Comparison protocol"):
#   .venv/bin/python bench/tune_controllers.py --pairing se3/se3 --budget 256 --duration 90 --seed 0 --scenario paper --write
# 256 evaluations, log-uniform over compare.SPACE (member 0: the laws' defaults),
# on the paper scenario, 0-90 s; objective J = 0.01075 (max steady-state axis error 0.00446 m, event excursion 0.0594 m, attitude 0.350 deg)
# 160 of 256 candidates diverged; 276 s of wall time.
base: paper
name: compare_se3_se3
description: The paper scenario flown by se3/se3 with its sweep-tuned gains (quad_sitl.compare).
controller: se3/se3
se3_position:
  kx: [3.799, 3.799, 81.13]
  kv: [3.871, 3.871, 4.8]
  ki: [3.628, 3.628, 96.67]
se3_attitude:
  k_r: [2323.0, 2323.0, 83.19]
  k_omega: [49.1, 49.1, 12.53]
  k_i: [55.88, 55.88, 132.1]
