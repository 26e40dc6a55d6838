<!-- A cart-pole whose pole's centre of mass sits 2 mm off its axis (a bracket on one side), the
     layout of gymnasium's InvertedPendulum (0.5 mm there): M12/M22 gains a sin term.  The pole is a
     capsule along z with a small box beside it; MuJoCo compiles one body with the combined mass,
     centre of mass and inertia. -->
<mujoco model="offset_pole">
  <compiler angle="radian" inertiafromgeom="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="cart" pos="0 0 0">
      <joint name="x" type="slide" axis="1 0 0" range="-2 2" damping="0.1"/>
      <geom name="cart" type="box" size="0.15 0.1 0.05" mass="1.0"/>
      <body name="pole" pos="0 0 0">
        <joint name="theta" type="hinge" axis="0 1 0" damping="0.002"/>
        <geom name="pole" type="capsule" fromto="0 0 0 0 0 0.6" size="0.02" mass="0.2"/>
        <geom name="bracket" type="box" pos="0.02 0 0.1" size="0.005 0.005 0.02" mass="0.02"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="push" joint="x" gear="1" ctrllimited="true" ctrlrange="-20 20"/>
  </actuator>
</mujoco>
