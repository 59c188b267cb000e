<?xml version="1.0"?>
<!--
  Two-link SCARA of Li & Horowitz (IEEE T-RA 1999), Sections V-VI: two continuous joints about
  the vertical z axis, so the arm moves in the horizontal plane and gravity does no work on it.

  The paper does not publish the Berkeley/NSK direct-drive arm's parameters; these are chosen to
  be like a direct-drive SCARA of that size (both motors at the joints, the elbow motor carried at
  the distal end of link 1, which makes link 1 the massive one, as the paper remarks in Section VI):

    link 1: length l1 = 0.40 m, mass m1 = 12.0 kg (tube + elbow motor), centre of mass at
            lc1 = 0.25 m from joint 1, Izz about the centre of mass 0.60 kg m^2
    link 2: length l2 = 0.35 m, mass m2 = 3.0 kg, centre of mass at lc2 = 0.15 m from joint 2,
            Izz about the centre of mass 0.05 kg m^2

  giving, with c2 = cos q2,
    M11 = 1.9475 + 0.36 c2,  M12 = 0.1175 + 0.18 c2,  M22 = 0.1175   [kg m^2].
  Effort limits are those of direct-drive motors of this class (joint 1: 200 N m, joint 2: 50 N m).
-->
<robot name="scara">
  <link name="base_link">
    <visual>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.30"/></geometry>
      <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>
    </visual>
  </link>

  <joint name="joint1" type="continuous">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.30" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="200" velocity="30"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.60" iyz="0" izz="0.60"/>
    </inertial>
    <visual>
      <origin xyz="0.20 0 0.03" rpy="0 0 0"/>
      <geometry><box size="0.40 0.08 0.06"/></geometry>
      <material name="blue"><color rgba="0.20 0.40 0.80 1"/></material>
    </visual>
    <visual>
      <origin xyz="0.40 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.10"/></geometry>
      <material name="dark"><color rgba="0.15 0.15 0.15 1"/></material>
    </visual>
  </link>

  <joint name="joint2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.40 0 0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="50" velocity="40"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/>
    </inertial>
    <visual>
      <origin xyz="0.175 0 0.02" rpy="0 0 0"/>
      <geometry><box size="0.35 0.05 0.04"/></geometry>
      <material name="orange"><color rgba="0.90 0.50 0.10 1"/></material>
    </visual>
  </link>

  <joint name="tool_joint" type="fixed">
    <parent link="link2"/>
    <child link="tool"/>
    <origin xyz="0.35 0 0" rpy="0 0 0"/>
  </joint>

  <link name="tool"/>
</robot>
