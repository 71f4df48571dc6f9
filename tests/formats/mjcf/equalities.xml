<?xml version="1.0"?>
<!-- pm2e-pin's own test model: every equality the importer reads (welds with and without relpose and anchor,
     to the world, between sites; connects to the world and between sites; an inactive one; joint equalities
     with and without joint2, with reference positions), joint springs with ref and springref, fixed tendons
     with stiffness (springlength given and MuJoCo's default), servos on joints and on a tendon (position,
     general with an affine bias, gears), a motor and a velocity actuator. It need not be assemblable: only
     its frames, springs and couplings are compared with MuJoCo's. -->
<mujoco model="equalities">
  <compiler angle="radian"/>
  <default>
    <equality active="true"/>
  </default>
  <worldbody>
    <body name="l1" pos="0 0 0.1">
      <joint name="j1" axis="0 0 1" ref="0.3" stiffness="2" springref="0.5"/>
      <geom type="capsule" size="0.01" fromto="0 0 0 0.2 0 0"/>
      <site name="s1" pos="0.2 0 0" euler="0 0 0.3"/>
      <body name="l2" pos="0.2 0 0">
        <joint name="j2" axis="0 0 1" ref="-0.2"/>
        <geom type="capsule" size="0.01" fromto="0 0 0 0.2 0 0"/>
        <site name="s2" pos="0.2 0 0"/>
      </body>
    </body>
    <body name="m1" pos="0.5 0 0.1">
      <joint name="k1" type="slide" axis="1 0 0" ref="0.05" stiffness="30"/>
      <geom size="0.01"/>
      <body name="m2" pos="0 0.2 0" euler="0.1 0.2 0.3">
        <joint name="k2" axis="0 1 0" springref="0.1"/>
        <geom size="0.01"/>
        <site name="t2" pos="0.02 0.01 0" quat="0.9 0 0.3 0"/>
      </body>
    </body>
    <body name="n" pos="0 0.5 0.1">
      <joint name="n1" axis="1 0 0" ref="0.2"/>
      <geom size="0.01"/>
    </body>
  </worldbody>
  <tendon>
    <fixed name="sum" stiffness="5" springlength="0.2">
      <joint joint="j1" coef="1"/>
      <joint joint="k2" coef="-0.5"/>
    </fixed>
    <fixed name="pair" stiffness="3">
      <joint joint="j1" coef="1"/>
      <joint joint="j2" coef="1"/>
    </fixed>
    <fixed name="servoed">
      <joint joint="n1" coef="2"/>
      <joint joint="k1" coef="1"/>
    </fixed>
  </tendon>
  <equality>
    <weld name="w_default" body1="l2" body2="m2"/>
    <weld name="w_anchor" body1="l2" body2="m2" anchor="0.01 0.02 0.03"/>
    <weld name="w_relpose" body1="l1" body2="m1" relpose="0.1 0.2 0.3 0.9 0.1 -0.2 0.3" anchor="0.05 0 0"
          torquescale="0.5"/>
    <weld name="w_world" body1="n"/>
    <weld name="w_sites" site1="s1" site2="t2"/>
    <connect name="c_world" body1="l2" anchor="0.1 0 0"/>
    <connect name="c_sites" site1="s2" site2="t2"/>
    <connect name="c_off" active="false" body1="l1" body2="n" anchor="0 0 0"/>
    <joint name="couple" joint1="j2" joint2="k1" polycoef="0.1 2 -0.5 0.3"/>
    <joint name="hold" joint1="n1" polycoef="0.25"/>
  </equality>
  <actuator>
    <position name="servo_j1" joint="j1" kp="40" gear="2"/>
    <position name="servo_k2" joint="k2" kp="7"/>
    <general name="servo_tendon" tendon="servoed" biastype="affine" biasprm="0 -11 0" gear="1.5"/>
    <motor name="m_n1" joint="n1"/>
    <velocity name="v_k2" joint="k2" kv="3"/>
  </actuator>
</mujoco>
