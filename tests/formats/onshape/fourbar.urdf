<?xml version="1.0"?>
<!-- pm2e-pin's own test model, written the way onshape-to-robot exports a mate named closing_branch to URDF: the
     links closing_branch_1 and closing_branch_2, fixed on the two parts, and nothing else of the loop. The same
     four-bar as ../mjcf/onshape_fourbar.xml (x-z plane, hinges along y; the tip a link on the coupler). -->
<robot name="onshape_fourbar">
  <link name="base"/>
  <link name="crank"/>
  <link name="coupler"/>
  <link name="rocker"/>
  <link name="closing_branch_1"/>
  <link name="closing_branch_2"/>
  <link name="tip"/>
  <joint name="crank" type="revolute">
    <parent link="base"/><child link="crank"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="coupler" type="revolute">
    <parent link="crank"/><child link="coupler"/>
    <origin xyz="0.05 0 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="rocker" type="revolute">
    <parent link="base"/><child link="rocker"/>
    <origin xyz="0.1 0 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="closing_branch_1_frame" type="fixed">
    <parent link="coupler"/><child link="closing_branch_1"/><origin xyz="0.06 0 0.08"/>
  </joint>
  <joint name="closing_branch_2_frame" type="fixed">
    <parent link="rocker"/><child link="closing_branch_2"/><origin xyz="0.01 0 0.08"/>
  </joint>
  <joint name="tip_frame" type="fixed">
    <parent link="coupler"/><child link="tip"/><origin xyz="0.03 0 0.04"/>
  </joint>
</robot>
