name: cart_pendulum            # the paper's benchmark with tuned gains (a seeded search on the paper's start)
description: Cart with an inverted rod pendulum (Ullah et al., section 4)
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
  lqr: {Q: {x: 10, dx: 1, theta: 100, dtheta: 1}, R: 0.01}   # the weights of every LQR comparison (docs/model-file.md)
  gains: {kappa1: 3.5923, kappa2: 0.032794, kappa3: 20.193, kappa4: 0.66151, kappa5: 7.5775e-05,
          eta1: 0.01677, eta2: 0.00097749, eta3: 0.00029778, eta4: 4.7203}
  switching: sign                   # sign | sat | tanh (with boundary_layer)
reference: {x: 0}                   # number, or expression of t
simulation:
  initial: {x: 0.2, dx: 0, theta: pi/4, dtheta: 0}
  duration: 10
  controller_period: 0.001
  disturbance: {theta: x1 + 3*sin(x3)}   # matched, added to theta''; may use x1..x4, coordinates, parameters, t
