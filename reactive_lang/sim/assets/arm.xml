<!--
  reactive_lang arm: a 7-DOF arm with the Franka Emika Panda's public kinematics (modified DH,
  Franka's robot-and-interface specification) and identified inertial parameters (Gaz et al.,
  IEEE RA-L 2019), see shared/data/panda.md.  The robot alone: this file is read both by MuJoCo
  (through scene.xml) and by pinocchio.buildModelFromMJCF, whose parser reads only the first
  top-level body tree.

  Body frames are the DH link frames: body i sits at (a_{i-1}, -d_i sin(alpha_{i-1}), d_i cos(alpha_{i-1}))
  in body i-1, rotated by alpha_{i-1} about x, and joint i turns about its local z axis.
  Inertials are given in these frames (fullinertia = Ixx Iyy Izz Ixy Ixz Iyz).

  Joint velocity and acceleration limits have no MJCF attribute: they live in <custom> numerics
  (qd_max [rad/s], qdd_max [rad/s^2]), read by reactive_lang.robot.model.
  Joint damping and frictionloss describe the *plant's* friction; the controller does not read them
  (its friction model is identified or configured separately, so model and plant differ).
-->
<mujoco model="reactive_lang_arm">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>

  <custom>
    <numeric name="qd_max" data="2.175 2.175 2.175 2.175 2.61 2.61 2.61"/>
    <numeric name="qdd_max" data="15 7.5 10 12.5 15 20 20"/>
  </custom>

  <default>
    <default class="arm">
      <joint type="hinge" axis="0 0 1" armature="0.1"/>
      <!-- contype 2, conaffinity 0: the links collide with the scene's table (conaffinity 2),
           never with each other (world.ROBOT_CONTACT_BIT) -->
      <geom type="capsule" contype="2" conaffinity="0" group="1" rgba="0.92 0.92 0.95 1"/>
      <default class="wrist">
        <joint armature="0.05"/>
      </default>
      <default class="finger">
        <joint type="slide" range="0 0.04" damping="5" armature="0.05" frictionloss="0"/>
        <!-- stiff pads (direct stiffness 30 kN/m, damping 300 N·s/m): MuJoCo's default contact is
             soft in proportion to the bodies' mass, and pinched a 50 g ball 12 mm deep at 20 N -->
        <geom type="box" size="0.01 0.008 0.027" rgba="0.3 0.3 0.32 1" friction="1.2 0.01 0.0001" condim="4"
              solref="-30000 -300"/>
        <!-- force-limited position servo per finger: 0.04 m of error gives 80 N, clamped at 70 N
             (World.command_gripper lowers the clamp to the commanded grasp force) -->
        <position kp="2000" kv="40" ctrlrange="0 0.04" forcerange="-70 70"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="link0" childclass="arm">
      <inertial pos="0 0 0.05" mass="2.9" diaginertia="0.01 0.01 0.01"/>
      <geom name="base" type="cylinder" size="0.09 0.07" pos="0 0 0.07" rgba="0.3 0.3 0.32 1"/>
      <body name="link1" pos="0 0 0.333">
        <inertial pos="0.003875 0.002081 -0.04762" mass="4.970684"
                  fullinertia="0.70337 0.70661 0.009117 -0.000139 0.006772 0.019169"/>
        <joint name="joint1" range="-2.8973 2.8973" damping="0.6" frictionloss="0.4"/>
        <geom size="0.06" fromto="0 0 -0.2 0 0 0"/>
        <body name="link2" quat="0.70710678 -0.70710678 0 0">
          <inertial pos="-0.003141 -0.02872 0.003495" mass="0.646926"
                    fullinertia="0.007962 0.02811 0.025995 -0.003925 0.010254 0.000704"/>
          <joint name="joint2" range="-1.7628 1.7628" damping="0.6" frictionloss="0.4"/>
          <geom size="0.06" fromto="0 0 -0.06 0 0 0.06"/>
          <geom size="0.055" fromto="0 0 0 0 -0.24 0"/>
          <body name="link3" pos="0 -0.316 0" quat="0.70710678 0.70710678 0 0">
            <inertial pos="0.027518 0.039252 -0.066502" mass="3.228604"
                      fullinertia="0.037242 0.036155 0.01083 -0.004761 -0.011396 -0.012805"/>
            <joint name="joint3" range="-2.8973 2.8973" damping="0.5" frictionloss="0.3"/>
            <geom size="0.055" fromto="0.0825 0 -0.06 0.0825 0 0.04"/>
            <body name="link4" pos="0.0825 0 0" quat="0.70710678 0.70710678 0 0">
              <inertial pos="-0.05317 0.104419 0.027454" mass="3.587895"
                        fullinertia="0.025853 0.019552 0.028323 0.007796 -0.001332 0.008641"/>
              <joint name="joint4" range="-3.0718 -0.0698" damping="0.5" frictionloss="0.3"/>
              <site name="elbow" pos="0 0 0" size="0.02" rgba="0.1 0.8 0.1 1"/>
              <geom size="0.055" fromto="0 0 -0.06 0 0 0.06"/>
              <geom size="0.05" fromto="-0.0825 0.06 0 -0.0825 0.3 0"/>
              <body name="link5" pos="-0.0825 0.384 0" quat="0.70710678 -0.70710678 0 0">
                <inertial pos="-0.011953 0.041065 -0.038437" mass="1.225946"
                          fullinertia="0.035549 0.029474 0.008627 -0.002117 -0.004037 0.000229"/>
                <joint name="joint5" class="wrist" range="-2.8973 2.8973" damping="0.3" frictionloss="0.2"/>
                <geom size="0.045" fromto="0 0 -0.2 0 0 -0.02"/>
                <body name="link6" quat="0.70710678 0.70710678 0 0">
                  <inertial pos="0.060149 -0.014117 -0.010517" mass="1.666555"
                            fullinertia="0.001964 0.004354 0.005433 0.000109 -0.001158 0.000341"/>
                  <joint name="joint6" class="wrist" range="-0.0175 3.7525" damping="0.3" frictionloss="0.2"/>
                  <geom size="0.045" fromto="0 0 -0.04 0 0 0.04"/>
                  <geom size="0.04" fromto="0 0 0 0.088 0 0"/>
                  <body name="link7" pos="0.088 0 0" quat="0.70710678 0.70710678 0 0">
                    <inertial pos="0.010517 -0.004252 0.061597" mass="0.735522"
                              fullinertia="0.012516 0.010027 0.004815 -0.000428 -0.001196 -0.000741"/>
                    <joint name="joint7" class="wrist" range="-2.8973 2.8973" damping="0.2" frictionloss="0.15"/>
                    <geom size="0.04" fromto="0 0 -0.03 0 0 0.08"/>
                    <body name="hand" pos="0 0 0.107" quat="0.92387953 0 0 -0.38268343">
                      <!-- camera and mount; the hand's own mass is in link7's identified inertia -->
                      <inertial pos="0.04 0 0.035" mass="0.1" diaginertia="0.0001 0.0001 0.0001"/>
                      <geom name="palm" type="box" size="0.025 0.1 0.025" pos="0 0 0.03" rgba="0.3 0.3 0.32 1"/>
                      <!-- two fingers, each on a slide joint along the hand's y axis (the Panda hand's
                           0-0.04 m per finger, 70 N): the joint is the pad's inner face's distance from
                           the TCP axis, so the opening between the pads is their sum.  The fingers'
                           mass is the Panda's (15 g each).  Their pads carry torsional friction
                           (condim 4) so that a held object does not spin out.  The start opening,
                           0.022 m each, is the fixed fingers' of earlier versions (RobotSpec.gripper). -->
                      <body name="finger_left" pos="0 0 0.0584">
                        <inertial pos="0 0.008 0.0216" mass="0.015" diaginertia="4e-6 4e-6 1e-6"/>
                        <joint name="finger_joint1" class="finger" axis="0 1 0"/>
                        <geom name="finger_left" class="finger" pos="0 0.008 0.0216"/>
                      </body>
                      <body name="finger_right" pos="0 0 0.0584">
                        <inertial pos="0 -0.008 0.0216" mass="0.015" diaginertia="4e-6 4e-6 1e-6"/>
                        <joint name="finger_joint2" class="finger" axis="0 -1 0"/>
                        <geom name="finger_right" class="finger" pos="0 -0.008 0.0216"/>
                      </body>
                      <site name="tcp" pos="0 0 0.1034" size="0.01" rgba="0.1 0.1 0.9 1"/>
                      <!-- eye-in-hand camera on the palm's side, looking along the approach
                           direction (hand +z), tilted 13.5 deg towards the TCP axis so that the two
                           axes meet 0.25 m ahead; MuJoCo cameras look along their -z, hence the half
                           turn about x.  fovy 60 deg at 320x240 gives a focal length of 207.8 px. -->
                      <geom name="camera_body" type="box" size="0.02 0.015 0.012" pos="0.06 0 0.03" rgba="0.1 0.1 0.1 1"/>
                      <camera name="eye" pos="0.06 0 0.045" quat="0 0.99307283 0 0.11750042" fovy="60" resolution="320 240"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="motor1" joint="joint1" ctrlrange="-87 87"/>
    <motor name="motor2" joint="joint2" ctrlrange="-87 87"/>
    <motor name="motor3" joint="joint3" ctrlrange="-87 87"/>
    <motor name="motor4" joint="joint4" ctrlrange="-87 87"/>
    <motor name="motor5" joint="joint5" ctrlrange="-12 12"/>
    <motor name="motor6" joint="joint6" ctrlrange="-12 12"/>
    <motor name="motor7" joint="joint7" ctrlrange="-12 12"/>
    <position name="finger1" class="finger" joint="finger_joint1"/>
    <position name="finger2" class="finger" joint="finger_joint2"/>
  </actuator>
</mujoco>
