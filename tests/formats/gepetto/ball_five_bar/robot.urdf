<?xml version="1.0"?>
<!-- A spatial five-bar in Gepetto's conventions (made up for the tests): a ball (3d) closure between two fixed frames (links) that do not coincide at all joints zero (the distal links drawn straight, the ball frames 4.3 mm apart as in an export), revolutes without limits, and leg 2's elbow replaced by a cardan (joint_type CARDAN, as Gepetto's loader does), its first axis along the plane normal, its second along the rod. -->
<robot name="ball_five_bar_gepetto">
<link name="base"/>
<link name="rod1"/>
<link name="rod1_b"/>
<link name="closedloop3D_1A"/>
<link name="rod2"/>
<link name="rod2_b"/>
<link name="closedloop3D_1B"/>
<link name="effector"/>
<joint name="mot1" type="revolute">
  <origin xyz="-0.15 0 0.02" rpy="1.5707963267948966 0 0"/>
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
<joint name="closedloop3D_1A_frame" type="fixed">
  <origin xyz="0.15 0.2598 0" rpy="0.4 0 0"/>
  <parent link="rod1_b"/>
  <child link="closedloop3D_1A"/>
</joint>
<joint name="effector_frame" type="fixed">
  <origin xyz="0.1 0.35 0.01" rpy="0 0 0"/>
  <parent link="rod1_b"/>
  <child link="effector"/>
</joint>
<joint name="mot2" type="revolute">
  <origin xyz="0.15 0 0.02" rpy="1.5707963267948966 0 0"/>
  <parent link="base"/>
  <child link="rod2"/>
  <axis xyz="0 0 1"/>
  <limit effort="1" velocity="20"/>
</joint>
<joint name="cardan_elbow" type="revolute">
  <origin xyz="0 0.3 0" rpy="0 -1.5707963267948966 0"/>
  <parent link="rod2"/>
  <child link="rod2_b"/>
  <axis xyz="0 0 1"/>
  <limit effort="1" velocity="20"/>
</joint>
<joint name="closedloop3D_1B_frame" type="fixed">
  <origin xyz="0 0.2641 0.15" rpy="0 0 1.5707963267948966"/>
  <parent link="rod2_b"/>
  <child link="closedloop3D_1B"/>
</joint>
</robot>
