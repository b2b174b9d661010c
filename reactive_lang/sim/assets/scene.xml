<!-- The simulated world: the arm (arm.xml, the robot alone) plus floor, light and the object
     `ball`.  The ball's position and radius are set from the scenario at load time. -->
<mujoco model="reactive_lang_scene">
  <include file="arm.xml"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <visual>
    <global offwidth="640" offheight="480"/>
    <!-- software rendering (EGL on Mesa) budget: no shadow map, no multisampling (the eye image
         is thresholded, anti-aliasing buys nothing), coarser tessellation: 4.0 -> ~2 ms a frame -->
    <quality shadowsize="0" offsamples="0" numslices="20" numstacks="12"/>
  </visual>
  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true" castshadow="false"/>
    <!-- untextured: texture sampling is a quarter of a software-rendered frame -->
    <!-- the table: its surface is the plane z = pos[2] (the compiler refuses constant targets below
         it, sim.scenario.table_height); the robot's geoms collide with it (contype 2, set by
         world.plant_model), nothing else does: the ball stays non-colliding -->
    <geom name="floor" type="plane" size="3 3 0.05" rgba="0.5 0.52 0.55 1" contype="0" conaffinity="2"/>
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
