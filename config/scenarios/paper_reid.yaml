# The paper's scenario and tuned gains with the event-triggered least-squares mass estimator
# (docs/mass_estimation.md): no payload feed-forward, no bound on the disturbance.
base: paper.yaml
name: paper_reid
description: >-
  paper.yaml (Gamma_1 x, y 60) with asmc.estimator reid: m_hat re-identified from the measured
  acceleration under the commanded thrust in a short window after each detected event; no
  payload feed-forward, no bound on the disturbance.
feedforward_payload: false
asmc:
  estimator: reid
  gamma2: 0.0                   # m_hat moves only in re-identification windows
  gamma1: [60.0, 60.0, 300.0]   # x, y: 20 -> 60, so a 3 N wind at 0.5 rad/s leaves < 1 cm
                                # (error ~ F omega / (lambda Gamma_1), docs/printed_gains.md);
                                # 100 also does, but the attitude setpoint of the 0.875 kg
                                # vehicle gets busy (0.31 deg of attitude error, measured)
  delta_max_n: 100.0            # no bound on the disturbance (the wind's bound is not known)
  # a window of 0.3 s, not 1 s: the least squares takes F_z as constant over its window, and a
  # 3 N wind at 0.5 rad/s moves it by up to 0.9 N/s: m_hat after the 80 s release 11 % high
  # with 1 s, 5.7 % with 0.5 s, 3.9 % with 0.3 s (the other rows unchanged or better)
  reid_window_s: 0.3
  # no attitude swing while the thrust dips after a release: 80 s overshoot 3.13 deg at 0.95,
  # 2.98 at 0.98, 2.92 at 0.99 (X/Y/Z unchanged); 1.0 holds Delta_hat_x, Delta_hat_y whenever
  # U_1z is below hover at all, and X/Y reach 63 mm (docs/mass_estimation.md)
  tilt_floor_frac: 0.99
adrc:
  td_reference: true            # no overshoot when the attitude setpoint steps
