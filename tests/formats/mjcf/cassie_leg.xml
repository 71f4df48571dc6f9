<?xml version="1.0"?>
<!-- pm2e-pin's own test model, written after the structure of Agility's Cassie in MuJoCo Menagerie
     (agility_cassie/cassie.xml; one leg, numbers made up): a free-floating pelvis (held where the file puts
     it), the hip roll, yaw and pitch, the knee (ref != 0), the shin spring, the tarsus (ref != 0), the heel
     spring (stiffness, springref), the achilles rod (a ball joint) connected to the heel spring, the foot
     crank and plantar rod connected to the foot; angles in degrees, euler angles z y x; motors with gears. -->
<mujoco model="biped_leg">
  <compiler eulerseq="zyx" autolimits="true"/>
  <worldbody>
    <body name="pelvis" pos="0 0 1.1">
      <freejoint/>
      <geom size="0.1"/>
      <site name="imu" pos="0.03 0 -0.08"/>
      <body name="hip_roll" pos="0.02 0.13 0" xyaxes="0 0 -1 0 1 0">
        <joint name="hip_roll" type="hinge" range="-15 22"/>
        <geom size="0.03"/>
        <body name="hip_yaw" pos="0 0 -0.07" xyaxes="0 0 1 0 1 0">
          <joint name="hip_yaw" type="hinge" range="-22 22"/>
          <geom size="0.03"/>
          <body name="hip_pitch" pos="0 0 -0.09" xyaxes="0 0 -1 1 0 0">
            <joint name="hip_pitch" type="hinge" range="-50 80"/>
            <geom size="0.03"/>
            <body name="achilles_rod" pos="0 0 0.045" xyaxes="0.79 -0.6 -0.07 0.6 0.8 -0.05">
              <joint name="achilles_rod" type="ball"/>
              <geom type="capsule" size="0.01" fromto="0 0 0 0.5 0 0"/>
            </body>
            <body name="knee" pos="0.12 0 0.0045" xyaxes="0.7071 -0.7071 0 0.7071 0.7071 0">
              <joint name="knee" type="hinge" ref="-45" range="-164 -37"/>
              <geom size="0.02"/>
              <body name="knee_spring" pos="0.06 0.08 0">
                <geom size="0.01"/>
              </body>
              <body name="shin" pos="0.06 0.047 0">
                <joint name="shin" type="hinge" range="-20 20" stiffness="1500"/>
                <geom type="capsule" size="0.02" fromto="0 0 0 0.43 0 0"/>
                <body name="tarsus" pos="0.435 0.02 0" xyaxes="0.53 0.848 0 -0.848 0.53 0">
                  <joint name="tarsus" type="hinge" ref="58" range="50 170"/>
                  <geom type="capsule" size="0.02" fromto="0 0 0 0.41 -0.04 0"/>
                  <body name="heel_spring" pos="-0.0127 -0.0306 0.0009" xyaxes="-0.912 0.408 0.037 -0.41 -0.91 -0.069">
                    <joint name="heel_spring" type="hinge" stiffness="1250" springref="4"/>
                    <geom type="capsule" size="0.01" fromto="0 0 0 0.1 0 0"/>
                  </body>
                  <body name="foot_crank" pos="0.058 -0.034 0.0228">
                    <joint name="foot_crank" type="hinge" range="-140 -30"/>
                    <geom size="0.01"/>
                    <body name="plantar_rod" pos="0.055 0 -0.0079">
                      <joint name="plantar_rod" type="hinge"/>
                      <geom type="capsule" size="0.01" fromto="0 0 0 0.35 0 0"/>
                    </body>
                  </body>
                  <body name="foot" pos="0.408 -0.04 0">
                    <joint name="foot" type="hinge" range="-140 -30"/>
                    <geom size="0.02"/>
                    <site name="sole" pos="0.01 0.03 0" euler="0 0 90"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <connect body1="plantar_rod" body2="foot" anchor="0.35 0 0"/>
    <connect body1="achilles_rod" body2="heel_spring" anchor="0.5 0 0"/>
  </equality>
  <actuator>
    <motor name="hip_roll" joint="hip_roll" gear="25"/>
    <motor name="hip_yaw" joint="hip_yaw" gear="25"/>
    <motor name="hip_pitch" joint="hip_pitch" gear="16"/>
    <motor name="knee" joint="knee" gear="16"/>
    <motor name="foot" joint="foot" gear="50"/>
  </actuator>
  <keyframe>
    <key name="home" qpos="0 0 1.0 1 0 0 0  0.005 0 0.5  0.98 -0.016 0.018 -0.2  -1.2 0 1.43 0 -1.52 1.5 -1.6"/>
  </keyframe>
</mujoco>
