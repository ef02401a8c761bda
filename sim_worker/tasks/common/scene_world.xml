<!-- Shared by every task: table (top surface at z = 0), lights, cameras, and the mocap-driven
     two-finger gripper. Included inside a task's <worldbody>. The hand body's origin is the
     tool centre point between the fingertips; fingers close along x. -->
<mujoco>
  <light name="key" pos="0.3 -0.2 1.5" dir="-0.2 0.4 -1" diffuse="0.8 0.8 0.8" castshadow="true"/>
  <light name="fill" pos="-0.5 0.3 1.2" dir="0.3 0.1 -1" diffuse="0.35 0.35 0.35" castshadow="false"/>
  <geom name="floor" type="plane" pos="0 0.6 -0.75" size="2 2 0.1" material="floor_mat"/>
  <geom name="table" type="box" pos="0 0.6 -0.025" size="0.6 0.45 0.025" material="table_mat"/>
  <geom name="table_leg" type="box" pos="0 0.6 -0.4" size="0.5 0.35 0.35" class="visual"
        material="table_mat"/>
  <camera name="front" pos="0 -0.3 0.8" xyaxes="1 0 0 0 0.644 0.765" fovy="45"/>
  <camera name="top" pos="0 0.62 1.1" xyaxes="1 0 0 0 1 0" fovy="45"/>
  <camera name="side" pos="0.95 0.6 0.35" xyaxes="0 1 0 -0.3 0 0.95" fovy="50"/>
  <!-- Image policies: the workspace (x in +-0.25, y 0.4..0.9) fills the frame, so 64x64 frames
       show a 2 cm goal as a few pixels rather than one. -->
  <camera name="workspace" pos="0 0.1 0.72" xyaxes="1 0 0 0 0.741 0.671" fovy="45"/>
  <body name="mocap" mocap="true" pos="0 0.4 0.25"/>
  <body name="hand" pos="0 0.4 0.25">
    <freejoint name="hand_free"/>
    <site name="tcp" pos="0 0 0" size="0.006" rgba="1 0.9 0 1"/>
    <geom name="palm" type="box" pos="0 0 0.08" size="0.055 0.018 0.012" mass="0.4"
          rgba="0.35 0.35 0.4 1"/>
    <geom name="wrist" type="cylinder" pos="0 0 0.13" size="0.02 0.04" mass="0.1" class="visual"
          rgba="0.5 0.5 0.55 1"/>
    <body name="finger_l" pos="-0.008 0 0">
      <joint name="finger_l" type="slide" axis="-1 0 0" limited="true" range="0 0.04"
             damping="3" armature="0.01"/>
      <geom name="finger_l" type="box" pos="0 0 0.033" size="0.006 0.012 0.035" mass="0.03"
            class="finger"/>
    </body>
    <body name="finger_r" pos="0.008 0 0">
      <joint name="finger_r" type="slide" axis="1 0 0" limited="true" range="0 0.04"
             damping="3" armature="0.01"/>
      <geom name="finger_r" type="box" pos="0 0 0.033" size="0.006 0.012 0.035" mass="0.03"
            class="finger"/>
    </body>
  </body>
</mujoco>
