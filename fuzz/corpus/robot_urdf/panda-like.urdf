<?xml version="1.0"?>
<!-- A 7-joint Panda-like redundant arm with a two-finger gripper. Kinematics: Franka
     Emika's published Panda parameters (d1 = 0.333, d3 = 0.316, a4 = 0.0825,
     a5 = -0.0825, d5 = 0.384, a7 = 0.088, flange 0.107 m) laid out as franka_description
     does (rpy origins, every axis z). Link masses: the Panda's identified masses (Gaz et
     al., RA-L 2019). Centres of mass and inertias: cylinders and boxes chosen here (an
     approximation, see docs/robots.md). Joints 5 and 7 are continuous here (the real
     Panda limits them) so that the chain has continuous joints. The gripper's two
     fingers are prismatic, the right one mimics the left; they are off the arm's chain
     (tip `panda_hand_tcp`). -->
<robot name="panda-like">
  <link name="panda_link0">
    <inertial><origin xyz="-0.04 0 0.06"/><mass value="2.9"/>
      <inertia ixx="0.008" ixy="0" ixz="0" iyy="0.012" iyz="0" izz="0.012"/></inertial>
  </link>
  <joint name="panda_joint1" type="revolute">
    <parent link="panda_link0"/><child link="panda_link1"/>
    <origin xyz="0 0 0.333" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <link name="panda_link1">
    <inertial><origin xyz="0 -0.04 -0.05" rpy="0.3 0 0"/><mass value="4.970684"/>
      <inertia ixx="0.0303626" ixy="0" ixz="0" iyy="0.0303626" iyz="0" izz="0.00894723"/></inertial>
  </link>
  <joint name="panda_joint2" type="revolute">
    <parent link="panda_link1"/><child link="panda_link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" effort="87" velocity="2.175"/>
  </joint>
  <link name="panda_link2">
    <inertial><origin xyz="0 -0.07 0.03" rpy="1.5707963267948966 0 0"/><mass value="0.646926"/>
      <inertia ixx="0.00273865" ixy="0" ixz="0" iyy="0.00273865" iyz="0" izz="0.00116447"/></inertial>
  </link>
  <joint name="panda_joint3" type="revolute">
    <parent link="panda_link2"/><child link="panda_link3"/>
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <link name="panda_link3">
    <inertial><origin xyz="0.04 0.02 -0.07"/><mass value="3.228604"/>
      <inertia ixx="0.0136678" ixy="0" ixz="0" iyy="0.0136678" iyz="0" izz="0.00581149"/></inertial>
  </link>
  <joint name="panda_joint4" type="revolute">
    <parent link="panda_link3"/><child link="panda_link4"/>
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" effort="87" velocity="2.175"/>
  </joint>
  <link name="panda_link4">
    <!-- A full tensor (products of inertia), in a turned frame. -->
    <inertial><origin xyz="-0.05 0.05 0.03" rpy="1.5707963267948966 0 0.2"/><mass value="3.587895"/>
      <inertia ixx="0.0151888" ixy="0.002" ixz="-0.001" iyy="0.0151888" iyz="0.0015" izz="0.00645821"/></inertial>
  </link>
  <joint name="panda_joint5" type="continuous">
    <parent link="panda_link4"/><child link="panda_link5"/>
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit effort="12" velocity="2.61"/>
  </joint>
  <link name="panda_link5">
    <inertial><origin xyz="0 0.04 -0.11"/><mass value="1.225946"/>
      <inertia ixx="0.00996081" ixy="0" ixz="0" iyy="0.00996081" iyz="0" izz="0.00153243"/></inertial>
  </link>
  <joint name="panda_joint6" type="revolute">
    <parent link="panda_link5"/><child link="panda_link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" effort="12" velocity="2.61"/>
  </joint>
  <link name="panda_link6">
    <inertial><origin xyz="0.05 -0.01 0.01" rpy="0 1.5707963267948966 0"/><mass value="1.666555"/>
      <inertia ixx="0.00416639" ixy="0" ixz="0" iyy="0.00416639" iyz="0" izz="0.00208319"/></inertial>
  </link>
  <joint name="panda_joint7" type="continuous">
    <parent link="panda_link6"/><child link="panda_link7"/>
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit effort="12" velocity="2.61"/>
  </joint>
  <link name="panda_link7">
    <inertial><origin xyz="0 0 0.08"/><mass value="0.735522"/>
      <inertia ixx="0.00107264" ixy="0" ixz="0" iyy="0.00107264" iyz="0" izz="0.000919402"/></inertial>
  </link>
  <joint name="panda_joint8" type="fixed">
    <parent link="panda_link7"/><child link="panda_link8"/>
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
  </joint>
  <link name="panda_link8"/>
  <joint name="panda_hand_joint" type="fixed">
    <parent link="panda_link8"/><child link="panda_hand"/>
    <origin xyz="0 0 0" rpy="0 0 -0.7853981633974483"/>
  </joint>
  <link name="panda_hand">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/hand.dae"/></geometry></visual>
    <inertial><origin xyz="0 0 0.03"/><mass value="0.73"/>
      <inertia ixx="0.00273142" ixy="0" ixz="0" iyy="0.000450167" iyz="0" izz="0.00258542"/></inertial>
  </link>
  <joint name="panda_hand_tcp_joint" type="fixed">
    <parent link="panda_hand"/><child link="panda_hand_tcp"/>
    <origin xyz="0 0 0.1034" rpy="0 0 0"/>
  </joint>
  <link name="panda_hand_tcp"/>
  <joint name="panda_finger_joint1" type="prismatic">
    <parent link="panda_hand"/><child link="panda_leftfinger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.04" effort="20" velocity="0.2"/>
  </joint>
  <link name="panda_leftfinger">
    <inertial><origin xyz="0 0.01 0.02"/><mass value="0.015"/>
      <inertia ixx="3.625e-06" ixy="0" ixz="0" iyy="3.625e-06" iyz="0" izz="1e-06"/></inertial>
  </link>
  <joint name="panda_finger_joint2" type="prismatic">
    <parent link="panda_hand"/><child link="panda_rightfinger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="0.04" effort="20" velocity="0.2"/>
    <mimic joint="panda_finger_joint1"/>
  </joint>
  <link name="panda_rightfinger">
    <inertial><origin xyz="0 -0.01 0.02"/><mass value="0.015"/>
      <inertia ixx="3.625e-06" ixy="0" ixz="0" iyy="3.625e-06" iyz="0" izz="1e-06"/></inertial>
  </link>
</robot>
