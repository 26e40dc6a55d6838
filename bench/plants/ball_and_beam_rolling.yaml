name: ball_and_beam_rolling
description: >
  Ball rolling on a beam, the ball's own rotation coupled to the beam's (its spin is al' - rb'/Rb),
  the beam's inertia about its pivot and its centre of mass below the pivot, viscous damping on both.
# Ball: mb = 0.064 kg, radius Rb = 0.0127 m, solid (Jb = 2/5 mb Rb^2); beam: Jbeam = 0.02 kg m^2
# about its pivot, mass mbeam = 0.3 kg with its centre db = 0.01 m below the pivot.  The ball's
# kinetic energy is its centre's, mb (rb'^2 + rb^2 al'^2)/2, and its rotation's, Jb (al' - rb'/Rb)^2/2:
# the inertia couples rb and al (m12 = -Jb/Rb), so M12 != 0 and G' is a constant.
coordinates:
  unactuated: {name: rb, velocity: drb}
  actuated: {name: al, velocity: dal}
parameters: {mb: 0.064, Rb: 0.0127, Jbeam: 0.02, mbeam: 0.3, db: 0.01, bb: 0.001, ba: 0.002, g: 9.81}
definitions:
  Jb: 2*mb*Rb**2/5
mechanics:
  kinetic: mb*(drb**2 + rb**2*dal**2)/2 + Jb*(dal - drb/Rb)**2/2 + Jbeam*dal**2/2
  potential: mb*g*rb*sin(al) - mbeam*g*db*cos(al)
  dissipation: bb*drb**2/2 + ba*dal**2/2
  input: {al: tau}
input:
  transformed: U
  physical: tau
domain: {al: [-0.5, 0.5], rb: [-0.5, 0.5]}
design:
  case: II
  gains: {kappa1: 1.7781, kappa2: 0.094301, kappa3: 39.979, kappa4: 1.2054, kappa5: 0.0048611,
          eta1: 1.1922, eta2: 4.9949, eta3: 15.612, eta4: 2.752}
  switching: tanh
  boundary_layer: 0.05
simulation:
  initial: {rb: 0.1}
  duration: 10
