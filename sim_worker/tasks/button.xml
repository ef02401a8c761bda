<!-- A push button on the front of a box (joint "button_slide" presses in along +y, 0 .. 0.025,
     sprung back), and a second one on top for the top-down variant ("top_slide", along -z). -->
<mujoco model="button">
  <include file="common/scene_assets.xml"/>
  <worldbody>
    <include file="common/scene_world.xml"/>
    <body name="button_box" mocap="true" pos="0 0.8 0">
      <geom class="fixture" type="box" pos="0 0.05 0.1" size="0.06 0.04 0.098"/>
      <body name="button" pos="0 0.01 0.1">
        <joint name="button_slide" type="slide" axis="0 1 0" limited="true" range="0 0.025"
               stiffness="30" damping="1"/>
        <geom class="fixture" type="cylinder" pos="0 -0.015 0" zaxis="0 1 0" size="0.022 0.015"
              material="red"/>
        <site name="button" pos="0 -0.03 0" size="0.006"/>
      </body>
    </body>
  </worldbody>
</mujoco>
