name: cart_pendulum_swing_up   # identifier; prefix of every generated symbol
description: The friction cart-pendulum with an energy-pumping swing-up from hanging (docs/swing-up.md)
# The cart (mass M, position x) carries a uniform rod (mass m, half-length l, inertia m l^2/3
# about its centre, theta = 0 upright).  The tool derives Lagrange's equations from the energies
# below (derivation.md shows them):
#   (M + m) x'' + m l cos(theta) theta'' - m l dtheta^2 sin(theta) = u - bc dx
#   m l cos(theta) x'' + (4/3) m l^2 theta'' - m g l sin(theta)   = -bp dtheta
# and solves them with U = u + m l dtheta^2 sin(theta): the input drives x, and the centrifugal
# term its equation gets from the rod's motion goes into U, as the paper's cart-pendulum has it
# (examples/cart_pendulum.yaml gives the same plant without friction in that M-form).
# M, m, l, g as in examples/cart_pendulum.yaml (Ullah et al., section 4); bc (N s/m) and bp
# (N m s/rad) are illustrative values, not those of a particular rig.
# What friction does to the design (ibismc_sym.friction.friction_effects): the cart friction
# enters both equations in the ratio of the input channel and cancels from H1 (matched: the law
# compensates it); the pivot friction does not, and adds -bp x4/(l m cos x3) to delta2.
coordinates: {x: dx, theta: dtheta}   # each coordinate with its velocity; the tool finds their roles
parameters: {m: 0.23, M: 2.5, l: 0.36, g: 9.81, bc: 0.1, bp: 0.005}
mechanics:                     # each coordinate's drift and gain, and input.u, are derived from these
  kinetic: (M + m)*dx**2/2 + m*l*cos(theta)*dx*dtheta + (4/3*m*l**2)*dtheta**2/2
  potential: m*g*l*cos(theta)
  dissipation: bc*dx**2/2 + bp*dtheta**2/2     # Rayleigh: viscous friction on the cart and the pivot
  input: {x: u}                                # the pushing force on the cart
input:
  transformed: U
  physical: u
  limit: 100 N
domain: {x: [-1.5, 1.5], theta: [-1.2, 1.2]}   # x: the track, kept while swinging
design:
  case: II
  lqr: {Q: {x: 10, dx: 1, theta: 100, dtheta: 1}, R: 0.01}   # the weights of every LQR comparison (docs/model-file.md)
  # The gains of examples/cart_pendulum_friction.yaml (tuned there), this plant without its disturbance.
  gains: {kappa1: 1.3131, kappa2: 0.4797, kappa3: 8.928, kappa4: 0.39203, kappa5: 0.016925,
          eta1: 5.2076, eta2: 8.3267, eta3: 1.7631, eta4: 0.48145}
  switching: sign
  # every number proposed (docs/swing-up.md): the law on the cart's acceleration, mapped to the force
  # through the model's own equations
  swing_up: {}
reference: {x: 0}
simulation:
  initial: {x: 0.2, dx: 0, theta: pi/4, dtheta: 0}
  duration: 10
  controller_period: 0.001
