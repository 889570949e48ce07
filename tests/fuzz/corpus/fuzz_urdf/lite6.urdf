<?xml version="1.0"?>
<!--
  UFactory Lite 6 with a parallel gripper: the single robot description of PathFormer.
  Everything that needs the robot reads this file: the Python workspace mask (Omega),
  KDL (IK/FK), FCL (collision shapes), and the MuJoCo twin.

  Kinematics: UFactory's published modified-DH table (d, a in mm, angles in deg):
    J1 theta_off 0,   d 243.3, alpha 0,   a 0
    J2 theta_off -90, d 0,     alpha -90, a 0
    J3 theta_off -90, d 0,     alpha 180, a 200
    J4 theta_off 0,   d 227.6, alpha 90,  a 87
    J5 theta_off 0,   d 0,     alpha 90,  a 0
    J6 theta_off 0,   d 61.5,  alpha -90, a 0
  Each modified-DH row is T = RotX(alpha) TransX(a) RotZ(theta_off + q) TransZ(d), written here as a
  fixed joint origin  xyz = (a, -d sin(alpha), d cos(alpha)),  R = RotX(alpha) RotZ(theta_off)
  followed by a rotation q about the joint's z axis, so URDF joint values equal the controller's.
  At q = 0 the flange is at (87, 0, 154.2) mm pointing down, as on the real arm.
  Limits (deg): J1 +-360, J2 +-150, J3 -3.5..300, J4 +-360, J5 +-124, J6 +-360; speed 180 deg/s.
  Tool: the TCP (fingertip centre) is 70 mm below the flange along the flange z axis.
  Units: metres, radians, kg. Collision shapes are conservative cylinders/boxes around each link.
-->
<robot name="lite6">
  <link name="link_base">
    <inertial><origin xyz="0 0 0.09"/><mass value="1.2"/><inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.003"/></inertial>
    <visual><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.065" length="0.2"/></geometry></visual>
    <collision><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.065" length="0.2"/></geometry></collision>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="link_base"/><child link="link1"/>
    <origin xyz="0 0 0.2433" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185307" upper="6.283185307" effort="50" velocity="3.14159265"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="0 0 0"/><mass value="1.4"/><inertia ixx="0.003" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.002"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.06" length="0.09"/></geometry></visual>
    <collision><origin xyz="0 0 0"/><geometry><cylinder radius="0.06" length="0.09"/></geometry></collision>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0" rpy="-1.570796327 -1.570796327 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.617993878" upper="2.617993878" effort="50" velocity="3.14159265"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="0.1 0 0"/><mass value="1.3"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.006"/></inertial>
    <visual><origin xyz="0.1 0 0" rpy="0 1.570796327 0"/><geometry><cylinder radius="0.04" length="0.2"/></geometry></visual>
    <collision><origin xyz="0.1 0 0" rpy="0 1.570796327 0"/><geometry><cylinder radius="0.04" length="0.2"/></geometry></collision>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0.2 0 0" rpy="3.141592654 0 1.570796327"/><axis xyz="0 0 1"/>
    <limit lower="-0.061086524" upper="5.235987756" effort="32" velocity="3.14159265"/>
  </joint>
  <link name="link3">
    <inertial><origin xyz="0.06 -0.08 0"/><mass value="1.0"/><inertia ixx="0.004" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.004"/></inertial>
    <visual><origin xyz="0.0435 0 0" rpy="0 1.570796327 0"/><geometry><cylinder radius="0.04" length="0.087"/></geometry></visual>
    <visual><origin xyz="0.087 -0.1138 0" rpy="1.570796327 0 0"/><geometry><cylinder radius="0.035" length="0.2276"/></geometry></visual>
    <collision><origin xyz="0.0435 0 0" rpy="0 1.570796327 0"/><geometry><cylinder radius="0.04" length="0.087"/></geometry></collision>
    <collision><origin xyz="0.087 -0.1138 0" rpy="1.570796327 0 0"/><geometry><cylinder radius="0.035" length="0.2276"/></geometry></collision>
  </link>
  <joint name="joint4" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0.087 -0.2276 0" rpy="1.570796327 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185307" upper="6.283185307" effort="32" velocity="3.14159265"/>
  </joint>
  <link name="link4">
    <inertial><origin xyz="0 0 0"/><mass value="0.6"/><inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0004"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.035" length="0.07"/></geometry></visual>
    <collision><origin xyz="0 0 0"/><geometry><cylinder radius="0.035" length="0.07"/></geometry></collision>
  </link>
  <joint name="joint5" type="revolute">
    <parent link="link4"/><child link="link5"/>
    <origin xyz="0 0 0" rpy="1.570796327 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.164208272" upper="2.164208272" effort="32" velocity="3.14159265"/>
  </joint>
  <link name="link5">
    <inertial><origin xyz="0 0 0"/><mass value="0.5"/><inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0003"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.035" length="0.06"/></geometry></visual>
    <collision><origin xyz="0 0 0"/><geometry><cylinder radius="0.035" length="0.06"/></geometry></collision>
  </link>
  <joint name="joint6" type="revolute">
    <parent link="link5"/><child link="link6"/>
    <origin xyz="0 0.0615 0" rpy="-1.570796327 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185307" upper="6.283185307" effort="20" velocity="3.14159265"/>
  </joint>
  <link name="link6">
    <inertial><origin xyz="0 0 -0.01"/><mass value="0.2"/><inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial>
    <visual><origin xyz="0 0 -0.01"/><geometry><cylinder radius="0.035" length="0.02"/></geometry></visual>
    <collision><origin xyz="0 0 -0.01"/><geometry><cylinder radius="0.035" length="0.02"/></geometry></collision>
  </link>
  <joint name="gripper_mount" type="fixed">
    <parent link="link6"/><child link="gripper"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="gripper">
    <inertial><origin xyz="0 0 0.025"/><mass value="0.3"/><inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0001"/></inertial>
    <visual><origin xyz="0 0 0.0225"/><geometry><box size="0.07 0.03 0.045"/></geometry></visual>
    <collision><origin xyz="0 0 0.0225"/><geometry><box size="0.07 0.03 0.045"/></geometry></collision>
  </link>
  <joint name="tcp_joint" type="fixed">
    <parent link="gripper"/><child link="tcp"/>
    <origin xyz="0 0 0.07" rpy="0 0 0"/>
  </joint>
  <link name="tcp"/>
</robot>
