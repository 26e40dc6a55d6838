name: sim_linear
description: A linear chain of integrators, p1'' = g p2, p2'' = U; with a wide sat boundary layer the law is linear (closed-form sampled response)
coordinates:
  unactuated: {name: y, velocity: dy}
  actuated: {name: a, velocity: da}
parameters: {g: 2.0}
dynamics:
  M11: g*a
  M12: 0
  M21: 0
  M22: 1
input: {transformed: U, physical: u, u: U}
domain: {a: [-3, 3]}
design:
  case: II
  lqr: {Q: {y: 10, dy: 1, a: 100, da: 1}, R: 0.01}   # the weights of every LQR comparison (docs/model-file.md)
  gains: {kappa1: 1.0, kappa2: 1.5, kappa3: 2.0, kappa4: 3.0, kappa5: 1.0,
          eta1: 0.1, eta2: 0.2, eta3: 0.3, eta4: 0.5}
  switching: sat
  boundary_layer: 1000
reference: {y: 0}
simulation:
  initial: {y: 0.5, dy: -0.2, a: 0.1, da: 0.3}
  duration: 3
  controller_period: 0.01
