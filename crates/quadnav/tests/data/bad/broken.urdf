<robot name="t"><link name="top"><collision><geometry><box size="1 1"/></geometry></collision></link>
