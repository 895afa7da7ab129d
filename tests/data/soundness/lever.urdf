<?xml version="1.0"?>
<!-- Long levers: a yaw joint carrying a pitch joint 2 m away, the tip 0.5 m further. -->
<robot name="lever">
  <link name="base"/>
  <joint name="yaw" type="revolute">
    <parent link="base"/><child link="boom"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-3.2" upper="3.2" effort="10" velocity="2"/>
  </joint>
  <link name="boom"/>
  <joint name="pitch" type="revolute">
    <parent link="boom"/><child link="jib"/>
    <origin xyz="2.0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.3" upper="0.3" effort="10" velocity="2"/>
  </joint>
  <link name="jib">
    <collision><origin xyz="0.5 0 0"/><geometry><box size="0.04 0.04 0.04"/></geometry></collision>
  </link>
</robot>
