<!-- The simulated world: the arm (arm.xml, the robot alone) plus floor, light and the object
     `ball`.  The ball's position and radius are set from the scenario at load time. -->
<mujoco model="reactive_lang_scene">
  <include file="arm.xml"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="0"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.55 0.57 0.6" rgb2="0.45 0.47 0.5" width="300" height="300"/>
    <material name="grid" texture="grid" texrepeat="8 8" reflectance="0"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true" castshadow="false"/>
    <geom name="floor" type="plane" size="3 3 0.05" material="grid" contype="0" conaffinity="0"/>
    <camera name="scene" pos="1.8 -1.4 1.3" xyaxes="0.6 0.8 0 -0.35 0.27 0.9"/>
    <body name="ball" pos="0.5 0 0.05">
      <geom name="ball" type="sphere" size="0.03" rgba="1.0 0.45 0.0 1" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
  <!-- the "ideal" force/torque sensor between link7 and the hand, for comparison with the
       sensorless estimate (World.sensor_wrench) -->
  <sensor>
    <force name="ft_force" site="tcp"/>
    <torque name="ft_torque" site="tcp"/>
  </sensor>
</mujoco>
