<?xml version="1.0"?>
<!-- A free-flyer (URDF floating joint) that is not the root: a revolute joint carries it,
     0.6 m from the axis. Its translation needs finite bounds. -->
<robot name="nested_floating">
  <link name="base"/>
  <joint name="turn" type="revolute">
    <parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-3.2" upper="3.2" effort="10" velocity="2"/>
  </joint>
  <link name="arm"/>
  <joint name="float" type="floating">
    <parent link="arm"/><child link="body"/>
    <origin xyz="0.6 0 0"/>
  </joint>
  <link name="body">
    <collision><geometry><box size="0.03 0.03 0.1"/></geometry></collision>
  </link>
</robot>
