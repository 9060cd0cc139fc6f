<?xml version="1.0"?>
<robot name="two">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="l1"/>
    <origin xyz="0 0 0.5" rpy="0.1 0.2 0.3"/>
    <axis xyz="0 2 0"/>
    <limit lower="-1.5" upper="1.5" effort="10" velocity="2"/>
  </joint>
  <link name="l1">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0.4 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.01" ixy="0.001" ixz="0" iyy="0.03" iyz="0" izz="0.03"/>
    </inertial>
  </link>
  <joint name="j2" type="prismatic">
    <parent link="l1"/>
    <child link="l2"/>
    <origin xyz="0.4 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.3" effort="50" velocity="0.5"/>
  </joint>
  <link name="l2">
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="l2"/>
    <child link="tool"/>
    <origin xyz="0.1 0 0"/>
  </joint>
  <link name="tool"/>
  <joint name="finger" type="prismatic">
    <parent link="l1"/>
    <child link="finger_link"/>
    <origin xyz="0.1 0.05 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.01" upper="0.03" effort="1" velocity="1"/>
  </joint>
  <link name="finger_link">
    <inertial>
      <mass value="0.5"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
  </link>
</robot>
