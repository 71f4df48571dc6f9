<?xml version="1.0"?>
<!-- models/five_bar.urdf written as a tree with one closure between two moving links (the two distal links meet at the end-effector point), as Gepetto's and onshape-to-robot's exports are: the end-effector is the first distal link's end, which declares the directions x y (its rotation is the link's). -->
<robot name="five_bar_tree" xmlns:pm2e="https://pm2e-pin.github.io/ns/mechanism/1">
  <pm2e:mechanism planar="true" home="home" description="A planar 5-bar with a point end-effector (made up for the tests): two RR legs, actuated at the base, meeting at the end-effector point"/>
  <link name="base"/>
  <link name="leg1_link1"/>
  <link name="leg1_tip"/>
  <link name="leg1_end"/>
  <link name="leg2_link1"/>
  <link name="leg2_tip"/>
  <link name="leg2_end"/>
  <joint name="leg1_motor" type="revolute">
    <parent link="base"/>
    <child link="leg1_link1"/>
    <origin xyz="-0.05 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="100" velocity="1"/>
  </joint>
  <joint name="leg1_elbow" type="revolute">
    <parent link="leg1_link1"/>
    <child link="leg1_tip"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="100" velocity="1"/>
  </joint>
  <joint name="leg1_end_fixed" type="fixed">
    <parent link="leg1_tip"/>
    <child link="leg1_end"/>
    <origin xyz="0.15 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="leg2_motor" type="revolute">
    <parent link="base"/>
    <child link="leg2_link1"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="100" velocity="1"/>
  </joint>
  <joint name="leg2_elbow" type="revolute">
    <parent link="leg2_link1"/>
    <child link="leg2_tip"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="100" velocity="1"/>
  </joint>
  <joint name="leg2_end_fixed" type="fixed">
    <parent link="leg2_tip"/>
    <child link="leg2_end"/>
    <origin xyz="0.15 0 0" rpy="0 0 0"/>
  </joint>
  <pm2e:loop name="tips" type="point" link="leg2_end" to="leg1_end"/>
  <pm2e:end_effector name="ee" link="leg1_end" directions="x y">
    <pm2e:reference xyz="0 0 0"/>
  </pm2e:end_effector>
  <pm2e:joint name="leg1_motor" role="actuated" stiffness="50.0" rest="0.421957" seed="0.37"/>
  <pm2e:joint name="leg1_elbow" role="zero_stiffness" seed="1.49"/>
  <pm2e:joint name="leg2_motor" role="actuated" stiffness="50.0" rest="2.819635" seed="2.77"/>
  <pm2e:joint name="leg2_elbow" role="zero_stiffness" seed="-1.49"/>
  <pm2e:pose name="home">
    <pm2e:ee name="ee" xyz="0 0.18 0" rpy="0 0 0"/>
  </pm2e:pose>
  <pm2e:pose name="left">
    <pm2e:ee name="ee" xyz="-0.03 0.17 0" rpy="0 0 0"/>
  </pm2e:pose>
  <pm2e:pose name="high">
    <pm2e:ee name="ee" xyz="0.02 0.21 0" rpy="0 0 0"/>
  </pm2e:pose>
</robot>
