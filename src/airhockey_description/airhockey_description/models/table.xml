<!--
  Air hockey table, rims, goals and puck: the project's own description, written from the numbers in
  docs/table_and_robot.md (world frame: origin at the table centre, z up, surface at z = 0).
  The two arms (iiwa14.xml) are attached by airhockey_sim_bridge/sim/scene.py.
  Collision bits: rims contype 1; puck contype 2 / conaffinity 5 (rims and mallets); mallets get
  contype 4 / conaffinity 0 in scene.py (they touch only the puck). The table surface and all visual shapes never collide:
  the puck floats on its slide joints.
-->
<mujoco model="airhockey_table">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" cone="elliptic" impratio="1"/>

  <visual>
    <global offwidth="1280" offheight="720"/>
    <quality shadowsize="2048"/>
  </visual>

  <default>
    <geom condim="4" solref="0.02 0.3" contype="0" conaffinity="0"/>
    <default class="rim">
      <geom type="box" condim="6" friction="10000 0 0" solref="0.0075 0.1"
            solimp="0.99 0.999 0.001 0.5 2" priority="1" contype="1" conaffinity="0"
            rgba="0.25 0.25 0.3 1"/>
    </default>
    <default class="marking">
      <geom type="box" contype="0" conaffinity="0" group="2" rgba="0.8 0.2 0.2 1"/>
    </default>
  </default>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.4 0.5 0.6" rgb2="0.1 0.1 0.15"
             width="64" height="64"/>
    <!-- End rim (one of four): [C]'s tournament rim mesh, rebuilt from its numbers: a 0.09 x 0.394 x
         0.02 block whose two corners at the goal mouth are rounded (radius 0.005, 7 segments).
         Local frame: x across the rim, y along it (the goal end at -0.197), z up from the surface. -->
    <mesh name="end_rim" vertex="
                -0.0450000 -0.1920000 0.00  -0.0448746 -0.1931126 0.00  -0.0445048 -0.1941694 0.00  -0.0439092 -0.1951174 0.00  -0.0431174 -0.1959092 0.00  -0.0421694 -0.1965048 0.00
                -0.0411126 -0.1968746 0.00  -0.0400000 -0.1970000 0.00  0.0400000 -0.1970000 0.00  0.0411126 -0.1968746 0.00  0.0421694 -0.1965048 0.00  0.0431174 -0.1959092 0.00
                0.0439092 -0.1951174 0.00  0.0445048 -0.1941694 0.00  0.0448746 -0.1931126 0.00  0.0450000 -0.1920000 0.00  0.0450000 0.1970000 0.00  -0.0450000 0.1970000 0.00
                -0.0450000 -0.1920000 0.02  -0.0448746 -0.1931126 0.02  -0.0445048 -0.1941694 0.02  -0.0439092 -0.1951174 0.02  -0.0431174 -0.1959092 0.02  -0.0421694 -0.1965048 0.02
                -0.0411126 -0.1968746 0.02  -0.0400000 -0.1970000 0.02  0.0400000 -0.1970000 0.02  0.0411126 -0.1968746 0.02  0.0421694 -0.1965048 0.02  0.0431174 -0.1959092 0.02
                0.0439092 -0.1951174 0.02  0.0445048 -0.1941694 0.02  0.0448746 -0.1931126 0.02  0.0450000 -0.1920000 0.02  0.0450000 0.1970000 0.02  -0.0450000 0.1970000 0.02"/>
    <material name="surface" rgba="0.92 0.95 1.0 1" specular="0.3"/>
  </asset>

  <worldbody>
    <light name="top" pos="0 0 3" dir="0 0 -1" diffuse="0.8 0.8 0.8"/>
    <camera name="overview" pos="0 -2.2 2.0" xyaxes="1 0 0 0 0.67 0.74"/>
    <camera name="top" pos="0 0 3.2" xyaxes="1 0 0 0 1 0"/>

    <body name="table">
      <geom name="surface" type="box" size="1.064 0.609 0.0505" pos="0 0 -0.0505" friction="0.08"
            material="surface"/>
      <geom name="centre_line" class="marking" size="0.005 0.519 0.0002" pos="0 0 0.0002"/>
      <geom name="goal_left_mark" class="marking" size="0.003 0.125 0.0002" pos="-0.971 0 0.0002"
            rgba="0.2 0.3 0.9 1"/>
      <geom name="goal_right_mark" class="marking" size="0.003 0.125 0.0002" pos="0.971 0 0.0002"
            rgba="0.2 0.3 0.9 1"/>

      <geom name="rim_side_neg" class="rim" size="1.064 0.045 0.015" pos="0 -0.564 0.015"/>
      <geom name="rim_side_pos" class="rim" size="1.064 0.045 0.015" pos="0 0.564 0.015"/>
      <geom name="rim_left_neg" class="rim" type="mesh" mesh="end_rim" pos="-1.019 -0.322 0" quat="0 0 0 1"/>
      <geom name="rim_left_pos" class="rim" type="mesh" mesh="end_rim" pos="-1.019 0.322 0"/>
      <geom name="rim_right_neg" class="rim" type="mesh" mesh="end_rim" pos="1.019 -0.322 0" quat="0 0 0 1"/>
      <geom name="rim_right_pos" class="rim" type="mesh" mesh="end_rim" pos="1.019 0.322 0"/>
    </body>

    <body name="puck" pos="0 0 0.003">
      <joint name="puck_x" type="slide" axis="1 0 0" damping="0.005"/>
      <joint name="puck_y" type="slide" axis="0 1 0" damping="0.005"/>
      <joint name="puck_yaw" type="hinge" axis="0 0 1" damping="2e-6"/>
      <inertial pos="0 0 0" mass="0.01" diaginertia="2.5e-6 2.5e-6 5e-6"/>
      <geom name="puck" type="cylinder" size="0.03165 0.01" pos="0 0 0.007" contype="2"
            conaffinity="5" rgba="0.1 0.1 0.1 0"/>
      <geom name="puck_disc" type="cylinder" size="0.03165 0.003" contype="0" conaffinity="0"
            group="2" rgba="0.1 0.1 0.1 1"/>
      <geom name="puck_mark" type="box" size="0.025 0.004 0.0005" pos="0 0 0.0031" group="2"
            rgba="0.9 0.9 0.9 1"/>
    </body>
  </worldbody>
</mujoco>
