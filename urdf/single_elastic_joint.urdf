<?xml version="1.0"?>
<!-- One link on a revolute joint about the vertical axis (gravity does not act on it): the
     single elastic joint of Sec. III of Keppler et al. (T-RO 2018). Link inertia about the
     joint axis M = 0.1 kg m^2 (= M_ref of the gain analysis): a 1.2 kg rod of 0.5 m about its
     end, Izz = m l^2 / 3 = 0.1. -->
<robot name="single_elastic_joint">
  <link name="base">
    <inertial><mass value="1.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="rod">
    <inertial><origin xyz="0.25 0 0"/><mass value="1.2"/>
      <inertia ixx="0.0001" iyy="0.025" izz="0.025" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.25 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.02" length="0.5"/></geometry></visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/><child link="rod"/><axis xyz="0 0 1"/>
    <limit lower="-10" upper="10" effort="1000" velocity="50"/>
  </joint>
  <joint name="base_weld" type="fixed"><parent link="world"/><child link="base"/></joint>
</robot>
