name: cart_pendulum_robust     # identifier; prefix of every generated symbol
description: Cart with an inverted rod pendulum (Ullah et al., section 4), robust gains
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
  # Robust gains, from `ibismc-synth tune examples/cart_pendulum_robust.yaml --budget 900 --seed 0`
  # (started from the gains then in this file) on the `scenarios` below (25 runs: starts up to
  # 60 deg, +-20 % m, M, l, 100 Hz, 0.5 rad/s^2 on theta'' from rest, noise): 23 of them settle
  # by the dwell rule (19 with the gains before).  Beside LQR (`ibismc-synth robustness`): region
  # of attraction 93.1 % (79.6 %), every +-20 % parameter draw (100 %), down to 50 Hz.  They trade
  # the paper's settling speed at its start (examples/cart_pendulum.yaml keeps that point) and the
  # noise figure for region of attraction, parameter error, rate and integral action: docs/results.md,
  # "The cart-pendulum: three points of the trade-off".
  gains: {kappa1: 1.3046, kappa2: 0.018202, kappa3: 44.789, kappa4: 0.33819, kappa5: 0.0053036,
          eta1: 4.0631, eta2: 2.0761, eta3: 13.378, eta4: 1.0752}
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
  noise: {x: 0.001, theta: 0.001745}  # 1 mm and 0.1 deg, velocities from a filtered difference (tau 10 ms)
  bands: {x: 0.02, dx: 0.05, theta: 0.0175, dtheta: 0.05}   # settled: inside from some time to the end
  seed: 0
