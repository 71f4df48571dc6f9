<?xml version="1.0"?>
<!-- A planar five-bar in Gepetto's conventions (made up for the tests): its loop closes two *joint* frames (the revolutes closedloop1_A and closedloop1_B, each with a dummy child body, as example-parallel-robots writes them), welded (6d) though the loop is planar, revolutes without lower/upper limits, drawn with the loop open (the legs straight up at all joints zero), and round-off in its rpy as in an export. -->
<robot name="five_bar_gepetto">
<link name="base"/>
<link name="rod1"/>
<link name="rod1_b"/>
<link name="sphere1"/>
<link name="rod2"/>
<link name="rod2_b"/>
<link name="sphere2"/>
<link name="effector"/>
<joint name="mot1" type="revolute">
  <origin xyz="-0.15 0 0" rpy="1.2e-17 -3.4e-17 0"/>
  <parent link="base"/>
  <child link="rod1"/>
  <axis xyz="0 0 1"/>
  <limit effort="1" velocity="20"/>
</joint>
<joint name="free1" type="revolute">
  <origin xyz="0 0.3 0" rpy="0 0 0"/>
  <parent link="rod1"/>
  <child link="rod1_b"/>
  <axis xyz="0 0 1"/>
  <limit effort="1" velocity="20"/>
</joint>
<joint name="closedloop1_A" type="revolute">
  <origin xyz="0 0.3 0" rpy="0 0 1.5707963267948966"/>
  <parent link="rod1_b"/>
  <child link="sphere1"/>
  <axis xyz="0 0 1"/>
  <limit effort="1" velocity="20"/>
</joint>
<joint name="mot2" type="revolute">
  <origin xyz="0.15 0 0" rpy="0 0 0"/>
  <parent link="base"/>
  <child link="rod2"/>
  <axis xyz="0 0 1"/>
  <limit effort="1" velocity="20"/>
</joint>
<joint name="free2" type="revolute">
  <origin xyz="0 0.3 0" rpy="0 0 0"/>
  <parent link="rod2"/>
  <child link="rod2_b"/>
  <axis xyz="0 0 1"/>
  <limit effort="1" velocity="20"/>
</joint>
<joint name="closedloop1_B" type="revolute">
  <origin xyz="0 0.32 0" rpy="-6.1e-30 1.2e-29 -2.9e-16"/>
  <parent link="rod2_b"/>
  <child link="sphere2"/>
  <axis xyz="0 0 1"/>
  <limit effort="1" velocity="20"/>
</joint>
<joint name="effector_frame" type="fixed">
  <origin xyz="0.01 0.42 0" rpy="0 0 0.3"/>
  <parent link="rod2_b"/>
  <child link="effector"/>
</joint>
</robot>
