name: inertia_wheel_pendulum
description: >
  Inertia-wheel pendulum: a pendulum (unactuated angle q1) balanced by a motor
  torque on a wheel (actuated angle q2). J1 is the inertia about the pivot with
  the wheel, J2 the wheel's. H1 = (mgl/J1) sin(x1 - (J2/J1) x3) does not factor,
  so the design takes the acceleration-level error (note section 3).
coordinates:
  unactuated: {name: q1, velocity: dq1}
  actuated: {name: q2, velocity: dq2}
parameters: {J1: 4.5e-3, J2: 2.4e-4, mgl: 0.3}
definitions:
  D: J1 - J2
dynamics:
  M11: mgl*sin(q1)/D
  M12: -1/D
  M21: -mgl*sin(q1)/D
  M22: J1/(J2*D)
input:
  transformed: U
  physical: tau
  u: U
  limit: 0.5
# The wheel may turn four revolutions: the acceleration-level path needs dH1d/dx3, a multiple of
# cos(x1 - J2 x3/J1), away from 0, which holds for |x3| < (pi/2) J1/J2 = 29.5 rad at x1 = 0.
domain: {q1: [-0.8, 0.8], q2: [-25, 25]}
design:
  case: II
  lqr: {Q: {q1: 10, dq1: 1, q2: 100, dq2: 1}, R: 0.01}   # the weights of every LQR comparison (docs/model-file.md)
  # Tuned by `ibismc-synth tune examples/inertia_wheel_pendulum.yaml --budget 300 --seed 0` (from the
  # gains then in this file) on the `scenarios` below (21 runs): 20 settle (18 before); the slowest
  # integral mode 2.5 s (4.7 days before).
  gains: {kappa1: 8.5775, kappa2: 7.012, kappa3: 4.4259, kappa4: 0.46865, kappa5: 0.00029612,
          eta1: 2.955, eta2: 2.9944, eta3: 10.0, eta4: 61.276}
  switching: tanh
  boundary_layer: 0.05
reference: {q1: 0}
simulation:
  initial: {q1: 0.2}
  duration: 10
  controller_period: 0.001
scenarios:                          # what `ibismc-synth tune` and `robustness` judge the gains on
  box: {q1: [-0.3, 0.3]}            # 17 deg: gravity's torque there is a fifth of the 0.5 N m limit
  count: 6
  default_uncertainty: 0.2
  draws: 1
  rates: [100]
  disturbances:
    - {channel: unactuated, value: 0.5}    # rad/s^2 on the pendulum, from rest
  noise: {q1: 0.0017, q2: 0.0017}   # 0.1 deg on both encoders
  bands: {q1: 0.0175, dq1: 0.05, q2: 0.1, dq2: 0.5}   # the wheel's angle matters less than the pendulum's
  seed: 0
