<?xml version="1.0"?>
<!-- Three radial vertical plates, 0.5 mm thick, 120 degrees apart. -->
<robot name="spokes">
  <link name="spoke0">
    <collision>
      <origin xyz="1.450000000 0.000000000 0.2" rpy="0 0 0.0"/>
      <geometry><box size="2.600 0.0005 0.8"/></geometry>
    </collision>
  </link>
  <link name="spoke1">
    <collision>
      <origin xyz="-0.724999997 1.255736837 0.2" rpy="0 0 2.0943951"/>
      <geometry><box size="2.600 0.0005 0.8"/></geometry>
    </collision>
  </link>
  <link name="spoke2">
    <collision>
      <origin xyz="-0.724999997 -1.255736837 0.2" rpy="0 0 -2.0943951"/>
      <geometry><box size="2.600 0.0005 0.8"/></geometry>
    </collision>
  </link>
  <joint name="fix1" type="fixed"><parent link="spoke0"/><child link="spoke1"/></joint>
  <joint name="fix2" type="fixed"><parent link="spoke0"/><child link="spoke2"/></joint>
</robot>
