name: furuta_qube_swing_up
description: QUBE-Servo-2-class rotary (Furuta) pendulum, motor in volts, swung up from hanging (docs/swing-up.md)
# Quanser's published QUBE-Servo 2 figures (user manual, "System parameters"; the rotary-pendulum
# module), as examples/identify/qube_furuta.yaml writes them:
#   Rm = 8.4 Ohm, kt = 0.042 N m/A, km = 0.042 V s/rad       the motor
#   Jr = Jm + Jh + mr Lr^2/3 = 2.3340e-4 kg m^2                 everything turning with the arm
#   Lr = 0.085 m                                                the arm, motor axis to the pendulum's pivot
#   mp = 0.024 kg, lp = Lp/2 = 0.0645 m, Jp = mp Lp^2/12       the pendulum link (Lp = 0.129 m)
#   Dr = 0.0015 N m s/rad                                       viscous damping of the arm
#   Dp = 0.00005 N m s/rad   the pendulum's: a tenth of the 0.0005 that examples/identify/qube_furuta.yaml
#     writes.  With 0.0005 the pendulum's free swing loses its energy with a time constant Ja/Dp =
#     0.27 s (quality factor 2.9), which a QUBE's pendulum, swinging for many periods when let go,
#     does not; and no input within 10 V swings it up (docs/swing-up.md measures both).
#   +-10 V                                                      the amplifier's range
# theta the arm's angle about the motor's axis, alpha the pendulum's from upright.  The motor's
# current (V - km dtheta)/Rm (its 1.16 mH neglected) gives the arm the torque kt (V - km dtheta)/Rm.
coordinates:
  unactuated: {name: theta, velocity: dtheta}   # p1: the rotary arm, rad
  actuated: {name: alpha, velocity: dalpha}     # p2: the pendulum, rad, 0 upright
parameters: {Jr: 2.3340e-4, Lr: 0.085, mp: 0.024, lp: 0.0645, Jp: 3.3282e-5, g: 9.81,
             Dr: 0.0015, Dp: 0.00005, kt: 0.042, km: 0.042, Rm: 8.4}
definitions:
  Ja: Jp + mp*lp**2            # the pendulum about its pivot
mechanics:
  kinetic: (Jr + mp*Lr**2 + Ja*sin(alpha)**2)*dtheta**2/2 + mp*Lr*lp*cos(alpha)*dtheta*dalpha + Ja*dalpha**2/2
  potential: mp*g*lp*cos(alpha)
  dissipation: Dr*dtheta**2/2 + Dp*dalpha**2/2
  input: {theta: kt*(V - km*dtheta)/Rm}   # the motor's torque on the arm, from its voltage
input:
  transformed: U
  physical: V                   # motor voltage
  limit: 10
# theta: the arm's travel while swinging (the pendulum's cable); alpha: the balance law's domain
domain: {theta: [-3, 3], alpha: [-1.2, 1.2]}
design:
  case: II
  lqr: {Q: {theta: 10, dtheta: 1, alpha: 100, dalpha: 1}, R: 1}
  switching: sign
  swing_up: {}
  # Tuned on the scenarios below (the hand-over box), not by hand; reproduced by
  #   ibismc-synth tune examples/furuta_qube_swing_up.yaml --evaluations 640 --seed 0
  # (with this `gains` line removed: the search starts from the gains proposed from design.lqr).
  gains: {kappa1: 4.8933, kappa2: 6.1046, kappa3: 18.748, kappa4: 4.8956, kappa5: 0.00065232, eta1: 6.2867, eta2: 21.584, eta3: 18.789, eta4: 42.873}
reference: {theta: 0}
# What `ibismc-synth tune` judges the gains on: starts over the swing-up's first hand-over box
# (docs/swing-up.md: (0.9 rad, 1.8 rad/s, 0.3 rad, 1.5 rad/s), the LQR's enter box, which holds the
# IBISMC's 0.7 times it), so that the gains are tuned where the catch happens.
scenarios:
  box: {theta: [-0.9, 0.9], dtheta: [-1.8, 1.8], alpha: [-0.3, 0.3], dalpha: [-1.5, 1.5]}
  count: 8
  draws: 1
  seed: 0
simulation:
  initial: {theta: 0.1, alpha: 0.1}
  duration: 5
  controller_period: 0.001
