<!-- A push button on top of a low box (joint "top_slide" presses down, 0 .. 0.02, sprung with a preload that holds
     it up against gravity). -->
<mujoco model="button_top">
  <include file="common/scene_assets.xml"/>
  <worldbody>
    <include file="common/scene_world.xml"/>
    <body name="button_box" mocap="true" pos="0 0.7 0">
      <geom class="fixture" type="box" pos="0 0 0.041" size="0.06 0.06 0.039"/>
      <body name="top_button" pos="0 0 0.08">
        <joint name="top_slide" type="slide" axis="0 0 -1" limited="true" range="0 0.02"
               stiffness="30" springref="-0.03" damping="1"/>
        <geom class="fixture" type="cylinder" pos="0 0 0.012" size="0.022 0.012" material="red"/>
        <site name="top_button" pos="0 0 0.024" size="0.006"/>
      </body>
    </body>
  </worldbody>
</mujoco>
