<mujoco model="reach">
  <include file="common/scene_assets.xml"/>
  <worldbody>
    <include file="common/scene_world.xml"/>
    <body name="goal" mocap="true" pos="0 0.7 0.15">
      <site name="goal" type="sphere" size="0.02" material="goal_mat"/>
    </body>
  </worldbody>
</mujoco>
