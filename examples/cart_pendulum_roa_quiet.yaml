# examples/cart_pendulum_roa.yaml with gains from the region-of-attraction objective under the noise
# constraint; reproduce with this file's gains set to the start
#   {kappa1: 1.2256, kappa2: 0.0077065, kappa3: 11.742, kappa4: 0.050119, kappa5: 0.0069897,
#    eta1: 2.7122, eta2: 0.93924, eta3: 0.55215, eta4: 0.70616}
# (two earlier searches' result: from examples/cart_pendulum_quiet.yaml's gains, `tune --evaluations 200
# --seed 0 --low-noise 0.95 --objective roa --grid 9x11` on scenarios.box, then on the map's box at
# 1 kHz and 100 Hz, `--map-box --roa-rates 1000,100 --low-noise 0.95 --evaluations 160 --seed 0`), then
#   ibismc-synth tune examples/cart_pendulum_roa_quiet.yaml --objective roa --grid 9x11 --map-box \
#       --low-noise 0.95 --evaluations 200 --seed 2
# (tuned.yaml's gains). On its 9 x 11 grid over the robustness map's box, with the scenarios' draw:
# 84.8 % held (the start 83.8 %, LQR 73.7 %), 194 gain sets in 279 s on two shared cores.
# docs/comparisons.md ("RMS u with the sensor, taken apart") says why the noise constraint, and
# judges these gains on the nominal plant: 91.9 % at 1 kHz, 79.8 % at 100 Hz (LQR 75.8 %).
name: cart_pendulum_roa_quiet        # identifier; prefix of every generated symbol
description: Cart with an inverted rod pendulum (Ullah et al., section 4)
coordinates: {x: dx, theta: dtheta}   # each coordinate with its velocity; the tool finds their roles
parameters: {m: 0.23, M: 2.5, l: 0.36, g: 9.81}
definitions:                   # helpers, evaluated in order
  Xi: 4/3*(M + m) - m*cos(theta)**2
dynamics:                      # paper eq. 2: each acceleration is drift + gain (U + d), U the transformed input
  x: {drift: -m*g*cos(theta)*sin(theta)/Xi, gain: 4/(3*Xi)}
  theta: {drift: (M + m)*g*sin(theta)/(l*Xi), gain: -cos(theta)/(l*Xi)}
input:
  transformed: U
  physical: u
  u: U - m*l*dtheta**2*sin(theta)   # physical input from U and the state
  limit: 100 N                      # optional |u| bound; a number may carry a unit
domain: {theta: [-1.2, 1.2]}        # where the controller must be valid
design:
  case: II
  lqr: {Q: {x: 10, dx: 1, theta: 100, dtheta: 1}, R: 0.01}   # the weights of every LQR comparison (docs/model-file.md)
  # The region's gains as quiet as LQR: their gains on the estimated velocities (du/dx', du/dtheta'
  # at rest) amplify the sensor noise no more than 0.95 times LQR's K does (the file's header).
  gains: {kappa1: 1.6641, kappa2: 0.0038624, kappa3: 11.266, kappa4: 0.054697, kappa5: 0.016635, eta1: 2.5245, eta2: 1.3535, eta3: 0.28108, eta4: 0.62035}
  switching: sign                   # sign | sat | tanh (with boundary_layer)
reference: {x: 0}                   # number, or expression of t
simulation:
  initial: {x: 20 cm, dx: 0, theta: 45 deg, dtheta: 0}   # converted to SI: 0.2 m, pi/4 rad
  duration: 10
  controller_period: 0.001
  disturbance: {theta: x1 + 3*sin(x3)}   # added to theta''; may use x1..x4, coordinates, parameters, t
scenarios:                          # what `ibismc-synth tune` and `robustness` judge the gains on
  box: {x: [-0.6, 0.6], theta: [-1.05, 1.05]}   # starts: the model's, the box's corners, `count` random
  count: 6
  uncertainty: {m: 0.2, M: 0.2, l: 0.2, g: 0}  # relative, drawn uniformly
  draws: 1                          # parameter draws per start
  rates: [100]                      # Hz, besides the model's 1 kHz
  disturbances:
  - {channel: theta, value: 0.5}    # rad/s^2 on theta'' from t = 0: integral action must remove it
  noise: {x: 0.001, theta: 0.001745}  # 1 mm and 0.1 deg, velocities from a filtered difference (tau 10 ms)
  bands: {x: 0.02, dx: 0.05, theta: 0.0175, dtheta: 0.05}   # settled: inside from some time to the end
  seed: 0
