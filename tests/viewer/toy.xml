<mujoco model="viewer toy: every geom type">
  <compiler angle="radian"/>
  <asset>
    <mesh name="tetra" vertex="0 0 0  0.1 0 0  0 0.1 0  0 0 0.1"/>
    <material name="green" rgba="0.1 0.8 0.2 1"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1" rgba="0.8 0.8 0.8 1"/>
    <geom name="post" type="cylinder" pos="0 0.4 0.2" size="0.03 0.2" rgba="0.4 0.4 0.4 1"/>
    <geom name="ghost" type="box" pos="0 0 0.1" size="0.1 0.1 0.1" group="3"/>
    <body name="base" pos="0 0 0.1">
      <geom name="base_box" type="box" size="0.08 0.08 0.05" rgba="0.9 0.1 0.1 1"/>
      <body name="link1" pos="0 0 0.05">
        <joint name="shoulder" type="hinge" axis="0 1 0"/>
        <geom name="upper" type="capsule" fromto="0 0 0 0 0 0.3" size="0.03" rgba="0.3 0.3 0.3 1"/>
        <body name="link2" pos="0 0 0.3">
          <joint name="elbow" type="hinge" axis="0 1 0"/>
          <geom name="lower" type="ellipsoid" pos="0 0 0.1" size="0.03 0.04 0.1" rgba="0.8 0.1 0.8 1"/>
          <body name="hand" pos="0 0 0.2">
            <geom name="hand_mesh" type="mesh" mesh="tetra" material="green"/>
            <geom name="fingertip" type="sphere" pos="0 0 0.05" size="0.025" rgba="0.1 0.8 0.9 1"/>
          </body>
        </body>
      </body>
    </body>
    <body name="ball" pos="0.4 0 0.3">
      <freejoint name="ball_free"/>
      <geom name="ball_geom" type="sphere" size="0.05" rgba="1 0.8 0 1"/>
    </body>
  </worldbody>
</mujoco>
