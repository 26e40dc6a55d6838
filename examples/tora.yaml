name: tora
description: >
  Translational oscillator with a rotational actuator (TORA): a cart on a spring
  (unactuated position xc) driven by an eccentric rotor (actuated angle th).
  H1 = -k/(M+m) x1 + k m e/(M+m)^2 sin(x3) factors with H12 = sin(x3).
# The cart (mass M, on a spring k) carries a rotor (mass m at eccentricity e, inertia I about its
# centre of mass) turned by the motor torque tau; the motion is horizontal.  The tool derives
#   (M + m) xc'' + m e cos(th) th'' - m e dth^2 sin(th) + k xc = 0
#   m e cos(th) xc'' + (I + m e^2) th''                         = tau
# and M11..M22 with U = tau (the rotor's equation has no velocity terms).
coordinates: {xc: dxc, th: dth}   # each coordinate with its velocity; the tool finds their roles
parameters: {M: 1.3608, m: 0.096, e: 0.0592, I: 2.175e-4, k: 186.3}
mechanics:                     # each coordinate's drift and gain, and input.u, are derived from these
  kinetic: (M + m)*dxc**2/2 + m*e*cos(th)*dxc*dth + (I + m*e**2)*dth**2/2
  potential: k*xc**2/2
  input: {th: tau}
input:
  transformed: U
  physical: tau
domain: {th: [-1.3, 1.3]}
design:
  case: II
  lqr: {Q: {xc: 10, dxc: 1, th: 100, dth: 1}, R: 0.01}   # the weights of every LQR comparison (docs/model-file.md)
  # Tuned by `ibismc-synth tune examples/tora.yaml --budget 240 --seed 0`, twice: from the earlier gains on
  # a box of +-2 cm, +-0.1 rad and +-10 %, then from that result on the `scenarios` below (25 runs),
  # which all settle (the earlier gains, whose etas lay outside the search's default bounds, settled
  # 20 of the narrower box's 25).
  gains: {kappa1: 1.0588, kappa2: 2.7365, kappa3: 0.40143, kappa4: 0.30303, kappa5: 0.022407,
          eta1: 132.43, eta2: 0.59266, eta3: 0.17682, eta4: 10.284}
  switching: sat
  boundary_layer: 0.02
simulation:
  initial: {xc: 0.02}
  duration: 10
scenarios:                          # what `ibismc-synth tune` and `robustness` judge the gains on
  box: {xc: [-0.03, 0.03], th: [-0.3, 0.3]}    # starts: the model's, the box's corners, `count` random
  count: 6
  default_uncertainty: 0.2          # every parameter within +-20 %
  draws: 1
  rates: [100]                      # Hz, besides the model's 1 kHz
  disturbances:
    - {channel: th, value: 1.0}   # rad/s^2 on the rotor (a constant torque), from rest
  noise: {xc: 0.0002, th: 0.0017}   # 0.2 mm and 0.1 deg, velocities from a filtered difference
  seed: 0
  duration: 20                      # s: the oscillator is pumped down over many periods
