# examples/ball_and_beam.yaml with the gains of the region-of-attraction objective at 1 kHz and 100 Hz;
# reproduce with
#   ibismc-synth tune examples/ball_and_beam_roa.yaml --objective roa --grid 9x11 --map-box \
#       --roa-rates 1000,100 --evaluations 160 --seed 0
# with this file's gains set to the start, the earlier search's result (on the scenario box)
#   {kappa1: 2.1274, kappa2: 0.037655, kappa3: 16.21, kappa4: 0.63621, kappa5: 0.045077,
#    eta1: 0.0225, eta2: 2.6112, eta3: 0.28884, eta4: 1.1753}
# (tuned.yaml's gains). On its 9 x 11 grid over the robustness map's box, at both rates: 85.9 % held
# (the start 81.8 %), 130 gain sets in 113 s on two shared cores; docs/comparisons.md judges it on the
# nominal plant: 85.9 % at 1 kHz and at 100 Hz, LQR's 85.9 % at 1 kHz (1 % at 100 Hz).
name: ball_and_beam_roa
description: >
  Ball rolling on a beam (unactuated ball position rb) tilted by a motor
  (actuated beam angle al). Already in regular form (M12 = 0); H1 has the
  centrifugal term rb al'^2, so assumption 3 holds only on H1d = H1(x4 = 0).
# The ball (mass mb, radius Rb, inertia Jb) rolls without slipping (its spin drb/Rb) on a beam of
# inertia Jbeam about its pivot, tilted by the motor torque tau; the ball's inertia about the
# pivot is Jb + mb rb^2.  The tool derives
#   (mb + Jb/Rb^2) rb'' - mb rb dal^2 + mb g sin(al) = 0
#   Jt al'' + 2 mb rb drb dal + mb g rb cos(al)      = tau,   Jt = Jbeam + Jb + mb rb^2
# and M11..M22 with U = tau: the beam's Coriolis term 2 mb rb drb dal vanishes while the beam is
# still, so it stays in the dynamics (M21).
coordinates: {rb: drb, al: dal}   # each coordinate with its velocity; the tool finds their roles
parameters: {mb: 0.05, Rb: 0.01, Jb: 2.0e-6, Jbeam: 0.02, g: 9.81}
mechanics:                     # each coordinate's drift and gain, and input.u, are derived from these
  kinetic: (mb + Jb/Rb**2)*drb**2/2 + (Jbeam + Jb + mb*rb**2)*dal**2/2
  potential: mb*g*rb*sin(al)
  input: {al: tau}
input:
  transformed: U
  physical: tau
domain: {al: [-0.5, 0.5], rb: [-0.5, 0.5]}
design:
  case: II
  lqr: {Q: {rb: 10, drb: 1, al: 100, dal: 1}, R: 0.01}   # the weights of every LQR comparison (docs/model-file.md)
  # Tuned by `ibismc-synth tune ball_and_beam.yaml --budget 240 --seed 0` (from the gains then in
  # this file, tuned on a box of +-0.3) on the `scenarios` below, whose box reaches the edge of what
  # LQR catches: 20 of the 25 runs settle; the others are the four starts and draws at the box's
  # opposite corners (ball at one end, beam tilted away), which LQR cannot catch either, and the
  # noisy run (its velocities stay outside their bands).  Beside LQR (`ibismc-synth robustness`):
  # region of attraction 83.6 % (88.5 %; 81.3 % with the earlier gains), every +-20 % parameter
  # draw (100 %), down to 50 Hz (LQR 500 Hz), RMS tau under noise 0.30 N m (LQR 4.46, not settled);
  # slowest integral mode 2.3 s.
  gains: {kappa1: 2.3734, kappa2: 0.039068, kappa3: 34.674, kappa4: 0.50949, kappa5: 0.005805, eta1: 0.01331, eta2: 2.9645, eta3: 0.21307, eta4: 2.0003}
  switching: tanh
  boundary_layer: 0.05
simulation:
  initial: {rb: 0.1}
  duration: 10
scenarios:                          # what `ibismc-synth tune` and `robustness` judge the gains on
  box: {rb: [-0.45, 0.45], al: [-0.45, 0.45]}   # to the edge of what LQR catches
  count: 6
  uncertainty: {mb: 0.2, Rb: 0.2, Jb: 0.2, Jbeam: 0.2, g: 0}
  draws: 1
  rates: [100]
  disturbances:
  - {channel: rb, value: 0.05}     # m/s^2 on the ball (a beam tilted by 0.4 deg), from rest
  noise: {rb: 0.001, al: 0.0017}    # 1 mm and 0.1 deg
  seed: 0
