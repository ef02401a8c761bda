<mujoco model="push">
  <include file="common/scene_assets.xml"/>
  <worldbody>
    <include file="common/scene_world.xml"/>
    <body name="puck" pos="0 0.55 0.02">
      <freejoint name="puck_free"/>
      <geom name="puck" type="box" size="0.02 0.02 0.02" mass="0.1" material="red"
            friction="0.6 0.005 0.0001"/>
      <site name="puck" size="0.005"/>
    </body>
    <body name="goal" mocap="true" pos="0 0.75 0.02">
      <site name="goal" type="cylinder" size="0.03 0.001" material="goal_mat"/>
    </body>
  </worldbody>
</mujoco>
