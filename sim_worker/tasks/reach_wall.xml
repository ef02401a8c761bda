<!-- A tall wall between the hand and the goal: the hand has to go round it, left or right. -->
<mujoco model="reach_wall">
  <include file="common/scene_assets.xml"/>
  <worldbody>
    <include file="common/scene_world.xml"/>
    <body name="wall" mocap="true" pos="0 0.6 0">
      <geom class="fixture" type="box" pos="0 0 0.226" size="0.1 0.015 0.223" rgba="0.5 0.5 0.55 1"/>
      <site name="wall" pos="0 0 0.1" size="0.006"/>
    </body>
    <body name="goal" mocap="true" pos="0 0.74 0.1">
      <site name="goal" type="sphere" size="0.02" material="goal_mat"/>
    </body>
  </worldbody>
</mujoco>
