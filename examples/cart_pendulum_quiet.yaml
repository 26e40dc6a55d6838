name: cart_pendulum_quiet      # identifier; prefix of every generated symbol
description: Cart with an inverted rod pendulum (Ullah et al., section 4), gains as quiet as LQR
coordinates:
  unactuated: {name: x, velocity: dx}          # p1
  actuated: {name: theta, velocity: dtheta}    # p2
parameters: {m: 0.23, M: 2.5, l: 0.36, g: 9.81}
definitions:                   # helpers, evaluated in order
  Xi: 4/3*(M + m) - m*cos(theta)**2
dynamics:                      # paper eq. 2, U the transformed input
  M11: -m*g*cos(theta)*sin(theta)/Xi
  M12: 4/(3*Xi)
  M21: (M + m)*g*sin(theta)/(l*Xi)
  M22: -cos(theta)/(l*Xi)
input:
  transformed: U
  physical: u
  u: U - m*l*dtheta**2*sin(theta)   # physical input from U and the state
  limit: 100                        # optional |u| bound
domain: {theta: [-1.2, 1.2]}        # where the controller must be valid
design:
  case: II
  # Quiet gains, from `.venv/bin/python bench/quiet_gains.py examples/cart_pendulum_robust.yaml --seed 0`:
  # the gain set with the largest region of attraction among those whose RMS u under the noisy
  # sensor below is no higher than LQR's and that settle 95 % of +-20 % parameter draws and at
  # 100 Hz.  Noise reaches u through the law's velocity gains; these are 34 N s/m and 34 N s/rad
  # (LQR 36, 42; the robust gains 103, 134).  They trade integral speed (slowest mode 4.7 s, the
  # robust gains 2.5 s) and 50 Hz for it: README, "The cart-pendulum: three points of the trade-off".
  gains: {kappa1: 0.80211, kappa2: 0.018295, kappa3: 12.596, kappa4: 0.31139, kappa5: 0.017521,
          eta1: 3.9069, eta2: 3.8837, eta3: 8.7034, eta4: 0.32991}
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
    - {channel: actuated, value: 0.5}  # rad/s^2 on theta'' from t = 0: integral action must remove it
  noise: {x: 0.001, theta: 0.001745}  # 1 mm and 0.1 deg, velocities from a filtered difference (tau 10 ms)
  bands: {x: 0.02, dx: 0.05, theta: 0.0175, dtheta: 0.05}   # settled: inside from some time to the end
  seed: 0
