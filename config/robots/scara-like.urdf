<?xml version="1.0"?>
<!-- A 3-joint SCARA-like arm: two revolute joints about z, then a prismatic quill
     along -z. Numbers chosen for this project (0.325 m and 0.275 m arms, masses and
     cylinder inertias of plausible size; see docs/robots.md). Off the chain: a camera
     on a tilt joint whose limits exclude zero (locked at the middle, 0.4 rad) and a
     sensor on a fixed joint; their masses are lumped into link1 and link2. -->
<robot name="scara-like">
  <link name="base">
    <inertial><origin xyz="0 0 0.2"/><mass value="5.0"/>
      <inertia ixx="0.07" ixy="0" ixz="0" iyy="0.07" iyz="0" izz="0.02"/></inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0.4"/><axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="50" velocity="6"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="0.16 0 0" rpy="0 1.5707963267948966 0"/><mass value="4.0"/>
      <inertia ixx="0.0368083" ixy="0" ixz="0" iyy="0.0368083" iyz="0" izz="0.0032"/></inertial>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0.325 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="30" velocity="6"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="0.13 0 0" rpy="0 1.5707963267948966 0"/><mass value="2.5"/>
      <inertia ixx="0.0165208" ixy="0" ixz="0" iyy="0.0165208" iyz="0" izz="0.00153125"/></inertial>
  </link>
  <joint name="quill" type="prismatic">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0.275 0 0"/><axis xyz="0 0 -1"/>
    <limit lower="0" upper="0.2" effort="200" velocity="1.0"/>
  </joint>
  <link name="link3">
    <inertial><origin xyz="0 0 0.1"/><mass value="0.8"/>
      <inertia ixx="0.00602" ixy="0" ixz="0" iyy="0.00602" iyz="0" izz="4e-05"/></inertial>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="link3"/><child link="tool"/>
    <origin xyz="0 0 -0.05"/>
  </joint>
  <link name="tool"/>
  <joint name="camera_tilt" type="revolute">
    <parent link="link1"/><child link="camera"/>
    <origin xyz="0.2 0 0.05" rpy="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="0.2" upper="0.6" effort="1" velocity="1"/>
  </joint>
  <link name="camera">
    <inertial><origin xyz="0.03 0 0.02"/><mass value="0.3"/>
      <inertia ixx="8e-05" ixy="0" ixz="0" iyy="0.00013" iyz="0" izz="0.00013"/></inertial>
  </link>
  <joint name="sensor_mount" type="fixed">
    <parent link="link2"/><child link="sensor"/>
    <origin xyz="0.1 0.02 0.03" rpy="0.1 0.2 0.3"/>
  </joint>
  <link name="sensor">
    <inertial><origin xyz="0 0 0.01"/><mass value="0.2"/>
      <inertia ixx="3e-05" ixy="0" ixz="0" iyy="3e-05" iyz="0" izz="3e-05"/></inertial>
  </link>
</robot>
