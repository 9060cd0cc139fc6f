//! Joints off the chain: where they are locked (zero, or the middle of their limits;
//! a mimic finger the same way) and the mass, centre of mass and inertia their links
//! add to the chain body they hang from, against a hand computation (parallel-axis
//! theorem, rotated inertial frames) that uses none of the reader's code. These run
//! without Pinocchio.

mod common;
use common::*;
use glam::{DMat3, DVec3};
use robot::kinematics::forward_kinematics;
use robot::spec::RobotSpec;
use robot::{Data, JVec, Model};

const LABEL: &str = "lock.urdf";

/// The tests' two-joint arm (`common::TWO_JOINT_ARM`: revolute about y of an rpy-turned
/// frame, then prismatic along x) with its finger on `l1` off the chain replaced:
/// `FINGER` is the finger joint, its link as below.
fn template() -> String {
    let at = TWO_JOINT_ARM.find("  <joint name=\"finger\"").expect("the arm has a finger joint");
    format!("{}{FINGER_LINK}", &TWO_JOINT_ARM[..at])
}

const FINGER_LINK: &str = r#"  FINGER
  <link name="finger_link">
    <inertial>
      <origin xyz="0.03 0 0.01" rpy="0.2 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0002" ixy="0.00001" ixz="0" iyy="0.0003" iyz="0.00002" izz="0.0004"/>
    </inertial>
  </link>
</robot>
"#;

/// The elementary rotations, composed by hand (URDF rpy: `Rz(yaw) Ry(pitch) Rx(roll)`).
fn rpy(roll: f64, pitch: f64, yaw: f64) -> DMat3 {
    DMat3::from_rotation_z(yaw) * DMat3::from_rotation_y(pitch) * DMat3::from_rotation_x(roll)
}

/// Inertia of a point mass `m` at `d` from the reference point: `m (|d|^2 E - d d^T)`.
fn steiner(m: f64, d: DVec3) -> DMat3 {
    let outer = DMat3::from_cols(d * d.x, d * d.y, d * d.z);
    (DMat3::IDENTITY * d.length_squared() - outer) * m
}

/// Mass, centre of mass and inertia about it (in `l1`'s URDF frame) of `l1` plus the
/// finger link, whose frame is at `finger_pos` turned by `finger_rot` in `l1`'s frame.
fn hand_lump(finger_pos: DVec3, finger_rot: DMat3) -> (f64, DVec3, DMat3) {
    let i1 = DMat3::from_cols_array(&[0.01, 0.001, 0.0, 0.001, 0.03, 0.0, 0.0, 0.0, 0.03]);
    let r1 = DMat3::from_rotation_y(0.4);
    let (m1, c1, i1) = (2.0, DVec3::new(0.2, 0.0, 0.0), r1 * i1 * r1.transpose());
    let i_f = DMat3::from_cols_array(&[0.0002, 0.00001, 0.0, 0.00001, 0.0003, 0.00002, 0.0, 0.00002, 0.0004]);
    let rf = finger_rot * DMat3::from_rotation_x(0.2);
    let (mf, cf, i_f) = (0.5, finger_pos + finger_rot * DVec3::new(0.03, 0.0, 0.01), rf * i_f * rf.transpose());
    let m = m1 + mf;
    let c = (c1 * m1 + cf * mf) / m;
    (m, c, i1 + steiner(m1, c1 - c) + i_f + steiner(mf, cf - c))
}

/// Compare chain body 0's lumped inertia with the hand computation, both in the base
/// frame at q = 0 (so the reader's turned body frame does not enter).
fn check_body0(text: &str, expect: (f64, DVec3, DMat3)) {
    let spec = RobotSpec::parse_with_tip(text, LABEL, Some("tool")).unwrap();
    let m: Model<2> = spec.chain.into_model().unwrap();
    let mut d = Data::new(&m);
    forward_kinematics(&m, &mut d, &JVec::zeros());
    let b = d.body[0];
    let link = &m.links[0];
    // l1's URDF frame at q = 0: the joint origin.
    let (l1_rot, l1_pos) = (rpy(0.1, 0.2, 0.3), DVec3::new(0.0, 0.0, 0.5));
    let (mass, c, i) = expect;
    assert_close(link.mass_kg, mass, 1e-15, "lumped mass");
    let (c_model, c_hand) = (b.pos + b.rot * link.com_m, l1_pos + l1_rot * c);
    assert!((c_model - c_hand).length() < 1e-14, "centre of mass {c_model:?} vs {c_hand:?}");
    let i_model = b.rot * link.inertia_kg_m2 * b.rot.transpose();
    let i_hand = l1_rot * i * l1_rot.transpose();
    let diff = (i_model - i_hand).to_cols_array().iter().fold(0.0f64, |a, e| a.max(e.abs()));
    assert!(diff < 1e-15, "inertia about the centre of mass {i_model:?} vs {i_hand:?} ({diff:e})");
}

#[test]
fn a_prismatic_finger_locked_mid_limits_is_lumped_by_the_parallel_axis_theorem() {
    // Zero is outside [0.01, 0.03] m: locked at 0.02 m along y of its turned frame.
    let finger = r#"<joint name="finger" type="prismatic">
    <parent link="l1"/><child link="finger_link"/>
    <origin xyz="0.1 0.05 0" rpy="0.3 0 0.5"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.01" upper="0.03" effort="1" velocity="1"/>
  </joint>"#;
    let text = template().replace("FINGER", finger);
    let spec = RobotSpec::parse_with_tip(&text, LABEL, Some("tool")).unwrap();
    let l = &spec.info.locked[0];
    assert_eq!(
        (l.name.as_str(), l.kind.as_str(), l.value, l.why),
        ("finger", "prismatic", 0.02, "middle of its limits")
    );
    assert_eq!((l.mass_kg, l.into.as_deref()), (0.5, Some("l1")));
    let r = rpy(0.3, 0.0, 0.5);
    check_body0(&text, hand_lump(DVec3::new(0.1, 0.05, 0.0) + r * DVec3::new(0.0, 0.02, 0.0), r));
}

#[test]
fn a_revolute_finger_locked_mid_limits_turns_its_inertia() {
    // Zero is outside [0.2, 0.6] rad: locked at 0.4 rad about the joint's z axis.
    let finger = r#"<joint name="finger" type="revolute">
    <parent link="l1"/><child link="finger_link"/>
    <origin xyz="0.1 0.05 0" rpy="0.3 0 0.5"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.2" upper="0.6" effort="1" velocity="1"/>
  </joint>"#;
    let text = template().replace("FINGER", finger);
    let spec = RobotSpec::parse_with_tip(&text, LABEL, Some("tool")).unwrap();
    let l = &spec.info.locked[0];
    assert_eq!((l.kind.as_str(), l.value, l.why), ("revolute", 0.4, "middle of its limits"));
    let r = rpy(0.3, 0.0, 0.5) * DMat3::from_rotation_z(0.4);
    check_body0(&text, hand_lump(DVec3::new(0.1, 0.05, 0.0), r));
}

#[test]
fn a_finger_whose_limits_hold_zero_is_locked_at_zero() {
    let finger = r#"<joint name="finger" type="prismatic">
    <parent link="l1"/><child link="finger_link"/>
    <origin xyz="0.1 0.05 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.01" upper="0.03" effort="1" velocity="1"/>
  </joint>"#;
    let text = template().replace("FINGER", finger);
    let spec = RobotSpec::parse_with_tip(&text, LABEL, Some("tool")).unwrap();
    assert_eq!((spec.info.locked[0].value, spec.info.locked[0].why), (0.0, "zero"));
    check_body0(&text, hand_lump(DVec3::new(0.1, 0.05, 0.0), DMat3::IDENTITY));
}

#[test]
fn the_panda_gripper_and_its_mimic_finger_are_locked_at_zero_into_the_last_link() {
    let spec = load_with_tip("panda-like.urdf", Some("panda_hand_tcp"));
    let locked: Vec<_> = spec
        .info
        .locked
        .iter()
        .map(|l| (l.name.as_str(), l.kind.as_str(), l.value, l.why, l.into.as_deref()))
        .collect();
    assert_eq!(
        locked,
        [
            ("panda_finger_joint1", "prismatic", 0.0, "zero", Some("panda_link7")),
            ("panda_finger_joint2", "prismatic (mimic)", 0.0, "zero", Some("panda_link7")),
        ]
    );
    for l in &spec.info.locked {
        assert_close(l.mass_kg, 0.015, 1e-15, &l.name);
    }
    // On the automatic chain (to the left finger) only the mimic finger is locked, into
    // the body the hand rides on.
    let spec = load_with_tip("panda-like.urdf", None);
    assert_eq!(spec.info.tip, "panda_leftfinger");
    let l: Vec<_> = spec.info.locked.iter().map(|l| (l.name.as_str(), l.kind.as_str(), l.into.as_deref())).collect();
    assert_eq!(l, [("panda_finger_joint2", "prismatic (mimic)", Some("panda_link7"))]);
}

#[test]
fn the_panda_hand_body_carries_both_fingers_at_zero_opening() {
    // The last body of the 7-joint chain carries link 7, the hand and both fingers;
    // the 8-joint chain's link 7 carries the same minus the left finger. The fingers
    // sit at the hand's origin + (0, +-0.01, 0.0584 + 0.02) at zero opening, so the
    // difference of the first moments about the last joint's origin is the left
    // finger's, in the hand's frame turned into the base frame.
    let arm = load_with_tip("panda-like.urdf", Some("panda_hand_tcp"));
    let with_finger = load_with_tip("panda-like.urdf", None);
    let (a, b) = (&arm.chain.links[6], &with_finger.chain.links[6]);
    assert_close(a.mass_kg - b.mass_kg, 0.015, 1e-13, "the left finger's mass");
    let m7: Model<7> = arm.chain.clone().into_model().unwrap();
    let m8: Model<8> = with_finger.chain.clone().into_model().unwrap();
    let (mut d7, mut d8) = (Data::new(&m7), Data::new(&m8));
    forward_kinematics(&m7, &mut d7, &JVec::zeros());
    forward_kinematics(&m8, &mut d8, &JVec::zeros());
    let moment = |d: &[robot::Pose], l: &robot::LinkInertia| (d[6].pos + d[6].rot * l.com_m) * l.mass_kg;
    let left_finger_moment = moment(&d7.body, a) - moment(&d8.body, b);
    // The left finger's own first moment, from its link frame (the 8th body at q = 0)
    // and its inertial origin (0, 0.01, 0.02).
    let f = d8.body[7];
    let tcp = forward_kinematics(&m7, &mut d7, &JVec::zeros());
    let hand_rot = tcp.rot; // The TCP frame is the hand's, moved along its z only.
    let expect = (f.pos + hand_rot * DVec3::new(0.0, 0.01, 0.02)) * 0.015;
    assert!((left_finger_moment - expect).length() < 1e-13, "{left_finger_moment:?} vs {expect:?}");
}

fn load_with_tip(name: &str, tip: Option<&str>) -> RobotSpec {
    let path = format!("{}/../config/robots/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    RobotSpec::parse_with_tip(&text, &path, tip).unwrap()
}
