<!-- Pick a block in front of a low wall and place it on a goal behind the wall. -->
<mujoco model="pick_place_wall">
  <include file="common/scene_assets.xml"/>
  <worldbody>
    <include file="common/scene_world.xml"/>
    <body name="block" pos="0 0.47 0.02">
      <freejoint name="block_free"/>
      <geom name="block" type="box" size="0.018 0.018 0.02" mass="0.05" material="blue"
            friction="1.5 0.01 0.001" condim="4"/>
      <site name="block" size="0.005"/>
    </body>
    <body name="wall" mocap="true" pos="0 0.62 0">
      <geom class="fixture" type="box" pos="0 0 0.226" size="0.09 0.015 0.223" rgba="0.5 0.5 0.55 1"/>
      <site name="wall" pos="0 0 0.1" size="0.006"/>
    </body>
    <body name="goal" mocap="true" pos="0 0.76 0.06">
      <site name="goal" type="sphere" size="0.02" material="goal_mat"/>
    </body>
  </worldbody>
</mujoco>
