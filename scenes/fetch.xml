<!-- Fetch: the Fetch mobile manipulator of gymnasium-robotics (robot.xml, shared.xml and the
     STL meshes are read from the installed package and passed in as assets; nothing is
     copied here), reaching over a table past an obstacle toward a goal (spec "Fetch").
     easyq_tui/scenes/fetch.py edits the compiled spec: base slides and finger joints are
     removed (base frozen at slides (0.4049, 0.48, 0), gripper closed), unnamed elements are
     named, and the mocap weld gets an identity relative pose. -->
<mujoco model="easyq fetch">
  <compiler angle="radian" coordinate="local"/>
  <option timestep="0.0005">
    <flag warmstart="enable"/>
  </option>
  <include file="common/materials.xml"/>
  <include file="shared.xml"/>

  <default>
    <!-- Scenery is touched by the robot's geoms (contype 2) and by nothing else. -->
    <default class="scenery">
      <geom contype="0" conaffinity="2" condim="3"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="1 0.75 4" dir="0 0 -1" directional="true" castshadow="false"/>
    <geom name="floor" type="plane" pos="1 0.75 0" size="1.6 1.1 0.1" material="floor" contype="0" conaffinity="0"/>

    <include file="robot.xml"/>

    <!-- Static scenery of the task: the table (top at z = 0.4), the obstacle, the goal. -->
    <body name="table" pos="1.5 0.75 0.1">
      <geom name="table" class="scenery" type="box" size="0.3 0.706 0.3" material="wood"/>
    </body>
    <body name="obstacle" pos="1.55 0.9 0.53">
      <geom name="obstacle" class="scenery" type="box" size="0.2 0.2 0.44" material="blue" rgba="0.2 0.4 0.85 0.6"/>
    </body>
    <body name="goal" pos="1.4 0.5 0.4">
      <geom name="goal" class="scenery" type="box" size="0.065 0.05 0.01" material="red"/>
    </body>
  </worldbody>
</mujoco>
