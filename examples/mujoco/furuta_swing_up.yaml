name: furuta_swing_up
description: Imported from the MuJoCo model furuta_swing_up.xml by ibismc-synth import
# Written by `ibismc-synth import furuta_swing_up.xml` from MuJoCo's compiled model (mujoco 4.2.0):
# each body's mass, centre of mass and inertia, the joints' axes, damping, armature and
# stiffness, the actuator's gear and control range, and gravity.  T and V are the chain's
# energies as MuJoCo's kinematics give them; the tool derives M11..M22 from them (see
# derivation.md), and they match MuJoCo's accelerations (mj_forward) on the domain.  Contacts
# and joint limits are not part of the model: the domain below is the joints' ranges.
coordinates:                 # each with its velocity, in the regular form's order (p1, p2)
  theta: dtheta   # MJCF hinge joint theta
  alpha: dalpha   # MJCF hinge joint alpha
parameters:
  m_hub: 0.0106   # mass, kg
  J_hub: 6e-07   # inertia about the hinge axis through the centre of mass, kg m^2
  m_arm: 0.095   # mass, kg
  J_arm: 5.719791666666667e-05   # inertia about the hinge axis through the centre of mass, kg m^2
  m_pendulum: 0.024   # mass, kg
  J_pendulum_xx: 3.3282e-05   # moment of inertia about axis x through the centre of mass, in the body's frame, kg m^2
  J_pendulum_yy: 3.3282e-05   # moment of inertia about axis y through the centre of mass, in the body's frame, kg m^2
  J_pendulum_zz: 2.6508e-07   # moment of inertia about axis z through the centre of mass, in the body's frame, kg m^2
  g: 9.81   # gravity, m/s^2
  a_theta: 4e-06   # joint armature
  b_theta: 0.0015   # joint damping
  b_alpha: 5e-05   # joint damping
  gear: 0.005   # actuator gear times gain
mechanics:
  kinetic: dalpha**2*(J_pendulum_xx/2 + 0.002080125*m_pendulum) - 0.0054825*dalpha*dtheta*m_pendulum*cos(alpha) + dtheta**2*(J_arm/2 + J_hub/2 + J_pendulum_yy*sin(alpha)**2/2 - J_pendulum_zz*sin(alpha)**2/2 + J_pendulum_zz/2 + a_theta/2 + 0.000903125*m_arm + 0.002080125*m_pendulum*sin(alpha)**2 + 0.0036125*m_pendulum)
  potential: 0.0645*g*m_pendulum*cos(alpha)
  dissipation: b_alpha*dalpha**2/2 + b_theta*dtheta**2/2   # the joints' damping
  input: {theta: "-0.00021*dtheta + gear*u"}   # actuator motor: gear 1 on joint theta
input:
  transformed: U
  physical: u              # MuJoCo's ctrl
  limit: 10.0                  # the actuator's ctrlrange
design:
  case: II                  # regulate theta, balance alpha
  lqr: {Q: {theta: 10, dtheta: 1, alpha: 100, dalpha: 1}, R: 0.01}   # the examples' weights
  # No gains: the synthesis proposes them (the linearized loop's poles at those of the LQR
  # above, with integral states); ibismc-synth tune furuta_swing_up.yaml searches from there
  switching: sign
  swing_up: {}              # every number proposed (docs/swing-up.md)
reference: {theta: 0}
# Added to the import's output: the arm's travel while swinging (the pendulum's cable) and the
# balance law's domain; MuJoCo's joints have no range here, so the import writes none.
domain: {theta: [-3, 3], alpha: [-1.2, 1.2]}
simulation:
  initial: {theta: 0.333, alpha: 0.333}
  duration: 10
  controller_period: 0.001
scenarios:                   # what `tune` and `robustness` judge the gains on
  box: {theta: [-1, 1], alpha: [-1, 1]}
  count: 6
  uncertainty: {m_hub: 0.1, J_hub: 0.1, m_arm: 0.1, J_arm: 0.1, m_pendulum: 0.1, J_pendulum_xx: 0.1, J_pendulum_yy: 0.1, J_pendulum_zz: 0.1}   # relative
  draws: 1
  seed: 0
