<!-- Shared materials and visual settings of the easyq scenes (pulled in by <include>). -->
<mujoco>
  <visual>
    <global offwidth="1280" offheight="800"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6" specular="0.1 0.1 0.1"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="256" height="256" rgb1="0.82 0.84 0.86" rgb2="0.74 0.76 0.78"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0"/>
    <material name="metal" rgba="0.6 0.62 0.66 1"/>
    <material name="dark" rgba="0.2 0.21 0.24 1"/>
    <material name="road" rgba="0.3 0.3 0.32 1"/>
    <material name="paint" rgba="0.95 0.95 0.9 1"/>
    <material name="red" rgba="0.85 0.2 0.2 1"/>
    <material name="green" rgba="0.2 0.7 0.3 1"/>
    <material name="blue" rgba="0.2 0.4 0.85 1"/>
    <material name="yellow" rgba="0.95 0.8 0.2 1"/>
    <material name="orange" rgba="0.95 0.5 0.15 1"/>
    <material name="wood" rgba="0.72 0.56 0.38 1"/>
  </asset>
</mujoco>
