<?xml version="1.0"?>
<!-- 2-DoF catching/throwing robot of Schill and Buss (T-RO 2018), Table I: l1 = 0.315 m,
     l2 = 0.320 m, a box end-effector at the tip (normal size h_max = 5 mm, tangential size
     15 mm, radius of the ball 15 mm). The robot moves in the vertical x-z plane (u = x, w = z);
     both joints rotate about -y so that positive angles turn x towards z (counter-clockwise in
     the u-w plane). Link frames: each link lies along its +x axis.
     Inertias are not given in the paper (documented choices, urdf/README.md): link 1 is a
     1.0 kg aluminium tube (uniform rod, I = m l^2 / 12 about its centre), link 2 a 0.6 kg tube
     plus the 0.2 kg box at the tip. Reflected motor inertias (Harmonic Drive 1:100) are set on
     the joint actuators and the base is welded to the world (at any pose) by
     systems.catching.robot.add_catching_robot; the box collision geometry (plate and walls,
     wall height a parameter) is added by diagrams.throw_and_catch. -->
<robot name="catching_robot_2dof">
  <link name="base">
    <inertial><mass value="2.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="link1">
    <inertial><origin xyz="0.1575 0 0"/><mass value="1.0"/>
      <inertia ixx="0.0001" iyy="0.008269" izz="0.008269" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.1575 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.02" length="0.315"/></geometry></visual>
  </link>
  <link name="link2">
    <inertial><origin xyz="0.16 0 0"/><mass value="0.6"/>
      <inertia ixx="0.00005" iyy="0.00512" izz="0.00512" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.16 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.015" length="0.32"/></geometry></visual>
  </link>
  <link name="box">
    <inertial><origin xyz="0.0075 0 0.0025"/><mass value="0.2"/>
      <inertia ixx="0.00005" iyy="0.00005" izz="0.00005" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.0075 0 -0.001"/><geometry><box size="0.015 0.04 0.002"/></geometry></visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/><child link="link1"/><axis xyz="0 -1 0"/>
    <limit lower="-3.2" upper="3.2" effort="54" velocity="6.5"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/><origin xyz="0.315 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-3.2" upper="3.2" effort="38" velocity="6.5"/>
  </joint>
  <joint name="box_weld" type="fixed"><parent link="link2"/><child link="box"/><origin xyz="0.32 0 0"/></joint>
</robot>
