<!-- Tosser: a hand on a vertical post tosses a capsule toward two baskets on the floor
     (paper Sec. 7.2; shared/spec/scenes.md "Tosser"). Planar: the object moves in y-z and
     turns about x. Collision groups: world geoms 1, hand 2, object 3, so the hand never
     touches the post and the object touches everything. -->
<mujoco model="easyq tosser">
  <compiler angle="radian"/>
  <option timestep="0.002"/>
  <include file="common/materials.xml"/>

  <default>
    <joint damping="1"/>
    <geom condim="3" contype="1" conaffinity="1"/>
    <motor ctrlrange="-1 1" ctrllimited="true" gear="35"/>
    <default class="hand">
      <geom type="capsule" size="0.02" material="metal" contype="2" conaffinity="2"/>
    </default>
    <default class="wall">
      <geom type="capsule" size="0.02 0.1"/>
    </default>
    <default class="bottom">
      <geom type="capsule" size="0.02 0.08" zaxis="0 1 0"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" pos="0 -1 0" size="1.5 3 0.1" material="floor"/>

    <!-- The tosser: a fixed post and a two-joint hand anchored at (0, 0, 0.7). -->
    <body name="post">
      <geom name="post" type="capsule" size="0.02" fromto="0 0 0 0 0 1" material="dark"/>
    </body>
    <body name="hand">
      <joint name="hand_slide" type="slide" pos="0 0 0.7" axis="0 0 1" range="-0.6 0.25" damping="10"/>
      <joint name="hand_hinge" type="hinge" pos="0 0 0.7" axis="1 0 0" range="-1.57 0.8"/>
      <geom name="palm" class="hand" fromto="0 0 0.7 0 -0.1 0.6"/>
      <geom name="finger" class="hand" fromto="0 -0.1 0.6 0 -0.15 0.6"/>
    </body>

    <!-- The object, a capsule along its local z; its joints are unlimited. -->
    <body name="object" pos="0 -0.08 1">
      <joint name="object_z" type="slide" axis="0 0 1" damping="0.01" limited="false"/>
      <joint name="object_y" type="slide" axis="0 1 0" damping="0.01" limited="false"/>
      <joint name="object_hinge" type="hinge" axis="1 0 0" damping="0.01" limited="false"/>
      <geom name="object" type="capsule" size="0.05 0.075" material="blue"
            contype="3" conaffinity="3"/>
    </body>

    <!-- Baskets: two walls leaning outward and a bottom. -->
    <body name="basket_red" pos="0 -1.0 0">
      <geom name="red_wall_near" class="wall" pos="0 0.1 0.12" euler="-0.2 0 0" material="red"/>
      <geom name="red_wall_far" class="wall" pos="0 -0.1 0.12" euler="0.2 0 0" material="red"/>
      <geom name="red_bottom" class="bottom" pos="0 0 0.02" material="red"/>
    </body>
    <body name="basket_green" pos="0 -1.5 0">
      <geom name="green_wall_near" class="wall" pos="0 0.1 0.12" euler="-0.2 0 0" material="green"/>
      <geom name="green_wall_far" class="wall" pos="0 -0.1 0.12" euler="0.2 0 0" material="green"/>
      <geom name="green_bottom" class="bottom" pos="0 0 0.02" material="green"/>
    </body>
  </worldbody>

  <actuator>
    <motor name="hand_slide" joint="hand_slide"/>
    <motor name="hand_hinge" joint="hand_hinge"/>
  </actuator>
</mujoco>
