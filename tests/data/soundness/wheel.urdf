<?xml version="1.0"?>
<!-- A continuous joint (configuration cos, sin) carrying a small box 0.3 m from its axis. -->
<robot name="wheel">
  <link name="base"/>
  <joint name="spin" type="continuous">
    <parent link="base"/><child link="rim"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
  </joint>
  <link name="rim">
    <collision><origin xyz="0.3 0 0"/><geometry><box size="0.04 0.04 0.04"/></geometry></collision>
  </link>
</robot>
