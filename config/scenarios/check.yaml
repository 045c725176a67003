# The vehicle of the paper scenario (3 kg payload) in calm air with no payload events: what
# `quad-sitl check-vehicle` probes a vehicle in (docs/interfaces.md, "Vehicle bridge"). The
# checker's wrench programme is open loop (a 0.05 N m torque step for 0.1 s per axis); the
# paper's 0.3-0.5 N m torque disturbance would tumble the vehicle in the same time.
base: paper.yaml
name: check
description: >-
  The paper's vehicle and 3 kg payload, no disturbances, no payload events: the conformance
  check's scenario (quad-sitl vehicle check; quad-sitl check-vehicle --scenario check).
duration_s: 600.0
payload:
  initial_kg: 3.0
  events: []
disturbances:
  force: []
  torque: []
