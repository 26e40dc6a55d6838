# examples/inertia_wheel_pendulum_friction.yaml with the gains of the region-of-attraction objective at
# 1 kHz and 100 Hz; reproduce with
#   ibismc-synth tune examples/inertia_wheel_pendulum_friction.yaml --objective roa --grid 9x11 \
#       --map-box --roa-rates 1000,100 --evaluations 160 --seed 0
# (tuned.yaml's gains, this file's name). On its 9 x 11 grid over the robustness map's box, at both
# rates, with the scenarios' draws: 48.5 % held (the file's gains 39.4 %, LQR 1.0 %), 130 gain sets in
# 35 s on two shared cores; docs/comparisons.md judges it on the nominal plant: 55.6 % at 1 kHz and
# at 100 Hz (as the file's gains; LQR 1 %), and all 200 +-20 % draws (the file's gains 94.5 %).
name: inertia_wheel_pendulum_friction_roa
description: >
  Inertia-wheel pendulum with viscous friction at the pendulum's pivot and in the wheel's bearing.
# The inertia-wheel pendulum of examples/inertia_wheel_pendulum.yaml (J1 the inertia about the
# pivot with the wheel, J2 the wheel's, q2 the wheel's angle relative to the pendulum) with the
# generalized forces -b1*dq1 on the pendulum (pivot friction, Rayleigh's function below) and
# tau - b2*dq2 on the wheel (the motor torque less the bearing's friction, the input's
# generalized force).  The tool derives
#   J1 q1'' + J2 q2'' = mgl sin(q1) - b1 dq1
#   J2 q1'' + J2 q2'' = tau - b2 dq2
# with U = tau - b2 dq2 (tau = U + b2 dq2 compensates the bearing friction exactly).  The pivot
# friction reaches q1'' and q2'' in the ratio -1, the input in the ratio -J2/J1: it is unmatched
# and adds a velocity term to H1 (the report's friction section says so).  b1 = 2e-4 N m s/rad
# and b2 = 1e-5 N m s/rad are illustrative values, not those of a particular rig.
coordinates: {q1: dq1, q2: dq2}   # each coordinate with its velocity; the tool finds their roles
parameters: {J1: 4.5e-3, J2: 2.4e-4, mgl: 0.3, b1: 2.0e-4, b2: 1.0e-5}
mechanics:                     # each coordinate's drift and gain, and input.u, are derived from these
  kinetic: (J1 - J2)*dq1**2/2 + J2*(dq1 + dq2)**2/2
  potential: mgl*cos(q1)
  dissipation: b1*dq1**2/2
  input: {q2: tau - b2*dq2}            # the motor torque less the bearing's friction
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
  # Tuned by `ibismc-synth tune examples/inertia_wheel_pendulum_friction.yaml --budget 300 --seed 0`
  # (from the frictionless pendulum's earlier gains) on the `scenarios` below (21 runs): 20 settle
  # (19 before); the slowest integral mode 2.5 s.
  gains: {kappa1: 14.677, kappa2: 2.0333, kappa3: 3.1354, kappa4: 13.055, kappa5: 0.059885, eta1: 1.6673, eta2: 1.8161, eta3: 5.5241, eta4: 55.454}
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
