<?xml version="1.0"?>
<!-- A serial arm analysed as a one-chain mechanism: the UR10 of example-robot-data, unmodified,
     plus this sidecar. Joint stiffness values are illustrative servo stiffnesses (N m/rad), not
     manufacturer data. Rest values equal the pose 'ready', so 'ready' is unloaded and 'loaded'
     (the arm moved 0.01-0.03 rad away from its rest values) carries joint torques. -->
<pm2e:extension xmlns:pm2e="https://pm2e-pin.github.io/ns/mechanism/1"
                urdf="package://ur_description/urdf/ur10_robot.urdf">
  <pm2e:mechanism planar="false" home="ready"
                  description="UR10 (example-robot-data) with illustrative joint servo stiffness"/>
  <pm2e:end_effector name="tool" link="tool0"/>
  <pm2e:joint name="shoulder_pan_joint"  role="actuated" stiffness="2.0e5" rest="0.0"/>
  <pm2e:joint name="shoulder_lift_joint" role="actuated" stiffness="2.0e5" rest="-1.2"/>
  <pm2e:joint name="elbow_joint"         role="actuated" stiffness="1.0e5" rest="1.5"/>
  <pm2e:joint name="wrist_1_joint"       role="actuated" stiffness="3.0e4" rest="-1.9"/>
  <pm2e:joint name="wrist_2_joint"       role="actuated" stiffness="3.0e4" rest="-1.57"/>
  <pm2e:joint name="wrist_3_joint"       role="actuated" stiffness="3.0e4" rest="0.0"/>
  <pm2e:pose name="ready">
    <pm2e:joint name="shoulder_pan_joint" value="0.0"/>
    <pm2e:joint name="shoulder_lift_joint" value="-1.2"/>
    <pm2e:joint name="elbow_joint" value="1.5"/>
    <pm2e:joint name="wrist_1_joint" value="-1.9"/>
    <pm2e:joint name="wrist_2_joint" value="-1.57"/>
    <pm2e:joint name="wrist_3_joint" value="0.0"/>
  </pm2e:pose>
  <pm2e:pose name="loaded">
    <pm2e:joint name="shoulder_pan_joint" value="0.02"/>
    <pm2e:joint name="shoulder_lift_joint" value="-1.21"/>
    <pm2e:joint name="elbow_joint" value="1.515"/>
    <pm2e:joint name="wrist_1_joint" value="-1.88"/>
    <pm2e:joint name="wrist_2_joint" value="-1.55"/>
    <pm2e:joint name="wrist_3_joint" value="0.03"/>
  </pm2e:pose>
  <pm2e:pose name="wrist-singular">
    <pm2e:joint name="shoulder_pan_joint" value="0.0"/>
    <pm2e:joint name="shoulder_lift_joint" value="-1.2"/>
    <pm2e:joint name="elbow_joint" value="1.5"/>
    <pm2e:joint name="wrist_1_joint" value="-1.9"/>
    <pm2e:joint name="wrist_2_joint" value="0.0"/>
    <pm2e:joint name="wrist_3_joint" value="0.0"/>
  </pm2e:pose>
</pm2e:extension>
