<?xml version="1.0"?>
<!-- pm2e-pin's own test model: the pose conventions of MuJoCo's compiler in one file (angles in degrees,
     MuJoCo's default; euler angles about the rotating axes z, y, x), nested default classes carrying joint
     pos, axis, range and ref and site orientations, childclass on bodies and frames, the five ways of writing
     an orientation, <frame> pose wrappers around bodies, joints and sites, a body with several joints (a
     hinge, a hinge in a frame, a ball), an unnamed body, a site given by fromto, a site of the world, and
     a free body held by a connect (it stays floating). -->
<mujoco model="conventions">
  <compiler eulerseq="zyx"/>
  <default>
    <joint axis="0 1 0"/>
    <site euler="10 0 0"/>
    <default class="arm">
      <joint pos="0.01 0.02 0.03" range="-90 90"/>
      <site quat="0.9 0.1 0.2 0.3"/>
      <default class="wrist">
        <joint axis="1 1 0" ref="12"/>
      </default>
    </default>
  </default>
  <worldbody>
    <site name="world_site" pos="0.1 0 0" zaxis="0 1 1"/>
    <body name="base" pos="0 0 0.1" euler="10 20 30">
      <geom size="0.02"/>
      <body name="a" pos="0.1 0 0" axisangle="1 1 1 40" childclass="arm">
        <geom size="0.01"/>
        <joint name="a_hinge"/>
        <joint name="a_slide" type="slide" axis="0 0 1" range="-0.1 0.1" ref="0.02"/>
        <site name="a_site"/>
        <frame pos="0.05 0.01 0" xyaxes="0 1 0 -1 0.2 0" childclass="wrist">
          <body name="b" pos="0.02 0 0" zaxis="1 0 1">
            <geom size="0.01"/>
            <joint name="b_hinge" pos="0 0 0.01"/>
            <site name="b_site" class="main" pos="0.01 0.01 0.01"/>
            <frame euler="0 90 0">
              <site name="b_framed" pos="0 0 0.02"/>
              <joint name="b_framed_hinge" axis="1 0 0" pos="0 0.01 0"/>
            </frame>
            <joint name="b_ball" type="ball" pos="0.01 0 0" range="0 60"/>
          </body>
        </frame>
        <body pos="0 0.1 0">
          <geom size="0.01"/>
          <joint name="c_hinge" class="main" axis="0 0 1" ref="-30" range="-120 60" limited="true"/>
          <site name="c_capsule" type="capsule" size="0.01" fromto="0 0 0 0.1 0.05 0"/>
        </body>
      </body>
    </body>
    <body name="free_body" pos="0.3 0 0.2" quat="1 0 0 1">
      <freejoint name="free"/>
      <geom size="0.01"/>
      <site name="free_site" pos="0.05 0 0"/>
    </body>
  </worldbody>
  <equality>
    <connect name="hold" body1="free_body" body2="b" anchor="0.02 0 0"/>
  </equality>
  <keyframe>
    <key name="partial" qpos="0.3 -0.05 0.4"/>
    <key name="full" qpos="-0.2 0.03 0.1 -0.6 2 0.5 -0.3 0.4 0.7 0.31 0.1 0.2 0.5 0.2 0.1 0.9"/>
  </keyframe>
</mujoco>
