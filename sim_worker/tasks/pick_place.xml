<mujoco model="pick_place">
  <include file="common/scene_assets.xml"/>
  <worldbody>
    <include file="common/scene_world.xml"/>
    <body name="block" pos="0 0.55 0.02">
      <freejoint name="block_free"/>
      <geom name="block" type="box" size="0.018 0.018 0.02" mass="0.05" material="blue"
            friction="1.5 0.01 0.001" condim="4"/>
      <site name="block" size="0.005"/>
    </body>
    <body name="goal" mocap="true" pos="0 0.75 0.15">
      <site name="goal" type="sphere" size="0.02" material="goal_mat"/>
    </body>
  </worldbody>
</mujoco>
