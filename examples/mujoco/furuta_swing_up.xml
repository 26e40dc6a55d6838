<!-- examples/mujoco/furuta.xml with one change: the pendulum's joint damping is 5e-5 N m s/rad,
     a tenth of the 0.0005 of Quanser's parameter file, the figure examples/furuta_qube_swing_up.yaml
     uses.  With 0.0005 the pendulum's free swing loses its energy with a time constant of 0.27 s
     and no input within 10 V swings it up from hanging (docs/swing-up.md measures it); a QUBE's
     pendulum, let go, swings for many periods.  This file is swung up from hanging in MuJoCo's own
     integration (docs/swing-up.md, "In MuJoCo's own integration").
     `ibismc-synth import examples/mujoco/furuta_swing_up.xml` writes the start of
     examples/mujoco/furuta_swing_up.yaml, to which that file adds its `domain` and `design.swing_up`. -->
<!-- A rotary (Furuta) pendulum with the published figures of a Quanser QUBE-Servo 2 and its
     pendulum module: the motor turns the arm about the vertical, and the pendulum swings about
     the arm's own axis, at its tip.  qpos = 0 is the pendulum upright, the arm along x.

     Figures (QUBE-Servo 2 datasheet and Quanser's parameter file for it):
       motor      Rm = 8.4 ohm, kt = 0.042 N m/A, km = 0.042 V s/rad, rotor inertia Jm = 4.0e-6 kg m^2
       load hub   mh = 0.0106 kg, rh = 0.0111 m, Jh = 0.6e-6 kg m^2
       arm        Mr = 0.095 kg, Lr = 0.085 m (the pendulum's pivot), Jr = Mr Lr^2/12 about its centre,
                  equivalent viscous damping Dr = 0.0015 N m s/rad
       pendulum   Mp = 0.024 kg, Lp = 0.129 m, Jp = Mp Lp^2/12 about its centre, Dp = 0.0005 N m s/rad
     Not published, and chosen: the arm's and the hub's inertias about axes they never turn about
     (MuJoCo needs them positive), the pendulum's about its own length (a 9.4 mm rod's
     Mp r^2/2), and the +-10 V the motor's voltage is limited to.

     The motor is MuJoCo's affine actuator with the voltage as ctrl: its torque
     kt (V - km theta')/Rm is gain V + bias theta' with gain kt/Rm = 0.005 N m/V and bias
     -kt km/Rm = -0.00021 N m s/rad.  The rotor's inertia is the arm joint's armature.
     `ibismc-synth import examples/mujoco/furuta.xml` writes examples/mujoco/furuta.yaml. -->
<mujoco model="furuta_swing_up">
  <compiler angle="radian"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="hub" pos="0 0 0.1">
      <joint name="theta" type="hinge" axis="0 0 1" armature="4.0e-6" damping="0.0015"/>
      <inertial pos="0 0 0" mass="0.0106" diaginertia="3.0e-7 3.0e-7 0.6e-6"/>
      <geom type="cylinder" size="0.0111 0.004" mass="0" rgba="0.2 0.2 0.2 1"/>
      <body name="arm">
        <inertial pos="0.0425 0 0" mass="0.095" diaginertia="1.0e-7 5.7197916666666667e-05 5.7197916666666667e-05"/>
        <geom type="capsule" fromto="0 0 0 0.085 0 0" size="0.004" mass="0" rgba="0.8 0.1 0.1 1"/>
        <body name="pendulum" pos="0.085 0 0">
          <joint name="alpha" type="hinge" axis="1 0 0" damping="0.00005"/>
          <inertial pos="0 0 0.0645" mass="0.024" diaginertia="3.3282e-05 3.3282e-05 2.6508e-07"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.129" size="0.0047" mass="0" rgba="0.8 0.8 0.8 1"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <general name="motor" joint="theta" gainprm="0.005" biastype="affine" biasprm="0 0 -0.00021"
             ctrllimited="true" ctrlrange="-10 10"/>
  </actuator>
</mujoco>
