name: furuta_qube
description: >
  Rotary (Furuta) pendulum of the Quanser QUBE-Servo 2 class, driven by its DC motor in volts, with
  viscous damping on both joints and the pendulum's own inertia about its centre.
# Figures from Quanser's QUBE-Servo 2 user manual (motor, hub, rotary pendulum module):
#   motor: Rm = 8.4 ohm, kt = 0.042 N m/A, km = 0.042 V s/rad, rotor inertia Jm = 4.0e-6 kg m^2;
#   module attachment hub: Jh = 0.6e-6 kg m^2;
#   rotary arm: mr = 0.095 kg, Lr = 0.085 m (motor axis to the pendulum's pivot), its inertia about
#   the motor axis mr Lr^2/12 (the arm is held at its centre) = 5.72e-5 kg m^2;
#   pendulum link: mp = 0.024 kg, Lp = 0.129 m, centre of mass lp = Lp/2 from the pivot, inertia about
#   its centre Jpc = mp Lp^2/12 = 3.33e-5 kg m^2 (about both axes across the rod; ~0 along it);
#   viscous damping Dr = 0.0015 N m s/rad on the arm, Dp = 0.0005 N m s/rad on the pendulum.
# The arm angle th is p1 (the motor drives it), the pendulum angle al from upright is p2: the ratio
# of the inertia's entries M12/M22 = -(mp lp^2 + Jpc)/(mp Lr lp cos(al)) depends on al alone.
# Kinetic energy: the arm and the motor's rotor and hub turn with th; the pendulum's centre moves
# at (Lr th' + lp cos(al) al') along the arm's tangent, -lp sin(al) th' along the arm and
# -lp sin(al) al' vertically; the pendulum turns at al' about the arm and th' sin(al) across it.
coordinates:
  unactuated: {name: th, velocity: dth}
  actuated: {name: al, velocity: dal}
parameters: {Rm: 8.4, kt: 0.042, km: 0.042, Jm: 4.0e-6, Jh: 0.6e-6, mr: 0.095, Lr: 0.085,
             mp: 0.024, Lp: 0.129, Dr: 0.0015, Dp: 0.0005, g: 9.81}
definitions:
  Jr: mr*Lr**2/12 + Jm + Jh
  lp: Lp/2
  Jpc: mp*Lp**2/12
mechanics:
  kinetic: >-
    Jr*dth**2/2 + mp*((Lr**2 + lp**2*sin(al)**2)*dth**2 + 2*Lr*lp*cos(al)*dth*dal + lp**2*dal**2)/2
    + Jpc*(dal**2 + sin(al)**2*dth**2)/2
  potential: mp*g*lp*cos(al)
  dissipation: Dr*dth**2/2 + Dp*dal**2/2
  input: {th: kt*(V - km*dth)/Rm}
input:
  transformed: U
  physical: V
  limit: 10
domain: {al: [-0.6, 0.6]}
design:
  case: II
  gains: {kappa1: 1, kappa2: 1, kappa3: 10, kappa4: 5, kappa5: 0.01,
          eta1: 0.1, eta2: 0.1, eta3: 0.1, eta4: 1}
  switching: tanh
  boundary_layer: 0.05
reference: {th: 0}
simulation:
  initial: {th: 0.1, al: 0.1}
  duration: 5
