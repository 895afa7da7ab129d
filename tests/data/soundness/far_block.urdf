<?xml version="1.0"?>
<!-- An obstacle far from everything (so that collision pairs exist). -->
<robot name="far_block">
  <link name="block">
    <collision><origin xyz="20 20 20"/><geometry><box size="0.1 0.1 0.1"/></geometry></collision>
  </link>
</robot>
