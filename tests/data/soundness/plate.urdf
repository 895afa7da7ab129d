<?xml version="1.0"?>
<!-- A vertical plate 0.5 mm thick in the plane y = 0, from x = 0.7 to x = 1.8 m,
     z from 0 to 0.4 m. -->
<robot name="plate">
  <link name="plate">
    <collision>
      <origin xyz="1.25 0 0.2"/>
      <geometry><box size="1.1 0.0005 0.4"/></geometry>
    </collision>
  </link>
</robot>
