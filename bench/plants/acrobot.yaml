name: acrobot
description: >
  Acrobot: two links in a vertical plane, the shoulder q1 unactuated, the elbow q2 driven by a
  torque; Spong's figures (two 1 kg links of 1 m and 2 m), viscous damping on both joints.
# m1 = m2 = 1 kg, l1 = 1 m, lc1 = 0.5 m, lc2 = 1 m, I1 = 0.083, I2 = 0.33 kg m^2 about the
# centres; q1 from upright, q2 relative to the first link.  The input drives the elbow q2, so
# M12/M22 = -m12/m11 = -(I2 + m2 lc2^2 + m2 l1 lc2 cos(q2))/m11(q2) depends on q2 alone.
coordinates:
  unactuated: {name: q1, velocity: dq1}
  actuated: {name: q2, velocity: dq2}
parameters: {m1: 1.0, m2: 1.0, l1: 1.0, lc1: 0.5, lc2: 1.0, I1: 0.083, I2: 0.33, b1: 0.01, b2: 0.01,
             g: 9.81}
mechanics:
  kinetic: >-
    (I1 + m1*lc1**2)*dq1**2/2
    + m2*(l1**2*dq1**2 + lc2**2*(dq1 + dq2)**2 + 2*l1*lc2*cos(q2)*dq1*(dq1 + dq2))/2
    + I2*(dq1 + dq2)**2/2
  potential: (m1*lc1 + m2*l1)*g*cos(q1) + m2*lc2*g*cos(q1 + q2)
  dissipation: b1*dq1**2/2 + b2*dq2**2/2
  input: {q2: tau}
input:
  transformed: U
  physical: tau
domain: {q2: [-0.8, 0.8]}
design:
  case: II
  gains: {kappa1: 1, kappa2: 1, kappa3: 5, kappa4: 5, kappa5: 0.01,
          eta1: 0.1, eta2: 0.1, eta3: 0.1, eta4: 1}
  switching: tanh
  boundary_layer: 0.05
reference: {q1: 0}
simulation:
  initial: {q1: 0.05}
  duration: 5
