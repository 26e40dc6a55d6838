name: cart_pole
description: Imported from the MuJoCo model cart_pole.xml by ibismc-synth import
# Written by `ibismc-synth import cart_pole.xml` from MuJoCo's compiled model (mujoco 4.1.0):
# each body's mass, centre of mass and inertia about the hinge axis, the joints' axes, damping,
# armature and stiffness, the actuator's gear and control range, and gravity.  T and V are the
# chain's energies as MuJoCo's kinematics give them; the tool derives M11..M22 from them (see
# derivation.md).  Contacts and joint limits are not part of the model: the domain below is the
# joints' ranges.
coordinates:                   # each coordinate with its velocity; the tool finds their roles
  x: dx                             # MJCF slide joint x
  theta: dtheta                     # MJCF hinge joint theta
parameters:
  m_cart: 2.5   # mass, kg
  m_pole: 0.23   # mass, kg
  J_pole: 0.010713564285714286   # inertia about the hinge axis through the centre of mass, kg m^2
  g: 9.81   # gravity, m/s^2
  b_x: 0.1   # joint damping
  b_theta: 0.005   # joint damping
mechanics:
  kinetic: dtheta**2*(J_pole/2 + 0.0648*m_pole) + 0.36*dtheta*dx*m_pole*cos(theta) + dx**2*(m_cart/2 + m_pole/2)
  potential: 0.36*g*m_pole*cos(theta)
  dissipation: b_theta*dtheta**2/2 + b_x*dx**2/2   # the joints' damping
  input: {x: u}   # actuator push: gear 1 on joint x
input:
  transformed: U
  physical: u              # MuJoCo's ctrl
  limit: 50.0                  # the actuator's ctrlrange
domain: {x: [-2.0, 2.0]}   # the joints' ranges
design:
  case: II                  # track the unactuated coordinate
  lqr: {Q: {x: 10, dx: 1, theta: 100, dtheta: 1}, R: 0.01}   # the weights of every LQR comparison (docs/model-file.md)
  # From `ibismc-synth tune examples/mujoco/cart_pole_tuned.yaml --budget 1200 --seed 0 --objective roa
  # --grid 9x11 --grow-box 0.9` run on this file with the gains it had before (kappa1 1.7613, kappa2
  # 0.25796, kappa3 55.46, kappa4 1.2758, kappa5 0.02326, eta1 2.7058, eta2 12.043, eta3 38.398,
  # eta4 0.44134, from `ibismc-synth tune examples/mujoco/cart_pole.yaml --budget 300 --seed 0`); a
  # search within a time budget fits more steps on a faster machine.  Of a 9 x 11 grid of starts at
  # rest over the scenario box (+-0.5 m, +-1 rad), each on the nominal plant and on one parameter
  # draw, 75.8 % settle under the 50 N limit (63.6 % with those gains, 43.4 % with the import's
  # proposed ones; LQR 74.7 %); 55 % of the 22 scenarios, as before.  In MuJoCo
  # (bench/mujoco_roa.py): 63 % of a 7 x 7 grid of starts over +-1 m, +-1.2 rad settle (47 % with
  # the earlier gains), LQR 71 %.
  gains: {kappa1: 1.419, kappa2: 0.4806, kappa3: 29.987, kappa4: 0.14641, kappa5: 0.11796, eta1: 0.0018732, eta2: 7.2233, eta3: 1.6698, eta4: 0.95453}
  switching: sign
reference: {x: 0}
simulation:
  initial: {x: 0.167, theta: 0.333}
  duration: 10
  controller_period: 0.001
scenarios:                   # what `tune` and `robustness` judge the gains on
  box: {x: [-0.5, 0.5], theta: [-1, 1]}
  count: 6
  uncertainty: {m_cart: 0.1, m_pole: 0.1, J_pole: 0.1}   # relative
  draws: 1
  seed: 0
