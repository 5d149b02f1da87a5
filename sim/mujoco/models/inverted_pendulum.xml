<!-- quadcrl's inverted pendulum (thesis §4.6.1 on MuJoCo): a cart on a ±1 m slide with a
     0.6 m pole on a hinge; one motor on the cart, control ±3 (× gear 100 N). Integrated by
     RK4 at 0.02 s; the task steps it twice per action (0.04 s). -->
<mujoco model="quadcrl-inverted-pendulum">
  <compiler angle="radian"/>
  <option timestep="0.02" integrator="RK4"/>
  <!-- mj_resetData clears all of mjData; with MuJoCo's default sizes (njmax 500, whose
       efc_AR alone is 2 MB) a reset cost 34 µs, more than two steps. This model needs at most
       2 constraint rows, no contacts and < 150 numbers of stack: reset + forward 1.5 µs. -->
  <size njmax="20" nconmax="4" nstack="20000"/>
  <default>
    <joint damping="1" limited="true"/>
    <geom contype="0" conaffinity="0" rgba="0.7 0.7 0.1 1"/>
  </default>
  <worldbody>
    <geom name="rail" type="capsule" fromto="-1 0 0 1 0 0" size="0.02" rgba="0.3 0.3 0.7 1" mass="1"/>
    <body name="cart">
      <joint name="slider" type="slide" axis="1 0 0" range="-1 1"/>
      <geom name="cart" type="capsule" fromto="-0.1 0 0 0.1 0 0" size="0.1" mass="10"/>
      <body name="pole">
        <joint name="hinge" type="hinge" axis="0 1 0" range="-1.5708 1.5708"/>
        <geom name="pole" type="capsule" fromto="0 0 0 0.001 0 0.6" size="0.049" mass="5"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="push" joint="slider" gear="100" ctrllimited="true" ctrlrange="-3 3"/>
  </actuator>
</mujoco>
