<?xml version="1.0"?>
<!-- The paper's corridor table (SPEC §5): collision box 1.2 x 0.8 x 0.75 m standing on its base
     link origin, so placing the link at (x, y, 0) puts the box centre at (x, y, 0.375). -->
<robot name="table">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.375"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.375"/>
      <geometry><box size="1.2 0.8 0.75"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.375" rpy="0 0 0"/>
      <geometry><box size="1.2 0.8 0.75"/></geometry>
    </collision>
  </link>
</robot>
