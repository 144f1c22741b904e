<?xml version="1.0"?>
<robot name="t">
  <link name="top"><collision><geometry><box size="1 1 0.1"/></geometry></collision></link>
  <joint name="to_leg" type="fixed"><parent link="top"/><child link="leg"/><origin xyz="0 0 -0.5"/></joint>
</robot>
