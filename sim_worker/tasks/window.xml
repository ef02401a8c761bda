<!-- A sliding window: the sash slides along x on joint "window_slide" (0 closed .. 0.2) in front
     of a fixed frame hanging from a mocap base. Handle post on the sash front, left part. -->
<mujoco model="window">
  <include file="common/scene_assets.xml"/>
  <worldbody>
    <include file="common/scene_world.xml"/>
    <body name="window_frame" mocap="true" pos="0 0.8 0">
      <geom class="fixture" type="box" pos="0.1 0.02 0.055" size="0.23 0.012 0.01"/>
      <geom class="fixture" type="box" pos="0.1 0.02 0.245" size="0.23 0.012 0.01"/>
      <geom class="fixture" type="box" pos="-0.12 0.02 0.15" size="0.01 0.012 0.085"/>
      <geom class="fixture" type="box" pos="0.32 0.02 0.15" size="0.01 0.012 0.085"/>
      <body name="sash" pos="0 0 0">
        <joint name="window_slide" type="slide" axis="1 0 0" limited="true" range="0 0.2"
               damping="2"/>
        <geom class="fixture" type="box" pos="0 0 0.15" size="0.1 0.008 0.08"
              rgba="0.6 0.8 0.95 0.7"/>
        <geom class="fixture" type="box" pos="-0.07 -0.022 0.175" size="0.006 0.014 0.006" material="metal"/>
        <geom class="fixture" type="box" pos="-0.07 -0.045 0.15" size="0.01 0.008 0.035" material="red"/>
        <site name="window_handle" pos="-0.07 -0.045 0.15" size="0.006"/>
      </body>
    </body>
  </worldbody>
</mujoco>
