//! Shared helpers for the robot crate's tests: the shipped models and a seeded
//! random source (xorshift), so every test is reproducible.
#![allow(dead_code)]

use robot::Model;
use robot::spec::RobotSpec;

pub fn load(name: &str) -> RobotSpec {
    let path = format!("{}/../config/robots/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    RobotSpec::parse(&text, &path).unwrap()
}

pub fn arm() -> Model<3> {
    load("arm.toml").chain.into_model::<3>().unwrap()
}

pub fn snake() -> Model<10> {
    load("snake.toml").chain.into_model::<10>().unwrap()
}

/// A shipped URDF robot, to `tip` (or the automatic tip).
pub fn urdf<const N: usize>(name: &str, tip: Option<&str>) -> Model<N> {
    let path = format!("{}/../config/robots/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    RobotSpec::parse_with_tip(&text, &path, tip).unwrap().chain.into_model::<N>().unwrap()
}

/// The 6-joint UR5-like arm (axes along y and z, rpy origins, turned inertial frames).
pub fn ur5() -> Model<6> {
    urdf("ur5-like.urdf", None)
}

/// The 7-joint Panda-like arm to its tool point (continuous joints; gripper locked).
pub fn panda() -> Model<7> {
    urdf("panda-like.urdf", Some("panda_hand_tcp"))
}

/// The Panda-like file's automatic chain: to the left finger, a prismatic 8th joint.
pub fn panda_finger() -> Model<8> {
    urdf("panda-like.urdf", None)
}

/// The 3-joint SCARA-like arm (revolute, revolute, prismatic along -z).
pub fn scara() -> Model<3> {
    urdf("scara-like.urdf", None)
}

#[allow(unused_imports)]
pub use robot::rng::XorShift as Rng;

pub fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol * (1.0 + b.abs()), "{what}: {a} vs {b} (tol {tol})");
}

/// A two-joint arm: a revolute joint about y (rpy origin), a prismatic joint along x,
/// a fixed tool, and a finger joint off the chain.
pub const TWO_JOINT_ARM: &str = r#"<?xml version="1.0"?>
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
"#;
