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
