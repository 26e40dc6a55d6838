# examples/inertia_wheel_pendulum.yaml with the gains of the region-of-attraction objective at 1 kHz
# and 100 Hz; reproduce with
#   ibismc-synth tune examples/inertia_wheel_pendulum.yaml --objective roa --grid 9x11 --map-box \
#       --roa-rates 1000,100 --evaluations 160 --seed 0
# (tuned.yaml's gains, this file's name). On its 9 x 11 grid over the robustness map's box, at both
# rates, with the scenarios' draws: 52.5 % held (the file's gains 46.5 %, LQR 1.0 %), 130 gain sets in
# 61 s on two shared cores; docs/comparisons.md judges it on the nominal plant: 55.6 % at 1 kHz and
# at 100 Hz (as the file's gains; LQR 1 %), and all 200 +-20 % draws (the file's gains 98.5 %).
name: inertia_wheel_pendulum_roa
description: >
  Inertia-wheel pendulum: a pendulum (unactuated angle q1) balanced by a motor
  torque on a wheel (actuated angle q2). J1 is the inertia about the pivot with
  the wheel, J2 the wheel's. H1 = (mgl/J1) sin(x1 - (J2/J1) x3) does not factor,
  so the design takes the acceleration-level error (note section 3).
# q2 is the wheel's angle relative to the pendulum, so the wheel turns at dq1 + dq2; mgl is the
# pendulum's and the wheel's mass times gravity times the pivot-to-centre distance.  The tool
# derives  J1 q1'' + J2 q2'' = mgl sin(q1),  J2 q1'' + J2 q2'' = tau  and M11..M22 with U = tau.
coordinates: {q1: dq1, q2: dq2}   # each coordinate with its velocity; the tool finds their roles
parameters: {J1: 4.5e-3, J2: 2.4e-4, mgl: 0.3}
mechanics:                     # each coordinate's drift and gain, and input.u, are derived from these
  kinetic: (J1 - J2)*dq1**2/2 + J2*(dq1 + dq2)**2/2
  potential: mgl*cos(q1)
  input: {q2: tau}
input:
  transformed: U
  physical: tau
  limit: 0.5 N*m                   # the motor's torque
# The wheel may turn four revolutions: the acceleration-level path needs dH1d/dx3, a multiple of
# cos(x1 - J2 x3/J1), away from 0, which holds for |x3| < (pi/2) J1/J2 = 29.5 rad at x1 = 0.
domain: {q1: [-0.8, 0.8], q2: [-25, 25]}
design:
  case: II
  lqr: {Q: {q1: 10, dq1: 1, q2: 100, dq2: 1}, R: 0.01}   # the weights of every LQR comparison (docs/model-file.md)
  # Tuned by `ibismc-synth tune examples/inertia_wheel_pendulum.yaml --budget 300 --seed 0` (from the
  # gains then in this file) on the `scenarios` below (21 runs): 20 settle (18 before); the slowest
  # integral mode 2.5 s (4.7 days before).
  gains: {kappa1: 2.9258, kappa2: 7.8604, kappa3: 5.4121, kappa4: 0.21932, kappa5: 0.00075351, eta1: 4.1927, eta2: 3.8756, eta3: 6.6442, eta4: 60.376}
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
  - {channel: q1, value: 0.5}      # rad/s^2 on the pendulum, from rest
  noise: {q1: 0.0017, q2: 0.0017}   # 0.1 deg on both encoders
  bands: {q1: 0.0175, dq1: 0.05, q2: 0.1, dq2: 0.5}   # the wheel's angle matters less than the pendulum's
  seed: 0
