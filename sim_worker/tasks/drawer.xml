<!-- Drawer in a cabinet. The cabinet hangs from a mocap base (its position is reset per episode);
     the drawer slides out towards the robot (-y) on joint "drawer_slide" (0 closed .. 0.2). Its
     handle is a vertical post on a standoff rod at the top, leaving a gap to hook into. -->
<mujoco model="drawer">
  <include file="common/scene_assets.xml"/>
  <worldbody>
    <include file="common/scene_world.xml"/>
    <body name="cabinet" mocap="true" pos="0 0.8 0">
      <geom class="fixture" type="box" pos="0 0.1 0.145" size="0.12 0.11 0.01"/>
      <geom class="fixture" type="box" pos="0 0.1 0.006" size="0.12 0.11 0.005"/>
      <geom class="fixture" type="box" pos="-0.11 0.1 0.075" size="0.01 0.11 0.06"/>
      <geom class="fixture" type="box" pos="0.11 0.1 0.075" size="0.01 0.11 0.06"/>
      <geom class="fixture" type="box" pos="0 0.2 0.075" size="0.12 0.01 0.06"/>
      <body name="drawer" pos="0 0 0">
        <joint name="drawer_slide" type="slide" axis="0 -1 0" limited="true" range="0 0.2"
               damping="2"/>
        <geom class="fixture" type="box" pos="0 -0.01 0.075" size="0.095 0.01 0.055" material="metal"/>
        <geom class="fixture" type="box" pos="0 0.09 0.022" size="0.09 0.09 0.004" material="metal"/>
        <geom class="fixture" type="box" pos="-0.088 0.09 0.06" size="0.004 0.09 0.035" material="metal"/>
        <geom class="fixture" type="box" pos="0.088 0.09 0.06" size="0.004 0.09 0.035" material="metal"/>
        <geom class="fixture" type="box" pos="0 -0.045 0.12" size="0.008 0.025 0.008" material="red"/>
        <geom class="fixture" type="box" pos="0 -0.08 0.085" size="0.01 0.01 0.043" material="red"/>
        <site name="handle" pos="0 -0.08 0.075" size="0.006"/>
      </body>
    </body>
  </worldbody>
</mujoco>
