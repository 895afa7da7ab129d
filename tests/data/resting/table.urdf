<?xml version="1.0"?>
<robot name="table">
  <link name="top">
    <visual><origin xyz="0.35 0 0.19"/><geometry><box size="0.4 0.6 0.02"/></geometry></visual>
    <collision><origin xyz="0.35 0 0.19"/><geometry><box size="0.4 0.6 0.02"/></geometry></collision>
    <collision><origin xyz="0.35 0 0.09"/><geometry><box size="0.05 0.05 0.18"/></geometry></collision>
  </link>
</robot>
