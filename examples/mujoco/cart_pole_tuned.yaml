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
  # From `ibismc-synth tune examples/mujoco/cart_pole_tuned.yaml --objective roa --grid 9x11
  # --roa-rates 1000,100 --evaluations 320 --seed 0` run on this file with the gains it had before
  # (kappa1 1.419, kappa2 0.4806, kappa3 29.987, kappa4 0.14641, kappa5 0.11796, eta1 0.0018732,
  # eta2 7.2233, eta3 1.6698, eta4 0.95453: `tune --objective roa --budget 1200 --grow-box 0.9` on the
  # earlier +-0.5 m, +-1 rad box, itself from 300 s of the default `tune` on the import), with the
  # box below: 98 % of the domain, the grid of bench/mujoco_roa.py.  Of its 9 x 11 starts at rest,
  # each on the nominal plant and on one parameter draw, at 1 kHz and at 100 Hz, 47.5 % are held
  # (44.4 % with those gains; LQR 46.5 %).  In MuJoCo (bench/mujoco_roa.py, the same grid, 8 s
  # runs): 47.5 % settle at 1 kHz and 45.5 % at 100 Hz (LQR 47.5 % and 47.5 %); without the cart
  # striking the rail's end stop, which the model has not, 43.4 % and 41.4 % (LQR 39.4 % and 39.4 %).
  gains: {kappa1: 1.1635, kappa2: 0.40983, kappa3: 41.712, kappa4: 0.073379, kappa5: 0.13953, eta1: 0.0025757, eta2: 4.0106, eta3: 1.9288, eta4: 2.3384}
  switching: sign
reference: {x: 0}
simulation:
  initial: {x: 0.167, theta: 0.333}
  duration: 10
  controller_period: 0.001
scenarios:                   # what `tune` and `robustness` judge the gains on
  box: {x: [-1.96, 1.96], theta: [-1.5018, 1.5018]}   # 98 % of the domain: the rail's +-2 m, the pole short of horizontal
  count: 6
  uncertainty: {m_cart: 0.1, m_pole: 0.1, J_pole: 0.1}   # relative
  draws: 1
  seed: 0
