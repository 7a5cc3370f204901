<?xml version="1.0"?>
<!-- 5-DoF arm resembling the first five joints of the DLR Hand Arm System (Keppler et al.,
     T-RO 2018, Sec. VII): three shoulder joints, elbow, forearm rotation. Generated; the
     mass/inertia choices and their reasoning are in urdf/README.md. Link side only: the
     motors and springs live in systems.elastic.arm.ElasticJointArm. -->
<robot name="hasy_arm_5dof_dribbling">
  <link name="base">
    <inertial><mass value="5.0"/><inertia ixx="0.05" iyy="0.05" izz="0.05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.05"/><geometry><box size="0.12 0.12 0.1"/></geometry></visual>
  </link>
  <link name="shoulder_yaw">
    <inertial><origin xyz="0 0 -0.04"/><mass value="0.9"/><inertia ixx="0.001290" iyy="0.001290" izz="0.001620" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.04"/><geometry><cylinder radius="0.04" length="0.08"/></geometry></visual>
  </link>
  <link name="shoulder_roll">
    <inertial><origin xyz="0 0 -0.05"/><mass value="0.9"/><inertia ixx="0.001560" iyy="0.001560" izz="0.001620" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.05"/><geometry><cylinder radius="0.04" length="0.1"/></geometry></visual>
  </link>
  <link name="upper_arm">
    <inertial><origin xyz="0 0 -0.16"/><mass value="2.3"/><inertia ixx="0.019320" iyy="0.019320" izz="0.004140" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.16"/><geometry><cylinder radius="0.04" length="0.32"/></geometry></visual>
  </link>
  <link name="forearm">
    <inertial><origin xyz="0 0 -0.13"/><mass value="1.4"/><inertia ixx="0.008762" iyy="0.008762" izz="0.001750" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.14"/><geometry><cylinder radius="0.04" length="0.28"/></geometry></visual>
  </link>
  <link name="hand">
    <inertial><origin xyz="0 0 -0.08"/><mass value="0.8"/><inertia ixx="0.002207" iyy="0.002207" izz="0.001000" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.08"/><geometry><cylinder radius="0.04" length="0.16"/></geometry></visual>
    <visual><origin xyz="0.035 0 -0.10" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.12" length="0.01"/></geometry></visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/><child link="shoulder_yaw"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="65" velocity="8.0"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="shoulder_yaw"/><child link="shoulder_roll"/>
    <origin xyz="0 0 -0.08"/><axis xyz="1 0 0"/>
    <limit lower="-3.0" upper="3.0" effort="65" velocity="8.0"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="shoulder_roll"/><child link="upper_arm"/>
    <origin xyz="0 0 -0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="65" velocity="8.0"/>
  </joint>
  <joint name="joint4" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0 0 -0.32"/><axis xyz="0 1 0"/>
    <limit lower="-3.0" upper="3.0" effort="65" velocity="8.0"/>
  </joint>
  <joint name="joint5" type="revolute">
    <parent link="forearm"/><child link="hand"/>
    <origin xyz="0 0 -0.28"/><axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="4" velocity="8.0"/>
  </joint>
  <joint name="base_weld" type="fixed"><parent link="world"/><child link="base"/><origin xyz="0 0 0.8"/></joint>
</robot>
