# examples/cart_pendulum_friction.yaml with the gains of the region-of-attraction objective at 1 kHz and
# 100 Hz; reproduce with this file's gains set to the start
#   {kappa1: 2.5343, kappa2: 0.37185, kappa3: 18.692, kappa4: 0.15226, kappa5: 0.034828,
#    eta1: 4.6853, eta2: 5.2891, eta3: 2.134, eta4: 0.72756}
# (a geometric blend of two earlier searches' results) and
#   ibismc-synth tune examples/cart_pendulum_friction_roa.yaml --objective roa --grid 9x11 --map-box \
#       --roa-rates 1000,100 --evaluations 200 --seed 1
# (tuned.yaml's gains). On its 9 x 11 grid over the robustness map's box, at both rates, with the
# default scenarios' draw: 78.8 % held (the start 65.7 %, LQR 71.7 %), 194 gain sets in 841 s on two
# cores shared with the test suite; docs/comparisons.md judges it on the nominal plant: 81.8 % at
# 1 kHz and at 100 Hz (LQR 75.8 % at both), all 200 draws.
name: cart_pendulum_friction_roa # identifier; prefix of every generated symbol
description: Cart with an inverted rod pendulum and viscous friction on the cart and the pivot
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
domain: {theta: [-1.2, 1.2]}
design:
  case: II
  lqr: {Q: {x: 10, dx: 1, theta: 100, dtheta: 1}, R: 0.01}   # the weights of every LQR comparison (docs/model-file.md)
  # From `ibismc-synth tune cart_pendulum_friction.yaml --budget 240 --seed 0 --low-noise` on the
  # default scenarios (39 runs: starts up to 1.25x the model's in x and theta, +-10 % on every
  # parameter, 2 draws per start), started from the gains of the same command without --low-noise:
  # all 39 settle, as before, with the law's gain from sensor noise to u at LQR's (it was 1.37x) and
  # the slowest integral mode 2.8 s (it was 32 s).  Beside LQR (`ibismc-synth robustness`): region of
  # attraction 80.0 % (79.3 %), 98.5 % of +-20 % parameter draws (100 %), RMS u under 1 mm / 0.1 deg
  # of noise 7.90 N (7.88 N), down to 100 Hz.  From the model's start: cart 9.4 s, pendulum 5.0 s
  # in the 2 % band, peak |u| 100 N (the limit).
  gains: {kappa1: 5.0674, kappa2: 0.14086, kappa3: 34.205, kappa4: 0.087114, kappa5: 0.020954, eta1: 4.3283, eta2: 2.009, eta3: 1.3662, eta4: 1.6515}
  switching: sign
reference: {x: 0}
simulation:
  initial: {x: 0.2, dx: 0, theta: pi/4, dtheta: 0}
  duration: 10
  controller_period: 0.001
  disturbance: {theta: x1 + 3*sin(x3)}
