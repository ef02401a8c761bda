<!-- A peg lying on the table and a block with a horizontal square hole (opening 4 cm, facing the
     robot) hanging from a mocap base. Site "hole" is 3 cm inside the entrance. -->
<mujoco model="peg_insert_side">
  <include file="common/scene_assets.xml"/>
  <worldbody>
    <include file="common/scene_world.xml"/>
    <body name="peg" pos="-0.05 0.5 0.011">
      <freejoint name="peg_free"/>
      <geom name="peg" type="box" size="0.011 0.05 0.011" mass="0.05" material="green"
            friction="1.5 0.01 0.001" condim="4"/>
      <site name="peg" size="0.005"/>
      <site name="peg_tip" pos="0 0.05 0" size="0.005"/>
    </body>
    <body name="hole_box" mocap="true" pos="0.1 0.8 0">
      <geom class="fixture" type="box" pos="0 0.04 0.14" size="0.07 0.04 0.02"/>
      <geom class="fixture" type="box" pos="0 0.04 0.041" size="0.07 0.04 0.039"/>
      <geom class="fixture" type="box" pos="-0.045 0.04 0.1" size="0.025 0.04 0.02"/>
      <geom class="fixture" type="box" pos="0.045 0.04 0.1" size="0.025 0.04 0.02"/>
      <site name="hole" pos="0 0.03 0.1" size="0.006" rgba="0 1 0 1"/>
    </body>
  </worldbody>
</mujoco>
