<?xml version="1.0"?>
<!-- pm2e-pin's own test model, written the way onshape-to-robot exports a kinematic loop to MJCF (its
     documentation, exporter_mujoco): the frames of a mate named closing_branch as the sites closing_branch_1 and
     closing_branch_2 on the two parts, a revolute closure as two connect equalities (two points of its axis),
     a fastened one as a weld; a position actuator on each actuated joint. A planar four-bar in the x-z plane,
     its hinges along y, the crank driven, a spring on the rocker; the coupler's end is the end-effector site. -->
<mujoco model="onshape_fourbar">
  <compiler angle="radian" autolimits="true"/>
  <worldbody>
    <body name="crank" pos="0 0 0">
      <joint name="crank" axis="0 1 0" range="-3 3"/>
      <geom type="capsule" size="0.005" fromto="0 0 0 0.05 0 0"/>
      <body name="coupler" pos="0.05 0 0">
        <joint name="coupler" axis="0 1 0" range="-3 3"/>
        <geom type="capsule" size="0.005" fromto="0 0 0 0.06 0 0.08"/>
        <site name="closing_branch_1" pos="0.06 0 0.08"/>
        <site name="closing_branch_1_axis" pos="0.06 0.01 0.08"/>
        <site name="tip" pos="0.03 0 0.04"/>
      </body>
    </body>
    <body name="rocker" pos="0.1 0 0">
      <joint name="rocker" axis="0 1 0" range="-3 3" stiffness="2" springref="-0.3"/>
      <geom type="capsule" size="0.005" fromto="0 0 0 0.01 0 0.08"/>
      <site name="closing_branch_2" pos="0.01 0 0.08"/>
      <site name="closing_branch_2_axis" pos="0.01 0.01 0.08"/>
    </body>
  </worldbody>
  <equality>
    <connect name="closing_branch" site1="closing_branch_1" site2="closing_branch_2"/>
    <connect name="closing_branch_axis" site1="closing_branch_1_axis" site2="closing_branch_2_axis"/>
  </equality>
  <actuator>
    <position name="crank" joint="crank" kp="5"/>
  </actuator>
</mujoco>
