<?xml version="1.0"?>
<!-- pm2e-pin's own test model, written after the structure of Robotiq's 2F-85 in MuJoCo Menagerie
     (robotiq_2f85/2f85.xml; numbers made up): two fingers, each a four-bar of driver, coupler, spring link and
     follower closed by a connect between follower and coupler, the pad on the follower; the followers' hinge
     pos inherited from their default class; the drivers coupled by a joint equality; a position servo (a
     general actuator with an affine bias from its class) on the fixed tendon of the two drivers. -->
<mujoco model="two_finger_gripper">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <default class="gripper">
      <general biastype="affine"/>
      <joint axis="1 0 0"/>
      <default class="driver">
        <joint range="0 0.8" damping="0.1"/>
      </default>
      <default class="follower">
        <joint range="-0.9 0.9" pos="0 -0.02 0.006"/>
      </default>
      <default class="spring_link">
        <joint range="-0.3 0.8" stiffness="0.06" springref="2.5"/>
      </default>
      <default class="coupler">
        <joint range="-1.6 0"/>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="mount" pos="0 0 0.01" childclass="gripper">
      <geom size="0.03"/>
      <body name="palm" pos="0 0 0.004" quat="1 0 0 -1">
        <geom size="0.02"/>
        <site name="pinch" pos="0 0 0.14"/>
        <body name="right_driver" pos="0 0.03 0.055">
          <joint name="right_driver_joint" class="driver"/>
          <geom size="0.005"/>
          <body name="right_coupler" pos="0 0.032 -0.004">
            <joint name="right_coupler_joint" class="coupler"/>
            <geom size="0.005"/>
          </body>
        </body>
        <body name="right_spring_link" pos="0 0.013 0.06">
          <joint name="right_spring_link_joint" class="spring_link"/>
          <geom size="0.005"/>
          <body name="right_follower" pos="0 0.055 0.037">
            <joint name="right_follower_joint" class="follower"/>
            <geom size="0.005"/>
            <body name="right_pad" pos="0 -0.019 0.0135">
              <geom size="0.005"/>
              <site name="right_pad_centre" pos="0 -0.0025 0.0185"/>
            </body>
          </body>
        </body>
        <body name="left_driver" pos="0 -0.03 0.055" quat="0 0 0 1">
          <joint name="left_driver_joint" class="driver"/>
          <geom size="0.005"/>
          <body name="left_coupler" pos="0 0.032 -0.004">
            <joint name="left_coupler_joint" class="coupler"/>
            <geom size="0.005"/>
          </body>
        </body>
        <body name="left_spring_link" pos="0 -0.013 0.06" quat="0 0 0 1">
          <joint name="left_spring_link_joint" class="spring_link"/>
          <geom size="0.005"/>
          <body name="left_follower" pos="0 0.055 0.037">
            <joint name="left_follower_joint" class="follower"/>
            <geom size="0.005"/>
            <body name="left_pad" pos="0 -0.019 0.0135">
              <geom size="0.005"/>
              <site name="left_pad_centre" pos="0 -0.0025 0.0185"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <tendon>
    <fixed name="split">
      <joint joint="right_driver_joint" coef="0.5"/>
      <joint joint="left_driver_joint" coef="0.5"/>
    </fixed>
  </tendon>
  <equality>
    <connect anchor="0 0 0" body1="right_follower" body2="right_coupler"/>
    <connect anchor="0 0 0" body1="left_follower" body2="left_coupler"/>
    <joint joint1="right_driver_joint" joint2="left_driver_joint" polycoef="0 1 0 0 0"/>
  </equality>
  <actuator>
    <general class="gripper" name="fingers" tendon="split" ctrlrange="0 255" gainprm="0.3" biasprm="0 -100 -10"/>
  </actuator>
</mujoco>
