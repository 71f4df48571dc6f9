<?xml version="1.0"?>
<!-- pm2e-pin's own test model: angles in radians, euler angles about the fixed axes (eulerseq="XYZ"), limits
     only where limited="true" (autolimits off), slides with ref, two <compiler> elements that add up. -->
<mujoco model="extrinsic">
  <compiler eulerseq="XYZ"/>
  <compiler angle="radian" autolimits="false"/>
  <worldbody>
    <body name="p" pos="0.1 0.2 0.3" euler="0.3 -0.4 1.2">
      <geom size="0.01"/>
      <joint name="p_slide" type="slide" axis="1 2 3" ref="0.05" limited="true" range="-0.2 0.3"/>
      <joint name="p_hinge" axis="0 0 1" pos="0.02 0 0" ref="0.7"/>
      <site name="p_site" pos="0 0.03 0" euler="0.5 0.1 -0.2"/>
      <body name="q" pos="0 0 0.1" quat="0.2 0.4 -0.1 0.7">
        <geom size="0.01"/>
        <joint name="q_hinge" axis="1 0 0" pos="0 0.01 0.02" ref="-1.1" limited="true" range="-2 1"/>
        <joint name="q_slide" type="slide" axis="0 1 0" ref="-0.02"/>
        <site name="q_site" pos="0.01 0 0"/>
      </body>
    </body>
  </worldbody>
</mujoco>
