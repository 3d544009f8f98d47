<mujoco model="room">
  <!-- 8 x 8 m room with 2.5 m walls (PROTOCOL.md); floor friction 0.8. -->
  <asset>
    <texture builtin="gradient" height="256" rgb1=".9 .9 1." rgb2=".2 .3 .4" type="skybox" width="256"/>
    <texture builtin="checker" name="floor_tex" rgb1=".72 .70 .66" rgb2=".64 .62 .58" width="512" height="512" type="2d"/>
    <material name="floor_mat" texture="floor_tex" texrepeat="8 8" reflectance="0.0"/>
    <material name="wall_mat" rgba=".86 .85 .82 1"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" pos="0 0 0" size="4 4 0.125" material="floor_mat" friction="0.8 0.005 0.0001" condim="3" group="1"/>
    <geom name="wall_north" type="box" pos="0 4.05 1.25" size="4.1 0.05 1.25" material="wall_mat" group="1"/>
    <geom name="wall_south" type="box" pos="0 -4.05 1.25" size="4.1 0.05 1.25" material="wall_mat" group="1"/>
    <geom name="wall_east" type="box" pos="4.05 0 1.25" size="0.05 4.1 1.25" material="wall_mat" group="1"/>
    <geom name="wall_west" type="box" pos="-4.05 0 1.25" size="0.05 4.1 1.25" material="wall_mat" group="1"/>
    <light pos="0 0 4" dir="0 0 -1" directional="true" diffuse=".7 .7 .7" castshadow="false"/>
    <camera name="overview" mode="fixed" pos="0 -3.9 3.4" xyaxes="1 0 0 0 0.66 0.75"/>
    <camera name="birdview" mode="fixed" pos="0 0 7.5" xyaxes="1 0 0 0 1 0"/>
  </worldbody>
</mujoco>
