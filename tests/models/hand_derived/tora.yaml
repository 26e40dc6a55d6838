name: tora
description: >
  Translational oscillator with a rotational actuator (TORA): a cart on a spring
  (unactuated position xc) driven by an eccentric rotor (actuated angle th).
  H1 = -k/(M+m) x1 + k m e/(M+m)^2 sin(x3) factors with H12 = sin(x3).
coordinates:
  unactuated: {name: xc, velocity: dxc}
  actuated: {name: th, velocity: dth}
parameters: {M: 1.3608, m: 0.096, e: 0.0592, I: 2.175e-4, k: 186.3}
definitions:
  D: (M + m)*(I + m*e**2) - m**2*e**2*cos(th)**2
  F: k*xc - m*e*dth**2*sin(th)
dynamics:
  M11: -(I + m*e**2)*F/D
  M12: -m*e*cos(th)/D
  M21: m*e*cos(th)*F/D
  M22: (M + m)/D
input:
  transformed: U
  physical: tau
  u: U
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
    - {channel: actuated, value: 1.0}   # rad/s^2 on the rotor (a constant torque), from rest
  noise: {xc: 0.0002, th: 0.0017}   # 0.2 mm and 0.1 deg, velocities from a filtered difference
  seed: 0
  duration: 20                      # s: the oscillator is pumped down over many periods
