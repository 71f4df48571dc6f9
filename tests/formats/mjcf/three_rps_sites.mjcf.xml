<?xml version="1.0"?>
<!-- A test model of the design writer (tests/formats/test_edit.py): models/three_rps.mjcf.xml with the legs'
     springs in a default class, leg 1's base orientation as euler angles and the equalities by site1/site2
     (no point derived from the drawing, so that the legs' bases can move). The 3-RPS platform of three_rps.urdf in MJCF (MuJoCo's format): the legs are bodies with a hinge and
     a slide (stiffness, springref: the spring's free length minus the length as drawn), closed on the free
     platform (a top-level body with a free joint) by connect equalities; the site 'effector' is the
     end-effector. Drawn at the home pose. -->
<mujoco model="three_rps_mjcf">
  <compiler angle="radian"/>
  <default>
    <default class="spring">
      <joint stiffness="5000.0" springref="0.0003849002850566108"/>
    </default>
  </default>
  <worldbody>
    <body name="base">
      <body name="leg1_cylinder" pos="0.15 0 0" euler="-1.5707963267948963 2.220446049250313e-16 -1.843805029881607">
        <joint name="leg1_r" type="hinge" axis="0 0 1"/>
        <geom type="capsule" fromto="0 0 0 0.1096150997149434 0 0" size="0.012"/>
        <body name="leg1_rod" pos="0.2596150997149434 0 0">
          <joint name="leg1_p" class="spring" type="slide" axis="1 0 0"/>
          <site name="leg1_end"/>
          <geom type="capsule" fromto="-0.15 0 0 0 0 0" size="0.006"/>
        </body>
      </body>
      <body name="leg2_cylinder" pos="-0.07499999999999997 0.1299038105676658 0" quat="0.7015636583309539 0.2742551999311613 -0.6517546204751592 0.0883653399772135">
        <joint name="leg2_r" type="hinge" axis="0 0 1"/>
        <geom type="capsule" fromto="0 0 0 0.1096150997149434 0 0" size="0.012"/>
        <body name="leg2_rod" pos="0.2596150997149434 0 0">
          <joint name="leg2_p" class="spring" type="slide" axis="1 0 0"/>
          <site name="leg2_end"/>
          <geom type="capsule" fromto="-0.15 0 0 0 0 0" size="0.006"/>
        </body>
      </body>
      <body name="leg3_cylinder" pos="-0.07500000000000007 -0.12990381056766576 0" quat="0.27425519993116143 0.7015636583309539 -0.08836533997721385 0.6517546204751591">
        <joint name="leg3_r" type="hinge" axis="0 0 1"/>
        <geom type="capsule" fromto="0 0 0 0.1096150997149434 0 0" size="0.012"/>
        <body name="leg3_rod" pos="0.2596150997149434 0 0">
          <joint name="leg3_p" class="spring" type="slide" axis="1 0 0"/>
          <site name="leg3_end"/>
          <geom type="capsule" fromto="-0.15 0 0 0 0 0" size="0.006"/>
        </body>
      </body>
    </body>
    <body name="platform" pos="0 0 0.25">
      <freejoint name="platform_free"/>
      <geom type="cylinder" size="0.08 0.005"/>
      <site name="effector"/>
      <site name="platform_a1" pos="0.08 0 0"/>
      <site name="platform_a2" pos="-0.03999999999999998 0.06928203230275509 0"/>
      <site name="platform_a3" pos="-0.040000000000000036 -0.06928203230275508 0"/>
    </body>
  </worldbody>
  <equality>
    <connect name="leg1" site1="leg1_end" site2="platform_a1"/>  <!-- leg 1 on the platform -->
    <connect name="leg2" site1="leg2_end" site2="platform_a2"/>  <!-- leg 2 on the platform -->
    <connect name="leg3" site1="leg3_end" site2="platform_a3"/>  <!-- leg 3 on the platform -->
  </equality>
  <actuator>
    <motor name="leg1_motor" joint="leg1_p"/>
    <motor name="leg2_motor" joint="leg2_p"/>
    <motor name="leg3_motor" joint="leg3_p"/>
  </actuator>
</mujoco>
