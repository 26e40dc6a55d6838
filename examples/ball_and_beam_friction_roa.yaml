# examples/ball_and_beam_friction.yaml with the region-of-attraction gains of
# examples/ball_and_beam_roa.yaml (its header gives their command, on the plant without friction). From
# them, on this plant,
#   ibismc-synth tune examples/ball_and_beam_friction_roa.yaml --objective roa --grid 9x11 --map-box \
#       --roa-rates 1000,100 --evaluations 160 --seed 1
# found no better gain set (130 sets in 110 s on two shared cores; 85.9 % of its grid at both rates),
# nor the same search from the earlier roa-tuned gains
#   {kappa1: 1.3747, kappa2: 1.0988, kappa3: 46.703, kappa4: 7.529, kappa5: 0.045866,
#    eta1: 0.58444, eta2: 6.8034, eta3: 29.946, eta4: 0.47108}
# (83.8 %, seed 0). docs/comparisons.md judges it on the nominal plant: 85.9 % at 1 kHz and at
# 100 Hz, LQR's 85.9 % at 1 kHz (1 % at 100 Hz).
name: ball_and_beam_friction_roa
description: >
  Ball and beam with viscous rolling friction on the ball and friction at the beam's pivot.
# The ball and beam of examples/ball_and_beam.yaml with the generalized forces -cb*drb on the
# ball (viscous rolling friction, Rayleigh's function below) and tau - cp*dal on the beam (the
# motor torque less the pivot's friction, the input's generalized force).  The tool derives
#   (mb + Jb/Rb^2) rb'' - mb rb dal^2 + mb g sin(al) = -cb drb
#   Jt al'' + 2 mb rb drb dal + mb g rb cos(al)      = tau - cp dal
# with U = tau - cp dal (tau = U + cp dal compensates the pivot friction).  The input does not
# reach rb'' (M12 = 0): the ball's friction is unmatched and enters H1 as a velocity term (the
# report's friction section says so).  cb = 0.01 N s/m and cp = 0.005 N m s/rad are
# illustrative values, not those of a particular rig.
coordinates: {rb: drb, al: dal}   # each coordinate with its velocity; the tool finds their roles
parameters: {mb: 0.05, Rb: 0.01, Jb: 2.0e-6, Jbeam: 0.02, g: 9.81, cb: 0.01, cp: 0.005}
mechanics:                     # each coordinate's drift and gain, and input.u, are derived from these
  kinetic: (mb + Jb/Rb**2)*drb**2/2 + (Jbeam + Jb + mb*rb**2)*dal**2/2
  potential: mb*g*rb*sin(al)
  dissipation: cb*drb**2/2
  input: {al: tau - cp*dal}            # the motor torque less the pivot's friction
input:
  transformed: U
  physical: tau
domain: {al: [-0.5, 0.5], rb: [-0.5, 0.5]}
design:
  case: II
  lqr: {Q: {rb: 10, drb: 1, al: 100, dal: 1}, R: 0.01}   # the weights of every LQR comparison (docs/model-file.md)
  # Tuned by `ibismc-synth tune ball_and_beam_friction.yaml --budget 240 --seed 0` (from the gains
  # then in this file, tuned on a box of +-0.3) on the `scenarios` below, whose box reaches the edge
  # of what LQR catches: 20 of the 25 runs settle; the others are the four starts and draws at the
  # box's opposite corners (ball at one end, beam tilted away), which LQR cannot catch either, and
  # the noisy run.  Beside LQR (`ibismc-synth robustness`): region of attraction 85.9 % (88.8 %;
  # 82.3 % with the earlier gains), every +-20 % parameter draw (100 %), down to 50 Hz (LQR 500 Hz),
  # RMS tau under noise 0.37 N m (LQR 4.23, not settled); slowest integral mode 1.5 s.
  gains: {kappa1: 2.3734, kappa2: 0.039068, kappa3: 34.674, kappa4: 0.50949, kappa5: 0.005805, eta1: 0.01331, eta2: 2.9645, eta3: 0.21307, eta4: 2.0003}
  switching: tanh
  boundary_layer: 0.05
simulation:
  initial: {rb: 0.1}
  duration: 10
scenarios:                          # what `ibismc-synth tune` and `robustness` judge the gains on
  box: {rb: [-0.45, 0.45], al: [-0.45, 0.45]}   # to the edge of what LQR catches
  count: 6
  uncertainty: {mb: 0.2, Rb: 0.2, Jb: 0.2, Jbeam: 0.2, g: 0, cb: 0.3, cp: 0.3}
  draws: 1
  rates: [100]
  disturbances:
  - {channel: rb, value: 0.05}     # m/s^2 on the ball (a beam tilted by 0.4 deg), from rest
  noise: {rb: 0.001, al: 0.0017}    # 1 mm and 0.1 deg
  seed: 0
