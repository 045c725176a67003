# pid/pid tuned by quad_sitl.compare.tune (docs/baselines.md, "Comparison protocol"):
#   .venv/bin/python bench/tune_controllers.py --pairing pid/pid --budget 256 --duration 90 --seed 0 --scenario realistic --write
# 256 evaluations, log-uniform over compare.SPACE (member 0: the laws' defaults),
# on the realistic scenario, 0-90 s; objective J = 0.04928 (max steady-state axis error 0.02495 m, event excursion 0.1727 m, attitude 7.065 deg)
# 164 of 256 candidates diverged; 329 s of wall time.
base: realistic
name: compare_pid_pid
description: The realistic scenario flown by pid/pid with its sweep-tuned gains (quad_sitl.compare).
controller: pid/pid
pid_position:
  kp_pos: [2.795, 2.795, 0.5082]
  kp_vel: [4.773, 4.773, 4.293]
  ki_vel: [1.209, 1.209, 20.49]
pid_attitude:
  k_att: [4.996, 4.996, 11.19]
  kp_rate: [45.96, 45.96, 36.49]
  ki_rate: [84.05, 84.05, 51.52]
