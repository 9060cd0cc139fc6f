<?xml version="1.0"?>
<!-- A 6-joint UR5-like arm. Kinematics: Universal Robots' published UR5 parameters
     (d1 = 0.089159, a2 = 0.425, a3 = 0.39225, d4 = 0.10915, d5 = 0.09465, d6 = 0.0823 m)
     laid out as ROS-Industrial's ur_description does: shoulder, elbow and wrist 1 and 3
     about y, rpy origins. Link masses: UR's published UR5 masses (kg). Inertias: solid
     cylinders of the stated radius and length (an approximation, see docs/robots.md).
     Limits: +/- 360 deg (elbow +/- 180 deg), 150 / 28 N m, 3.15 / 3.2 rad/s. -->
<robot name="ur5-like">
  <link name="base_link">
    <visual><geometry><mesh filename="package://ur_description/meshes/ur5/visual/base.dae"/></geometry></visual>
    <inertial><origin xyz="0 0 0.025"/><mass value="4.0"/>
      <inertia ixx="0.00443333" ixy="0" ixz="0" iyy="0.00443333" iyz="0" izz="0.0072"/></inertial>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/><child link="shoulder_link"/>
    <origin xyz="0 0 0.089159" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.15"/>
  </joint>
  <link name="shoulder_link">
    <collision><geometry><mesh filename="package://ur_description/meshes/ur5/collision/shoulder.stl"/></geometry></collision>
    <inertial><origin xyz="0 0 0"/><mass value="3.7"/>
      <inertia ixx="0.0102675" ixy="0" ixz="0" iyy="0.0102675" iyz="0" izz="0.00666"/></inertial>
  </link>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/><child link="upper_arm_link"/>
    <origin xyz="0 0.13585 0" rpy="0 1.5707963267948966 0"/><axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.15"/>
  </joint>
  <link name="upper_arm_link">
    <inertial><origin xyz="0 0 0.28"/><mass value="8.393"/>
      <inertia ixx="0.226891" ixy="0" ixz="0" iyy="0.226891" iyz="0" izz="0.0151074"/></inertial>
  </link>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/><child link="forearm_link"/>
    <origin xyz="0 -0.1197 0.425" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="150" velocity="3.15"/>
  </joint>
  <link name="forearm_link">
    <inertial><origin xyz="0 0 0.25"/><mass value="2.275"/>
      <inertia ixx="0.0494433" ixy="0" ixz="0" iyy="0.0494433" iyz="0" izz="0.004095"/></inertial>
  </link>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/><child link="wrist_1_link"/>
    <origin xyz="0 0 0.39225" rpy="0 1.5707963267948966 0"/><axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.2"/>
  </joint>
  <link name="wrist_1_link">
    <!-- A cylinder along y: its inertial frame is turned by 90 deg about x. -->
    <inertial><origin xyz="0 0.05 0" rpy="1.5707963267948966 0 0"/><mass value="1.219"/>
      <inertia ixx="0.0019504" ixy="0" ixz="0" iyy="0.0019504" iyz="0" izz="0.0009752"/></inertial>
  </link>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/><child link="wrist_2_link"/>
    <origin xyz="0 0.093 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.2"/>
  </joint>
  <link name="wrist_2_link">
    <inertial><origin xyz="0 0 0.05"/><mass value="1.219"/>
      <inertia ixx="0.0019504" ixy="0" ixz="0" iyy="0.0019504" iyz="0" izz="0.0009752"/></inertial>
  </link>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/><child link="wrist_3_link"/>
    <origin xyz="0 0 0.09465" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.2"/>
  </joint>
  <link name="wrist_3_link">
    <inertial><origin xyz="0 0.0411 0" rpy="1.5707963267948966 0 0"/><mass value="0.1879"/>
      <inertia ixx="8.46959e-05" ixy="0" ixz="0" iyy="8.46959e-05" iyz="0" izz="0.000132117"/></inertial>
  </link>
  <joint name="ee_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/><child link="ee_link"/>
    <origin xyz="0 0.0823 0" rpy="0 0 1.5707963267948966"/>
  </joint>
  <link name="ee_link"/>
</robot>
