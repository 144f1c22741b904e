<?xml version="1.0"?>
<robot name="t"><link name="legs"><collision><geometry><mesh filename="legs.stl"/></geometry></collision></link></robot>
