# examples/cart_pendulum_encoders.yaml with gains that hold its region at 1 kHz and at 100 Hz. They are
# the geometric blend g = g_file^0.25 * g_roa^0.75, gain by gain (5 significant digits), of the encoder
# cart's gains and those of
#   ibismc-synth tune examples/cart_pendulum_encoders.yaml --objective roa --grid 9x11 --map-box \
#       --roa-rates 1000,100 --evaluations 120 --seed 0
# (tuned.yaml: 64.6 % of its grid at both rates with the scenarios' draw against the start's 62.6 %
# and LQR's 68.7 %; 98 gain sets in 145 s on two shared cores). The tuned gains alone hold 77.8 % /
# 75.8 % of the nominal 9 x 11 grid at 1 kHz / 100 Hz but 96 % of the +-20 % draws; the blend
# 75.8 % / 75.8 % (LQR 73.7 % at both) and all 200 draws: docs/comparisons.md.
name: cart_pendulum_encoders_roa   # identifier; prefix of every generated symbol
description: Cart with an inverted rod pendulum (Ullah et al., section 4), read by 4096-count encoders one sample late
coordinates: {x: dx, theta: dtheta}   # each coordinate with its velocity; the tool finds their roles
parameters: {m: 0.23, M: 2.5, l: 0.36, g: 9.81}
definitions:                   # helpers, evaluated in order
  Xi: 4/3*(M + m) - m*cos(theta)**2
dynamics:                           # each coordinate's acceleration: drift + gain (U + d)
  x: {drift: -m*g*cos(theta)*sin(theta)/Xi, gain: 4/(3*Xi)}
  theta: {drift: (M + m)*g*sin(theta)/(l*Xi), gain: -cos(theta)/(l*Xi)}
input:
  transformed: U
  physical: u
  u: U - m*l*dtheta**2*sin(theta)   # physical input from U and the state
  limit: 100                        # optional |u| bound
domain: {theta: [-1.2, 1.2]}        # where the controller must be valid
design:
  case: II
  lqr: {Q: {x: 10, dx: 1, theta: 100, dtheta: 1}, R: 0.01}   # the weights of every LQR comparison (docs/model-file.md)
  # The region-of-attraction objective at both rates (the header's command).
  gains: {kappa1: 0.97091, kappa2: 0.021242, kappa3: 12.706, kappa4: 0.30335, kappa5: 0.0054345, eta1: 4.0089, eta2: 3.2199, eta3: 1.6522, eta4: 0.126}
  switching: sign                   # sign | sat | tanh (with boundary_layer)
reference: {x: 0}                   # number, or expression of t
simulation:
  initial: {x: 0.2, dx: 0, theta: pi/4, dtheta: 0}
  duration: 10
  controller_period: 0.001
  disturbance: {theta: x1 + 3*sin(x3)}   # matched, added to theta''; may use x1..x4, coordinates, parameters, t
scenarios:                          # what `ibismc-synth tune` and `robustness` judge the gains on
  box: {x: [-0.6, 0.6], theta: [-1.05, 1.05]}   # starts: the model's, the box's corners, `count` random
  count: 6
  uncertainty: {m: 0.2, M: 0.2, l: 0.2, g: 0}  # relative, drawn uniformly
  draws: 1                          # parameter draws per start
  rates: [100]                      # Hz, besides the model's 1 kHz
  disturbances:
    - {channel: theta, value: 0.5}  # rad/s^2 on theta'' from t = 0: integral action must remove it
  bands: {x: 0.02, dx: 0.05, theta: 0.0175, dtheta: 0.05}   # settled: inside from some time to the end
  seed: 0
sensors:                            # what the rig measures: the positions, by optical encoders
  measured:
    x: {per_count: 2.275e-5}        # m per count: 4096 counts per turn of a 14.83 mm encoder pinion
    theta: {counts_per_rev: 4096}   # 0.088 deg per count
  delay: 1                          # samples: the reading used at sample k was taken at k - 1
  estimator:                        # the velocities: a steady-state Kalman filter of the linearization
    kind: kalman
    process_noise: {x: 0.3, theta: 3}   # std of the unknown acceleration, m/s^2 and rad/s^2
