name: reaction_wheel
description: A reaction-wheel pendulum as a newcomer writes it from a blank file (issue 28's suite)
# The pendulum (q, 0 upright) carries a wheel (phi, relative to the pendulum) that a motor turns;
# the figures are a bench rig's, rounded, with viscous friction on both joints.  The wheel's
# angle is free: its domain is where A4 holds, |phi| < (pi/2) J1/Jw = 24.4 rad with J1 the
# pendulum's and the wheel's inertia about the pivot (the tool's refusal names that bound).
coordinates: {q: dq, phi: dphi}
parameters:
  mp: 0.3 kg
  lp: 0.12 m
  Jp: 0.0015 kg*m^2
  Jw: 0.0004 kg*m^2
  g: 9.81
  bp: 0.0002
  bw: 0.00005
mechanics:
  kinetic: (Jp + mp*lp**2)*dq**2/2 + Jw*(dq + dphi)**2/2
  potential: mp*g*lp*cos(q)
  dissipation: bp*dq**2/2 + bw*dphi**2/2
  input: {phi: tau}
input: {transformed: U, physical: tau, limit: 0.3 N*m}
domain: {q: [-0.6, 0.6], phi: [-20, 20]}
simulation: {initial: {q: 0.2}, duration: 8}
