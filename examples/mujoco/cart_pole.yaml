name: cart_pole
description: Imported from the MuJoCo model cart_pole.xml by ibismc-synth import
# Written by `ibismc-synth import cart_pole.xml` from MuJoCo's compiled model (mujoco 4.2.0):
# each body's mass, centre of mass and inertia, the joints' axes, damping, armature and
# stiffness, the actuator's gear and control range, and gravity.  T and V are the chain's
# energies as MuJoCo's kinematics give them; the tool derives M11..M22 from them (see
# derivation.md), and they match MuJoCo's accelerations (mj_forward) on the domain.  Contacts
# and joint limits are not part of the model: the domain below is the joints' ranges.
coordinates:                 # each with its velocity, in the regular form's order (p1, p2)
  x: dx   # MJCF slide joint x
  theta: dtheta   # MJCF hinge joint theta
parameters:
  m_cart: 2.5   # mass, kg
  m_pole: 0.23   # mass, kg
  J_pole: 0.010713564285714   # inertia about the hinge axis through the centre of mass, kg m^2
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
  case: II                  # regulate x, balance theta
  lqr: {Q: {x: 10, dx: 1, theta: 100, dtheta: 1}, R: 0.01}   # the examples' weights
  # No gains: the synthesis proposes them (the linearized loop's poles at those of the LQR
  # above, with integral states); ibismc-synth tune cart_pole.yaml searches from there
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
