<?xml version="1.0"?>
<!-- The open box of the HPP course's grasp-ball-in-box exercise: the four thin walls of
     box.urdf (HPP practicals, BSD 2-Clause, Copyright CNRS) placed where the course script
     moves them, an 8 cm open cube around the point (0.3, 0, 0). -->
<robot name="open_box">
  <link name="base_link">
    <visual><origin xyz="0.34 0 0.04"/><geometry><box size="0.002 0.082 0.08"/></geometry>
      <material name="red"><color rgba="1 0 0 0.8"/></material></visual>
    <visual><origin xyz="0.26 0 0.04"/><geometry><box size="0.002 0.082 0.08"/></geometry>
      <material name="red"/></visual>
    <visual><origin xyz="0.3 0.04 0.04"/><geometry><box size="0.08 0.002 0.08"/></geometry>
      <material name="red"/></visual>
    <visual><origin xyz="0.3 -0.04 0.04"/><geometry><box size="0.08 0.002 0.08"/></geometry>
      <material name="red"/></visual>
    <collision><origin xyz="0.34 0 0.04"/><geometry><box size="0.002 0.082 0.08"/></geometry></collision>
    <collision><origin xyz="0.26 0 0.04"/><geometry><box size="0.002 0.082 0.08"/></geometry></collision>
    <collision><origin xyz="0.3 0.04 0.04"/><geometry><box size="0.08 0.002 0.08"/></geometry></collision>
    <collision><origin xyz="0.3 -0.04 0.04"/><geometry><box size="0.08 0.002 0.08"/></geometry></collision>
  </link>
</robot>
