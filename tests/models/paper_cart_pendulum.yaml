name: cart_pendulum            # identifier; prefix of every generated symbol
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
  gains: {kappa1: 5.65, kappa2: 2.65, kappa3: 4.35, kappa4: 2.09, kappa5: 0.003,
          eta1: 0.05, eta2: 0.05, eta3: 0.05, eta4: 5.0}
  switching: sign                   # sign | sat | tanh (with boundary_layer)
reference: {x: 0}                   # number, or expression of t
simulation:
  initial: {x: 0.2, dx: 0, theta: pi/4, dtheta: 0}
  duration: 10
  controller_period: 0.001
  disturbance: {theta: x1 + 3*sin(x3)}   # matched, added to theta''; may use x1..x4, coordinates, parameters, t
