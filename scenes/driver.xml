<!-- Driver: a three-lane road along +y (lanes 0.17 wide, centres x = -0.17, 0, 0.17) and
     two cars. The dynamics run in numpy (easyq_tui/scenes/driver.py); each car's joints
     (slide x, slide y, hinge z = heading) are set from its state for the viewer. -->
<mujoco model="easyq driver">
  <compiler angle="radian"/>
  <include file="common/materials.xml"/>

  <default>
    <geom contype="0" conaffinity="0"/>
    <default class="marking">
      <geom type="box" material="paint"/>
    </default>
    <default class="car">
      <geom type="box" size="0.05 0.025 0.015" pos="0 0 0.02"/>
    </default>
    <default class="cabin">
      <geom type="box" size="0.022 0.02 0.012" pos="-0.005 0 0.045" material="dark"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="0 -1 4" dir="0 0.3 -1" directional="true"/>

    <!-- Road and lane markings (dashed would need many geoms; solid lines read the same). -->
    <body name="road">
      <geom name="road" type="box" size="0.3 3.75 0.002" pos="0 2.25 -0.002" material="road"/>
      <geom name="edge_left" class="marking" size="0.004 3.75 0.001" pos="-0.255 2.25 0.001"/>
      <geom name="lane_line_left" class="marking" size="0.002 3.75 0.001" pos="-0.085 2.25 0.001"/>
      <geom name="lane_line_right" class="marking" size="0.002 3.75 0.001" pos="0.085 2.25 0.001"/>
      <geom name="edge_right" class="marking" size="0.004 3.75 0.001" pos="0.255 2.25 0.001"/>
    </body>

    <!-- Cars: local +x is the heading, so hinge angle = theta. -->
    <body name="ego">
      <joint name="ego_x" type="slide" axis="1 0 0"/>
      <joint name="ego_y" type="slide" axis="0 1 0"/>
      <joint name="ego_heading" type="hinge" axis="0 0 1"/>
      <geom name="ego_body" class="car" material="red"/>
      <geom name="ego_cabin" class="cabin"/>
    </body>
    <body name="other">
      <joint name="other_x" type="slide" axis="1 0 0"/>
      <joint name="other_y" type="slide" axis="0 1 0"/>
      <joint name="other_heading" type="hinge" axis="0 0 1"/>
      <geom name="other_body" class="car" material="yellow"/>
      <geom name="other_cabin" class="cabin"/>
    </body>
  </worldbody>
</mujoco>
