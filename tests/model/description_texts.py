"""Robot descriptions the model tests write to files: an MJCF arm on a free base, a xacro arm."""

MJCF_ARM = """<mujoco model="mjcf_arm">
  <compiler angle="degree"/>
  <worldbody>
    <body name="base" pos="0 0 0.5">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="4.0" diaginertia="0.05 0.05 0.05"/>
      <body name="upper" pos="0 0 0.1">
        <joint name="shoulder" type="hinge" axis="0 1 0" range="-120 120"/>
        <inertial pos="0.15 0 0" mass="1.2" diaginertia="0.002 0.01 0.01"/>
        <body name="fore" pos="0.3 0 0">
          <joint name="elbow" type="hinge" axis="0 1 0" range="-150 150"/>
          <inertial pos="0.12 0 0" mass="0.6" diaginertia="0.001 0.004 0.004"/>
          <body name="slider" pos="0.25 0 0">
            <joint name="extend" type="slide" axis="1 0 0" range="-0.05 0.05"/>
            <inertial pos="0.02 0 0" mass="0.2" diaginertia="0.0002 0.0002 0.0002"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""

XACRO_ARM = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="xacro_arm">
  <xacro:arg name="length" default="0.4"/>
  <xacro:property name="L" value="$(arg length)"/>
  <xacro:macro name="rod" params="name mass">
    <link name="${name}">
      <inertial>
        <origin xyz="${L/2} 0 0"/>
        <mass value="${mass}"/>
        <inertia ixx="${mass*1e-4}" ixy="0" ixz="0" iyy="${mass*L*L/12}" iyz="0" izz="${mass*L*L/12}"/>
      </inertial>
    </link>
  </xacro:macro>
  <xacro:macro name="hinge" params="name parent child x">
    <joint name="${name}" type="revolute">
      <parent link="${parent}"/><child link="${child}"/>
      <origin xyz="${x} 0 0"/><axis xyz="0 1 0"/>
      <limit lower="-2" upper="2" effort="40" velocity="3"/>
    </joint>
  </xacro:macro>
  <link name="base"/>
  <xacro:rod name="link1" mass="1.5"/>
  <xacro:rod name="link2" mass="0.8"/>
  <xacro:hinge name="joint1" parent="base" child="link1" x="0"/>
  <xacro:hinge name="joint2" parent="link1" child="link2" x="${L}"/>
</robot>
"""
