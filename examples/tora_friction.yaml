name: tora_friction
description: >
  TORA with viscous damping on the oscillating cart and on the rotor's bearing.
# The TORA of examples/tora.yaml with the generalized forces -c*dxc on the cart (viscous damping
# of the spring-mounted cart, Rayleigh's function below) and tau - br*dth on the rotor (the
# motor torque less the bearing's viscous friction, both through the rotor's shaft: the input's
# generalized force).  The tool derives
#   (M + m) xc'' + m e cos(th) th'' - m e dth^2 sin(th) + k xc = -c dxc
#   m e cos(th) xc'' + (I + m e^2) th''                         = tau - br dth
# The cart damping reaches both equations in the ratio of the spring, not of the input: it is
# unmatched and adds a velocity term to H1 (the report's friction section says so).  The rotor
# friction sits in the input channel: U = tau - br dth, tau = U + br dth compensates it exactly.
# M, m, e, I, k are the TORA benchmark's (Bupp, Bernstein and Coppola, 1998); c = 0.33 N s/m
# (a 1 % damping ratio of the 11.3 rad/s oscillator) and br = 1e-4 N m s/rad are illustrative
# values, not those of a particular rig.
coordinates: {xc: dxc, th: dth}   # each coordinate with its velocity; the tool finds their roles
parameters: {M: 1.3608, m: 0.096, e: 0.0592, I: 2.175e-4, k: 186.3, c: 0.33, br: 1.0e-4}
mechanics:                     # each coordinate's drift and gain, and input.u, are derived from these
  kinetic: (M + m)*dxc**2/2 + m*e*cos(th)*dxc*dth + (I + m*e**2)*dth**2/2
  potential: k*xc**2/2
  dissipation: c*dxc**2/2
  input: {th: tau - br*dth}            # the motor torque less the bearing's friction
input:
  transformed: U
  physical: tau
domain: {th: [-1.3, 1.3]}
design:
  case: II
  lqr: {Q: {xc: 10, dxc: 1, th: 100, dth: 1}, R: 0.01}   # the weights of every LQR comparison (docs/model-file.md)
  # Tuned by `ibismc-synth tune examples/tora_friction.yaml --budget 240 --seed 0` (from the frictionless
  # TORA's earlier gains) on the `scenarios` below (25 runs, a narrower box than examples/tora.yaml's):
  # all settle (24 before).
  gains: {kappa1: 4.0929, kappa2: 4.2708, kappa3: 0.89849, kappa4: 0.53863, kappa5: 0.025155,
          eta1: 109.31, eta2: 143.08, eta3: 0.40857, eta4: 4.1383}
  switching: sat
  boundary_layer: 0.02
simulation:
  initial: {xc: 0.02}
  duration: 10
scenarios:                          # what `ibismc-synth tune` and `robustness` judge the gains on
  box: {xc: [-0.02, 0.02], th: [-0.1, 0.1]}    # starts: the model's, the box's corners, `count` random
  count: 6
  default_uncertainty: 0.1          # every parameter within +-10 %
  draws: 1
  rates: [100]                      # Hz, besides the model's 1 kHz
  disturbances:
    - {channel: th, value: 1.0}   # rad/s^2 on the rotor (a constant torque), from rest
  noise: {xc: 0.0002, th: 0.0017}   # 0.2 mm and 0.1 deg, velocities from a filtered difference
  seed: 0
  duration: 20                      # s: the oscillator is pumped down over many periods
