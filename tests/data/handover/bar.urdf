<?xml version="1.0"?>
<robot name="bar">
  <link name="base_link">
    <visual>
      <geometry><box size="0.36 0.03 0.03"/></geometry>
      <material name="blue"><color rgba="0.2 0.3 0.9 1"/></material>
    </visual>
    <collision>
      <geometry><box size="0.36 0.03 0.03"/></geometry>
    </collision>
  </link>
</robot>
