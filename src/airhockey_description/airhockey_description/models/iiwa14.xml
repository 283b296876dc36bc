<!--
  KUKA LBR iiwa14 with the air hockey mallet: the project's own description, written from the
  numbers in docs/table_and_robot.md. This single file is loaded by MuJoCo (attached twice into
  the table scene, see airhockey_sim_bridge/sim/scene.py) and by Pinocchio (kinematics.py).
  The base body sits at the origin of the arm's robot frame. Only the mallet geom collides.
  Joint ranges and actuator torque ranges must equal airhockey_description/limits.py (tested).
-->
<mujoco model="iiwa14">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="iiwa">
      <joint type="hinge" axis="0 0 1"/>
      <geom type="capsule" contype="0" conaffinity="0" group="1" density="0" rgba="0.85 0.45 0.1 1"/>
      <motor ctrllimited="true"/>
    </default>
    <!-- Priority 0, as the challenge's mallet geom (its iiwa files give "ee" no class, so not
         the priority 2 of their class "robot"): at equal priority MuJoCo mixes a contact's
         parameters, friction by the larger value, so the mallet-puck contact takes the puck's
         friction (1, 0.005, 0.0001), condim 4. -->
    <default class="mallet">
      <geom type="cylinder" size="0.04815 0.03" friction="0 0 0" solref="0.02 0.3" priority="0"
            condim="4" contype="0" conaffinity="0" group="0" density="0" rgba="0.9 0.1 0.1 1"/>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="iiwa">
      <geom type="cylinder" size="0.11 0.08" pos="0 0 0.08" rgba="0.3 0.3 0.3 1"/>
      <body name="link1" pos="0 0 0.1575">
        <joint name="joint1" range="-2.96706 2.96706" damping="0.3303" frictionloss="0.3845"/>
        <inertial pos="0 -0.0339 0.1225" mass="8.2405" diaginertia="0.0330 0.0330 0.0120"/>
        <geom fromto="0 0 0 0 0 0.2025" size="0.07"/>
        <body name="link2" pos="0 0 0.2025" quat="0 0 0.7071068 0.7071068">
          <joint name="joint2" range="-2.0944 2.0944" damping="0.2122" frictionloss="0.4963"/>
          <inertial pos="0.0034 0.0348 0.0467" mass="6.3579" diaginertia="0.0310 0.0300 0.0110"/>
          <geom fromto="0 0 0 0 0.2045 0" size="0.07"/>
          <body name="link3" pos="0 0.2045 0" quat="0 0 0.7071068 0.7071068">
            <joint name="joint3" range="-2.96706 2.96706" damping="0.1" frictionloss="0.1740"/>
            <inertial pos="-0.0015 0.0315 0.1336" mass="4.0428" diaginertia="0.0250 0.0240 0.0080"/>
            <geom fromto="0 0 0 0 0 0.2155" size="0.065"/>
            <body name="link4" pos="0 0 0.2155" quat="0.7071068 0.7071068 0 0">
              <joint name="joint4" range="-2.0944 2.0944" damping="0.2190" frictionloss="0.3751"/>
              <inertial pos="-0.0025 0.0535 0.0372" mass="3.6422" diaginertia="0.0060 0.0055 0.0040"/>
              <geom fromto="0 0 0 0 0.1845 0" size="0.065"/>
              <body name="link5" pos="0 0.1845 0" quat="0 0 0.7071068 0.7071068">
                <joint name="joint5" range="-2.96706 2.96706" damping="0.1859" frictionloss="0.4811"/>
                <inertial pos="0.0019 0.0246 0.0801" mass="2.5809" diaginertia="0.0055 0.0050 0.0030"/>
                <geom fromto="0 0 0 0 0 0.2155" size="0.06"/>
                <body name="link6" pos="0 0 0.2155" quat="0.7071068 0.7071068 0 0">
                  <joint name="joint6" range="-2.0944 2.0944" damping="0.1" frictionloss="0.1961"/>
                  <inertial pos="-0.0017 -0.0020 -0.0025" mass="2.7606" diaginertia="0.0024 0.0022 0.0018"/>
                  <geom fromto="0 0 0 0 0.081 0" size="0.06"/>
                  <body name="link7" pos="0 0.081 0" quat="0 0 0.7071068 0.7071068">
                    <joint name="joint7" range="-3.05433 3.05433" damping="0.1" frictionloss="0.2992"
                           armature="0.01"/>
                    <inertial pos="0.0007 0.0004 0.0265" mass="1.2854" diaginertia="0.00016 0.00015 0.00014"/>
                    <geom type="cylinder" size="0.045 0.02" pos="0 0 0.02" rgba="0.2 0.2 0.2 1"/>
                    <!-- Mallet link: the rod from the flange to the universal joint. -->
                    <body name="mallet_link">
                      <inertial pos="0 0 0.29" mass="0.1" diaginertia="0.0028 0.0028 0.00001"/>
                      <geom fromto="0 0 0.04 0 0 0.585" size="0.012" rgba="0.7 0.7 0.7 1"/>
                      <!-- Universal joint point = the end-effector point (robot-frame z 0.1645).
                           The mallet's 0.283 kg is the challenge's striker_mallet; its
                           position controller's feed-forward model lacks this body, and so
                           does the sim's (sim/scene.py build_feedforward_model). -->
                      <body name="mallet" pos="0 0 0.585">
                        <joint name="mallet_joint_x" axis="1 0 0" range="-1.5707963 1.5707963"
                               damping="0" frictionloss="0"/>
                        <joint name="mallet_joint_y" axis="0 1 0" range="-1.5707963 1.5707963"
                               damping="0" frictionloss="0"/>
                        <inertial pos="0 0 0.0345" mass="0.283" diaginertia="0.00025 0.00025 0.00033"/>
                        <site name="ee" pos="0 0 0" size="0.01"/>
                        <!-- Collision cylinder centred 0.0545 below the ee point (nominally
                             spanning 2 cm below to 4 cm above the table surface, which it does
                             not collide with): the puck (z 0..0.006) meets its SIDE for any ee
                             height in the constraint band 0.1645 +- 0.02. Centred at 0.0345 its
                             cap sat at the table, and a few mm of ee lift made mallet-puck
                             contacts take near-vertical normals (shots off by up to 20 deg). -->
                        <geom name="mallet" class="mallet" pos="0 0 0.0545"/>
                      </body>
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
    <motor name="joint1" joint="joint1" ctrlrange="-320 320" class="iiwa"/>
    <motor name="joint2" joint="joint2" ctrlrange="-320 320" class="iiwa"/>
    <motor name="joint3" joint="joint3" ctrlrange="-176 176" class="iiwa"/>
    <motor name="joint4" joint="joint4" ctrlrange="-176 176" class="iiwa"/>
    <motor name="joint5" joint="joint5" ctrlrange="-110 110" class="iiwa"/>
    <motor name="joint6" joint="joint6" ctrlrange="-40 40" class="iiwa"/>
    <motor name="joint7" joint="joint7" ctrlrange="-40 40" class="iiwa"/>
  </actuator>
</mujoco>
