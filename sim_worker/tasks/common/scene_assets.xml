<!-- Shared by every task: physics options, defaults, materials. Included at the top level of a
     task's MJCF. Timestep 0.0025 s; the environment steps 5 times per action (12.5 ms). -->
<mujoco>
  <compiler angle="radian" coordinate="local" inertiafromgeom="true"/>
  <option timestep="0.0025" solver="Newton" cone="elliptic" iterations="50" tolerance="1e-10"
          gravity="0 0 -9.81"/>
  <!-- Measured peaks over every strategy and random actions: 16 contacts, 68 constraint rows,
       1.3e3 stack mjtNums. MuJoCo 2.2 sizes the default stack from njmax (11 M mjtNums = 91 MB
       per mjData here), so it is set explicitly. Overflows are MuJoCo warnings (tests fail). -->
  <size njmax="500" nconmax="100" nstack="200000"/>
  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="1024"/>
  </visual>
  <default>
    <geom friction="1 0.005 0.0001" solref="0.01 1" condim="3"/>
    <joint limited="false" damping="0"/>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1"/>
    </default>
    <!-- Fixtures (cabinet, door, window, button panel, walls): touched by the hand and by free
         objects, never by one another. -->
    <default class="fixture">
      <geom contype="1" conaffinity="0" material="wood"/>
    </default>
    <default class="finger">
      <geom friction="2 0.01 0.001" condim="4" rgba="0.25 0.25 0.3 1"/>
    </default>
  </default>
  <asset>
    <texture name="floor_tex" type="2d" builtin="checker" rgb1="0.3 0.32 0.35" rgb2="0.25 0.27 0.3"
             width="256" height="256"/>
    <material name="floor_mat" texture="floor_tex" texrepeat="4 4"/>
    <material name="table_mat" rgba="0.62 0.5 0.38 1"/>
    <material name="wood" rgba="0.55 0.38 0.22 1"/>
    <material name="metal" rgba="0.7 0.72 0.75 1"/>
    <material name="red" rgba="0.85 0.2 0.15 1"/>
    <material name="blue" rgba="0.2 0.35 0.85 1"/>
    <material name="green" rgba="0.2 0.75 0.3 1"/>
    <material name="goal_mat" rgba="0.1 0.9 0.2 0.45"/>
  </asset>
  <equality>
    <weld name="hand_weld" body1="mocap" body2="hand" solref="0.01 1"/>
  </equality>
  <actuator>
    <position name="finger_l" joint="finger_l" kp="300" ctrllimited="true" ctrlrange="0 0.04"/>
    <position name="finger_r" joint="finger_r" kp="300" ctrllimited="true" ctrlrange="0 0.04"/>
  </actuator>
</mujoco>
