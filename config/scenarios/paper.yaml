# The paper's scenario, flown with this project's tuned gains (the default of quad-sitl).
base: paper_printed_gains.yaml
name: paper
description: >-
  The paper's helix, disturbances and payload schedule (3 kg at start, -1.5 kg at 30 s,
  +1 kg at 55 s, -2.5 kg at 80 s), ideal actuators, with this project's tuned gains.
asmc:
  lambda_: [2.0, 2.0, 2.3]
  k: [4.0, 4.0, 4.0]
  gamma1: [10.0, 10.0, 10.0]
  gamma2: 1.0
