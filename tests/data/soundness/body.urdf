<?xml version="1.0"?>
<!-- One rigid body (loaded with a free-flyer root joint). -->
<robot name="body">
  <link name="body">
    <collision><geometry><box size="0.03 0.03 0.1"/></geometry></collision>
  </link>
</robot>
