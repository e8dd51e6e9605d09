<!-- LDS: three beads on three vertical rails; a marker at position 1 on each rail.
     The dynamics run in numpy (easyq_tui/scenes/lds.py); bead k's slide joint holds
     0.15 * p_k, so the marker sits 0.15 above each rail's origin. -->
<mujoco model="easyq lds">
  <compiler angle="radian"/>
  <include file="common/materials.xml"/>

  <default>
    <default class="rail">
      <geom type="cylinder" size="0.02 4.5" material="metal" contype="0" conaffinity="0"/>
    </default>
    <default class="bead">
      <geom type="sphere" size="0.12" contype="0" conaffinity="0"/>
      <joint type="slide" axis="0 0 1" limited="false" damping="0"/>
    </default>
    <default class="marker">
      <geom type="box" size="0.12 0.12 0.012" material="red" contype="0" conaffinity="0"/>
    </default>
    <default class="origin">
      <geom type="box" size="0.08 0.08 0.008" material="dark" contype="0" conaffinity="0"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="0 -6 12" dir="0 0.4 -1" directional="true"/>

    <!-- Rails at x = -0.6, 0, 0.6; origin of each at z = 4.6. -->
    <body name="rail1" pos="-0.6 0 4.6">
      <geom name="rail1" class="rail"/>
      <geom name="origin1" class="origin"/>
      <geom name="marker1" class="marker" pos="0 0 0.15"/>
      <body name="bead1">
        <joint name="bead1" class="bead"/>
        <geom name="bead1" class="bead" material="blue"/>
      </body>
    </body>
    <body name="rail2" pos="0 0 4.6">
      <geom name="rail2" class="rail"/>
      <geom name="origin2" class="origin"/>
      <geom name="marker2" class="marker" pos="0 0 0.15"/>
      <body name="bead2">
        <joint name="bead2" class="bead"/>
        <geom name="bead2" class="bead" material="green"/>
      </body>
    </body>
    <body name="rail3" pos="0.6 0 4.6">
      <geom name="rail3" class="rail"/>
      <geom name="origin3" class="origin"/>
      <geom name="marker3" class="marker" pos="0 0 0.15"/>
      <body name="bead3">
        <joint name="bead3" class="bead"/>
        <geom name="bead3" class="bead" material="orange"/>
      </body>
    </body>
  </worldbody>
</mujoco>
