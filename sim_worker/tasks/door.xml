<!-- A door on a vertical hinge (joint "door_hinge", 0 closed .. 1.7 rad), hanging from a mocap
     base. Opening swings the free edge away from the robot (+y). A handle post sits on the front
     near the free edge. -->
<mujoco model="door">
  <include file="common/scene_assets.xml"/>
  <worldbody>
    <include file="common/scene_world.xml"/>
    <body name="door_base" mocap="true" pos="-0.1 0.75 0">
      <geom class="fixture" type="cylinder" pos="0 0 0.11" size="0.012 0.108" material="metal"/>
      <geom class="fixture" type="box" pos="-0.04 0.02 0.11" size="0.025 0.01 0.108"/>
      <body name="door" pos="0 0 0">
        <joint name="door_hinge" type="hinge" axis="0 0 1" limited="true" range="0 1.7"
               damping="0.15" armature="0.002"/>
        <geom class="fixture" type="box" pos="0.115 0 0.11" size="0.1 0.01 0.09"/>
        <geom class="fixture" type="box" pos="0.17 -0.03 0.15" size="0.006 0.02 0.006" material="metal"/>
        <geom class="fixture" type="box" pos="0.17 -0.055 0.11" size="0.01 0.008 0.045" material="metal"/>
        <site name="door_handle" pos="0.17 -0.055 0.11" size="0.006"/>
      </body>
    </body>
  </worldbody>
</mujoco>
