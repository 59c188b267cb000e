<?xml version="1.0"?>
<!--
  Small test robot with one joint of each supported kind and gravity that does work:
  joint 1 revolute about z (waist), joint 2 revolute about y (shoulder, lifts against gravity),
  joint 3 prismatic along link 2 (telescope), joint 4 continuous about x (wrist roll, an unwrapped
  angle in pvfc, a cos/sin pair in Pinocchio). Masses and inertias are made up but physical.
-->
<robot name="rrpc_arm">
  <link name="base"/>
  <joint name="waist" type="revolute">
    <parent link="base"/><child link="turret"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="100" velocity="3"/>
  </joint>
  <link name="turret">
    <inertial><origin xyz="0 0 0.05"/><mass value="4.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="turret"/><child link="upper_arm"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="100" velocity="3"/>
  </joint>
  <link name="upper_arm">
    <inertial><origin xyz="0.2 0 0" rpy="0 0.1 0"/><mass value="3.0"/>
      <inertia ixx="0.004" ixy="0.0005" ixz="0" iyy="0.04" iyz="0" izz="0.04"/></inertial>
  </link>
  <joint name="telescope" type="prismatic">
    <parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0.3 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0.0" upper="0.3" effort="200" velocity="1"/>
  </joint>
  <link name="forearm">
    <inertial><origin xyz="0.1 0 0"/><mass value="1.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="wrist_roll" type="continuous">
    <parent link="forearm"/><child link="hand"/>
    <origin xyz="0.2 0 0"/><axis xyz="1 0 0"/>
    <limit effort="10" velocity="6"/>
  </joint>
  <link name="hand">
    <inertial><origin xyz="0.03 0.02 0"/><mass value="0.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0008" iyz="0" izz="0.0006"/></inertial>
  </link>
</robot>
