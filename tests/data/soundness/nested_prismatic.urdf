<?xml version="1.0"?>
<!-- A revolute joint carrying a prismatic joint whose URDF travel is [0, 0.1] m; problems
     widen it (bounds [0, 1.5]), so the tip can swing on a lever of up to 1.6 m. -->
<robot name="nested_prismatic">
  <link name="base"/>
  <joint name="turn" type="revolute">
    <parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-3.2" upper="3.2" effort="10" velocity="2"/>
  </joint>
  <link name="arm"/>
  <joint name="slide" type="prismatic">
    <parent link="arm"/><child link="tip"/>
    <origin xyz="0.1 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.1" effort="10" velocity="1"/>
  </joint>
  <link name="tip">
    <collision><geometry><box size="0.04 0.04 0.04"/></geometry></collision>
  </link>
</robot>
