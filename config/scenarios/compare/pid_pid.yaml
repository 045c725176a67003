# pid/pid tuned by quad_sitl.compare.tune (docs/baselines.md, "Comparison protocol"):
#   .venv/bin/python bench/tune_controllers.py --pairing pid/pid --budget 256 --duration 90 --seed 0 --scenario paper --write
# 256 evaluations, log-uniform over compare.SPACE (member 0: the laws' defaults),
# on the paper scenario, 0-90 s; objective J = 0.03939 (max steady-state axis error 0.02012 m, event excursion 0.1844 m, attitude 0.827 deg)
# 172 of 256 candidates diverged; 996 s of wall time.
base: paper
name: compare_pid_pid
description: The paper scenario flown by pid/pid with its sweep-tuned gains (quad_sitl.compare).
controller: pid/pid
pid_position:
  kp_pos: [0.3187, 0.3187, 4.905]
  kp_vel: [1.789, 1.789, 8.492]
  ki_vel: [18.66, 18.66, 5.448]
pid_attitude:
  k_att: [21.84, 21.84, 0.5232]
  kp_rate: [46.36, 46.36, 2.927]
  ki_rate: [931.7, 931.7, 390.6]
