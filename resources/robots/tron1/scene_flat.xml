<!-- TRON1 on a flat floor, for viewing: python -m mujoco.viewer -mjcf=resources/robots/tron1/scene_flat.xml
     The floor follows the env's convention (contype 0, conaffinity 1). -->
<mujoco model="tron1_sf_flat">
  <include file="tron1.xml"/>
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.3 0.4 0.5" width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true" reflectance="0.1"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="0" conaffinity="1"/>
  </worldbody>
</mujoco>
