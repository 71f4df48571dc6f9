<?xml version="1.0"?>
<!-- five_bar/robot.urdf written as a plain planar pm2e model: the same links, the loop a point closure between the two pin centres, the same motors; K of the motors from the tests. -->
<robot name="five_bar_plain" xmlns:pm2e="https://pm2e-pin.github.io/ns/mechanism/1">
<pm2e:mechanism planar="true" home="home" description="the five-bar of five_bar/ as a plain model"/>
<link name="base"/>
<link name="rod1"/>
<link name="rod1_b"/>
<link name="pin1"/>
<link name="rod2"/>
<link name="rod2_b"/>
<link name="pin2"/>
<link name="effector"/>
<joint name="mot1" type="revolute">
  <origin xyz="-0.15 0 0" rpy="0 0 0"/>
  <parent link="base"/>
  <child link="rod1"/>
  <axis xyz="0 0 1"/>
  <limit lower="-1000000.0" upper="1000000.0" effort="1" velocity="20"/>
</joint>
<joint name="free1" type="revolute">
  <origin xyz="0 0.3 0" rpy="0 0 0"/>
  <parent link="rod1"/>
  <child link="rod1_b"/>
  <axis xyz="0 0 1"/>
  <limit lower="-1000000.0" upper="1000000.0" effort="1" velocity="20"/>
</joint>
<joint name="pin1_fixed" type="fixed">
  <origin xyz="0 0.3 0" rpy="0 0 0"/>
  <parent link="rod1_b"/>
  <child link="pin1"/>
</joint>
<joint name="mot2" type="revolute">
  <origin xyz="0.15 0 0" rpy="0 0 0"/>
  <parent link="base"/>
  <child link="rod2"/>
  <axis xyz="0 0 1"/>
  <limit lower="-1000000.0" upper="1000000.0" effort="1" velocity="20"/>
</joint>
<joint name="free2" type="revolute">
  <origin xyz="0 0.3 0" rpy="0 0 0"/>
  <parent link="rod2"/>
  <child link="rod2_b"/>
  <axis xyz="0 0 1"/>
  <limit lower="-1000000.0" upper="1000000.0" effort="1" velocity="20"/>
</joint>
<joint name="pin2_fixed" type="fixed">
  <origin xyz="0 0.32 0" rpy="0 0 0"/>
  <parent link="rod2_b"/>
  <child link="pin2"/>
</joint>
<joint name="effector_frame" type="fixed">
  <origin xyz="0.01 0.42 0" rpy="0 0 0.3"/>
  <parent link="rod2_b"/>
  <child link="effector"/>
</joint>
<pm2e:loop name="pin" type="point" link="pin1" to="pin2"/>
<pm2e:end_effector name="effector" link="effector"/>
<pm2e:joint name="mot1" role="actuated" stiffness="100" rest="0"/>
<pm2e:joint name="mot2" role="actuated" stiffness="100" rest="0"/>
<pm2e:joint name="free1" role="zero_stiffness"/>
<pm2e:joint name="free2" role="zero_stiffness"/>
<pm2e:pose name="home">
  <pm2e:joint name="mot1" value="0"/>
  <pm2e:joint name="mot2" value="0"/>
</pm2e:pose>
</robot>
