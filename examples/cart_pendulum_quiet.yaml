name: cart_pendulum_quiet      # identifier; prefix of every generated symbol
description: Cart with an inverted rod pendulum (Ullah et al., section 4), gains as quiet as LQR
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
  # Quiet gains, from `ibismc-synth tune cart_pendulum_quiet.yaml --budget 240 --seed 0 --low-noise`
  # (started from gains of bench/quiet_gains.py): the most robust gains on the scenarios below whose
  # gain from sensor noise to u (through the law's velocity gains) is no higher than LQR's.  Beside
  # LQR (`ibismc-synth robustness`): region of attraction 82.6 % (79.6 %), 94 % of +-20 % parameter
  # draws (100 %), RMS u under the noisy sensor 7.26 N (7.87 N), down to 50 Hz.  They trade integral
  # speed (slowest mode 6.8 s, the robust gains 2.5 s) for it: docs/results.md, "The cart-pendulum: three
  # points of the trade-off".
  gains: {kappa1: 0.71079, kappa2: 0.017475, kappa3: 17.055, kappa4: 0.37471, kappa5: 0.0053846,
          eta1: 3.7231, eta2: 1.6484, eta3: 1.7164, eta4: 0.31608}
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
