<!-- quadcrl's reacher: a planar 2-link arm (two 0.1 m links; the first joint turns freely,
     the second within ±3 rad) and a target on two slide joints that the task places at
     random. Motors ±1 (× gear 200). RK4 at 0.01 s; the task steps it twice per action. -->
<mujoco model="quadcrl-reacher">
  <compiler angle="radian"/>
  <option timestep="0.01" integrator="RK4"/>
  <!-- mj_resetData clears all of mjData; with MuJoCo's default sizes (njmax 500, whose
       efc_AR alone is 2 MB) a reset cost 34 µs, more than two steps. This model needs at most
       2 constraint rows, no contacts and < 150 numbers of stack: reset + forward 1.5 µs. -->
  <size njmax="20" nconmax="4" nstack="20000"/>
  <default>
    <joint damping="1" armature="1"/>
    <geom contype="0" conaffinity="0" density="1000" rgba="0.7 0.7 0.1 1"/>
  </default>
  <worldbody>
    <body name="arm0" pos="0 0 0.01">
      <joint name="shoulder" type="hinge" axis="0 0 1" limited="false"/>
      <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.01"/>
      <body name="arm1" pos="0.1 0 0">
        <joint name="elbow" type="hinge" axis="0 0 1" limited="true" range="-3 3"/>
        <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.01"/>
        <body name="fingertip" pos="0.11 0 0">
          <geom type="sphere" size="0.01" rgba="0.1 0.8 0.6 1"/>
        </body>
      </body>
    </body>
    <body name="target" pos="0 0 0.01">
      <joint name="target_x" type="slide" axis="1 0 0" limited="true" range="-0.27 0.27" damping="0" armature="0"/>
      <joint name="target_y" type="slide" axis="0 1 0" limited="true" range="-0.27 0.27" damping="0" armature="0"/>
      <geom type="sphere" size="0.009" rgba="0.9 0.2 0.2 1"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="shoulder" joint="shoulder" gear="200" ctrllimited="true" ctrlrange="-1 1"/>
    <motor name="elbow" joint="elbow" gear="200" ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
