<?xml version="1.0"?>
<!--
  Planar 2-link arm of the original implementation (facts 1.1): links 0.5 m, CoG 0.25 m from the joint,
  masses 0.5 kg, inertia 0.01 kg m^2 about the CoG (z axis).  Both joints rotate about z, so the arm moves
  in the x-y plane; the simulation sets gravity along -y, and q1 is measured from +x.  The tip is a
  massless frame (explicit mass 0: pybullet gives a link without <inertial> 1 kg).

  The numbers here are the ArmConfig defaults; sarl_lib.arm rewrites the link lengths, CoG offsets, masses
  and inertias from its ArmConfig before loading (links named link1/link2, joints elbow/tool), and applies
  the viscous joint damping itself (see sarl_lib.arm).
  Joints are "continuous": no position limits, no velocity limit.
-->
<robot name="arm2dof">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>

  <joint name="shoulder" type="continuous">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="0" friction="0"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>

  <joint name="elbow" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="0" friction="0"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>

  <joint name="tool" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>

  <link name="tip">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
</robot>
