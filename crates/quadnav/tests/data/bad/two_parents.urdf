<?xml version="1.0"?>
<robot name="t">
  <link name="top"><collision><geometry><box size="1 1 0.1"/></geometry></collision></link>
  <link name="shelf"><collision><geometry><box size="1 1 0.1"/></geometry></collision></link>
  <link name="leg"><collision><geometry><box size="0.1 0.1 1"/></geometry></collision></link>
  <joint name="top_leg" type="fixed"><parent link="top"/><child link="leg"/><origin xyz="0 0 -0.5"/></joint>
  <joint name="shelf_leg" type="fixed"><parent link="shelf"/><child link="leg"/><origin xyz="0 0 0.5"/></joint>
</robot>
