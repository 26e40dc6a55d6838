<!-- A cart-pole in MuJoCo: a cart on a rail (slide joint, driven by a motor) carrying a pole on a
     hinge, upright at qpos = 0.  `ibismc-synth import examples/mujoco/cart_pole.xml` writes its
     model file (README, "From MuJoCo"). -->
<mujoco model="cart_pole">
  <compiler angle="radian" inertiafromgeom="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="cart" pos="0 0 0">
      <joint name="x" type="slide" axis="1 0 0" range="-2 2" damping="0.1"/>
      <geom name="cart" type="box" size="0.15 0.1 0.05" mass="2.5"/>
      <body name="pole" pos="0 0 0">
        <joint name="theta" type="hinge" axis="0 1 0" damping="0.005"/>
        <geom name="pole" type="capsule" fromto="0 0 0 0 0 0.72" size="0.02" mass="0.23"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="push" joint="x" gear="1" ctrllimited="true" ctrlrange="-50 50"/>
  </actuator>
</mujoco>
