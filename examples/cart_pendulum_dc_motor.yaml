name: cart_pendulum_dc_motor   # identifier; prefix of every generated symbol
description: Quanser IP02 cart driven by its DC motor through a rack and pinion, with the long pendulum; input in volts
# Plant figures of the Quanser IP02 linear servo with one extra cart weight and the long
# single-inverted-pendulum rod, as Quanser publishes them:
#   [1] Quanser, "IP01 and IP02 - Single Inverted Pendulum (SIP) User Manual", Doc. 511 Rev. 03,
#       Table 6 (pendulum figures);
#   [2] Quanser's setup functions config_ip02.m / setup_ip02_sip.m (Quanser Consulting Inc., 2012),
#       which carry the IP02's motor, gearbox and cart figures.
#   Kt = 7.68e-3       motor torque constant, N m/A (1.088 oz in/A) [2]
#   Km = 7.68e-3       back-EMF constant, V s/rad (0.804 mV/RPM) [2]
#   Rm = 2.6           armature (winding) resistance, Ohm [2]
#   Kg = 3.71          planetary gearbox ratio [2]
#   r  = 6.35e-3       motor pinion radius, m (0.25 in, 24 teeth) [2]
#   eta_g = eta_m = 1  gearbox and motor efficiencies: Quanser's IP02 model takes both as 1 [2]
#   Jm = 3.90e-7       rotor moment of inertia, kg m^2 [2]
#   Mc = 0.57 + 0.37   cart with its three cable connectors (0.57 kg) and one extra weight (0.37 kg) [2]
#   bc = Beq = 5.4     equivalent viscous damping seen at the pinion with one weight, N s/m
#                      (4.3 for the cart alone, 6.5 with two weights) [2]
#   m  = 0.230, l = 0.3302, Jp = 7.88e-3   long pendulum: mass kg, pivot to centre of mass m,
#                                         inertia about the centre of mass kg m^2 (rod length 0.6413 m) [1]
#   bp = Bp = 0.0024   pendulum viscous damping at the pivot, N m s/rad [1]
#   +-10 V             the data-acquisition board's analog output range (VMAX_DAC) [2]
# Drive: the motor current is i = (V - Km Kg dx/r)/Rm (winding resistance and back-EMF; the
# inductance is neglected), the force on the cart F = eta_g Kg eta_m Kt i / r, so
#   F = A V - B dx,   A = eta_g Kg eta_m Kt/(Rm r) (N/V),   B = A Kg Km / r (N s/m),
# the input's generalized force on x below.  The rotor's inertia adds Jm Kg^2/r^2 to the cart
# mass (its kinetic energy Jm (Kg dx/r)^2/2).  The tool derives Lagrange's equations
# (theta = 0 upright, Mt = Meq + m, Jt = Jp + m l^2):
#   Mt x'' + m l cos(theta) theta'' - m l dtheta^2 sin(theta) = F - bc dx
#   m l cos(theta) x'' + Jt theta'' - m g l sin(theta)         = -bp dtheta
# and solves them with U = F + m l dtheta^2 sin(theta), so the physical input is the voltage
# V = (U + B dx - m l dtheta^2 sin(theta))/A: the back-EMF and the winding resistance are
# compensated through the input and do not enter the design.
coordinates:                   # each coordinate with its velocity; the tool finds their roles
  x: dx                             # cart position, m
  theta: dtheta                     # pendulum angle from upright, rad
# Meq = 0.94 + Jm Kg^2/r^2 = 0.94 + 0.13313 kg, given as a number: the symbolic stages are
# several times faster with one mass symbol than with the five it is made of.
parameters: {Meq: 1.0731, m: 0.230, l: 0.3302, Jp: 7.88e-3, g: 9.81, bc: 5.4, bp: 0.0024,
             Kt: 7.68e-3, Km: 7.68e-3, Rm: 2.6, Kg: 3.71, r: 6.35e-3, eta_g: 1.0, eta_m: 1.0}
definitions:
  Mt: Meq + m
  Jt: Jp + m*l**2
  A: eta_g*Kg*eta_m*Kt/(Rm*r)
  B: A*Kg*Km/r
mechanics:                     # each coordinate's drift and gain, and input.u, are derived from these
  kinetic: Mt*dx**2/2 + m*l*cos(theta)*dx*dtheta + Jt*dtheta**2/2
  potential: m*g*l*cos(theta)
  dissipation: bc*dx**2/2 + bp*dtheta**2/2     # the cart's equivalent damping and the pivot's
  input: {x: A*V - B*dx}                       # the motor's force on the cart, from the voltage
input:
  transformed: U
  physical: V                         # motor voltage
  limit: 10 V                         # the data-acquisition board's +-10 V analog output [2]
domain: {theta: [-1.2, 1.2]}
design:
  case: II
  lqr: {Q: {x: 10, dx: 1, theta: 100, dtheta: 1}, R: 0.01}   # the weights of every LQR comparison (docs/model-file.md)
  # From `ibismc-synth tune cart_pendulum_dc_motor.yaml --budget 240 --seed 0 --low-noise`, started
  # from gains of `.venv/bin/python bench/quiet_gains.py`: the most robust gains on the scenarios
  # below whose gain from the encoders' noise to u is no higher than LQR's.  Beside LQR
  # (`ibismc-synth robustness`): region of attraction 31.0 % (31.0 %: the same 189 starts settle, the
  # other 420 leave the domain for both, the +-10 V limit cannot catch them), 98.5 % of the
  # parameter draws (100 %), RMS V under the encoders' noise 4.13 V (4.32 V), down to 50 Hz.
  # 22 of the 25 scenarios settle: two edge starts with parameter error leave the domain, and the
  # noisy run does not stay inside the velocity bands (nor does LQR's).
  gains: {kappa1: 0.81104, kappa2: 4.9493, kappa3: 9.374, kappa4: 7.749, kappa5: 0.0001006,
          eta1: 0.40814, eta2: 9.1595, eta3: 25.241, eta4: 0.6005}
  switching: sign
reference: {x: 0}
simulation:
  initial: {x: 0.1, dx: 0, theta: 0.15, dtheta: 0}   # 10 cm off centre, 8.6 degrees
  duration: 15
  controller_period: 0.001
scenarios:                          # what `ibismc-synth tune` and `robustness` judge the gains on
  box: {x: [-0.5, 0.5], theta: [-0.38, 0.38]}   # to the edge of what +-10 V can catch
  count: 6
  uncertainty: {Meq: 0.2, m: 0.2, l: 0.2, Jp: 0.2, bc: 0.3, bp: 0.3, Kt: 0.1, Km: 0.1, Rm: 0.1,
                Kg: 0, r: 0, eta_g: 0, eta_m: 0, g: 0}
  draws: 1
  rates: [100]
  disturbances:
    - {channel: theta, value: 0.5}      # rad/s^2 on theta'', from rest
  noise: {x: 0.00005, theta: 0.0015}   # the encoders' counts: 0.05 mm on the cart, 0.09 deg on the pendulum
  seed: 0
