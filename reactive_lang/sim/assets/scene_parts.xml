<!-- The scene around a profile's robot: World builds that plant as the robot's MjSpec plus the
     bodies below (the default arm's plant is scene.xml, which holds the same parts in its
     worldbody): `scene_static` carries floor, light and the viewing camera `scene`; `ball` is the
     object.  Options and visual settings are scene.xml's (copied by World).  The ball's position
     and radius are set from the scenario at load time. -->
<mujoco model="reactive_lang_scene_parts">
  <worldbody>
    <body name="scene_static">
      <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true" castshadow="false"/>
      <!-- untextured: texture sampling is a quarter of a software-rendered frame -->
      <!-- the table: its surface is the plane z = pos[2] (the compiler refuses constant targets below
           it, sim.scenario.table_height); the robot's geoms collide with it (contype 2, set by
           world.plant_model), nothing else does: the ball stays non-colliding -->
      <geom name="floor" type="plane" size="3 3 0.05" rgba="0.5 0.52 0.55 1" contype="0" conaffinity="2"/>
      <camera name="scene" pos="1.8 -1.4 1.3" xyaxes="0.6 0.8 0 -0.35 0.27 0.9"/>
    </body>
    <body name="ball" pos="0.5 0 0.05">
      <geom name="ball" type="sphere" size="0.03" rgba="1.0 0.45 0.0 1" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
