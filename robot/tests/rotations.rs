//! The seed's Question 2 as property tests: every rotation the library builds (from
//! Euler angles, axis-angle, quaternions, and every body frame of the DH chains and of
//! the URDF arms) is proper orthogonal (`R^T R = I`, `det R = 1`), preserves lengths and
//! distances, and the constructors and the logarithm agree with each other. The body
//! frames of the URDF arms are also checked against the URDF's own chain composition
//! (origins, then the rotation about or the shift along each joint's axis), read from
//! the file here without the crate's reader.

use glam::{DMat3, DQuat, DVec3};
use proptest::prelude::*;
use robot::kinematics::forward_kinematics;
use robot::spatial::{Pose, rot_from_axis_angle, rot_from_euler_zyx, rot_from_quat, rot_log, rotation_defect, skew};
use robot::spec::RobotSpec;
use robot::{Data, JVec, JointKind, Model};
use std::f64::consts::PI;
use std::sync::LazyLock;

/// Tolerance of the matrix identities (dimensionless; rotations are O(1)).
const TOL: f64 = 1e-12;

fn load<const N: usize>(name: &str) -> Model<N> {
    let path = format!("{}/../config/robots/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    RobotSpec::parse(&text, &path).unwrap().chain.into_model::<N>().unwrap()
}

static ARM: LazyLock<Model<3>> = LazyLock::new(|| load("arm.toml"));
static SNAKE: LazyLock<Model<10>> = LazyLock::new(|| load("snake.toml"));
static UR5: LazyLock<Urdf<6>> = LazyLock::new(|| Urdf::load("ur5-like.urdf", None));
static PANDA: LazyLock<Urdf<7>> = LazyLock::new(|| Urdf::load("panda-like.urdf", Some("panda_hand_tcp")));
static SCARA: LazyLock<Urdf<3>> = LazyLock::new(|| Urdf::load("scara-like.urdf", None));

/// A shipped URDF arm: its text, its model and the reader's body-in-link rotations.
struct Urdf<const N: usize> {
    text: String,
    tip: String,
    model: Model<N>,
    body_in_link: Vec<DMat3>,
}

impl<const N: usize> Urdf<N> {
    fn load(name: &str, tip: Option<&str>) -> Self {
        let path = format!("{}/../config/robots/{name}", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(&path).unwrap();
        let spec = RobotSpec::parse_with_tip(&text, &path, tip).unwrap();
        let body_in_link = spec.info.joints.iter().map(|j| j.body_in_link).collect();
        Urdf { tip: spec.info.tip.clone(), model: spec.chain.into_model::<N>().unwrap(), body_in_link, text }
    }
}

/// `xyz` or `rpy` of an element (zeros when absent), read here.
fn triple(node: Option<roxmltree::Node>, attr: &str, default: [f64; 3]) -> DVec3 {
    let Some(v) = node.and_then(|n| n.attribute(attr)) else { return DVec3::from_array(default) };
    let n: Vec<f64> = v.split_whitespace().map(|x| x.parse().unwrap()).collect();
    DVec3::new(n[0], n[1], n[2])
}

/// The URDF's own frames at `q` (chain joints in order root to tip): the frame of the
/// child link of each movable joint, and the tip link's. Composed from the text:
/// `origin (Rz(yaw) Ry(pitch) Rx(roll), xyz)`, then `Rot(axis, q)` or `Trans(axis q)`.
fn urdf_frames(text: &str, tip: &str, q: &[f64]) -> (Vec<Pose>, Pose) {
    let doc = roxmltree::Document::parse(text).unwrap();
    let joints: Vec<roxmltree::Node> = doc.root_element().children().filter(|n| n.has_tag_name("joint")).collect();
    let link_of = |j: &roxmltree::Node, end: &str| {
        j.children().find(|c| c.has_tag_name(end)).and_then(|c| c.attribute("link")).unwrap().to_string()
    };
    let mut path = Vec::new();
    let mut link = tip.to_string();
    while let Some(j) = joints.iter().find(|j| link_of(j, "child") == link) {
        path.push(*j);
        link = link_of(j, "parent");
    }
    path.reverse();
    let (mut t, mut frames, mut i) = (Pose::IDENTITY, Vec::new(), 0);
    for j in path {
        let origin = j.children().find(|c| c.has_tag_name("origin"));
        let (xyz, rpy) = (triple(origin, "xyz", [0.0; 3]), triple(origin, "rpy", [0.0; 3]));
        let rot = DMat3::from_rotation_z(rpy.z) * DMat3::from_rotation_y(rpy.y) * DMat3::from_rotation_x(rpy.x);
        t = t.mul(&Pose { rot, pos: xyz });
        let axis = triple(j.children().find(|c| c.has_tag_name("axis")), "xyz", [1.0, 0.0, 0.0]).normalize();
        let motion = match j.attribute("type").unwrap() {
            "revolute" | "continuous" => Pose { rot: DMat3::from_axis_angle(axis, q[i]), pos: DVec3::ZERO },
            "prismatic" => Pose { rot: DMat3::IDENTITY, pos: axis * q[i] },
            _ => continue,
        };
        t = t.mul(&motion);
        frames.push(t);
        i += 1;
    }
    assert_eq!(i, q.len(), "the chain to `{tip}` has {} movable joints", q.len());
    (frames, t)
}

/// [`check_chain`], then each body frame against the URDF's own link frame: the same
/// origin, and the body's orientation is the link's times the reader's constant turn
/// (a rotation whose z is the joint's axis, so the joint turns or slides about z).
fn check_urdf<const N: usize>(arm: &Urdf<N>, q: &JVec<N>, p1: DVec3, p2: DVec3) -> Result<(), TestCaseError> {
    check_chain(&arm.model, q, p1, p2)?;
    let mut data = Data::new(&arm.model);
    let tool = forward_kinematics(&arm.model, &mut data, q);
    let (links, tip) = urdf_frames(&arm.text, &arm.tip, q.as_slice());
    for (i, (body, link)) in data.body.iter().zip(&links).enumerate() {
        let turn = arm.body_in_link[i];
        check_rotation(turn, p1, p1, p2)?;
        prop_assert!((body.pos - link.pos).length() < 1e-12, "body {i} origin {:?} vs URDF {:?}", body.pos, link.pos);
        prop_assert!(max_abs(body.rot - link.rot * turn) < 1e-12, "body {i} orientation vs URDF link * turn");
    }
    prop_assert!((tool.pos - tip.pos).length() < 1e-12 && max_abs(tool.rot - tip.rot) < 1e-12, "tool vs URDF tip");
    Ok(())
}

/// Joint values within each joint's limits (+/- 2 pi where it has none).
fn within_limits<const N: usize>(model: &Model<N>, u: [f64; N]) -> JVec<N> {
    JVec::from_fn(|i, _| {
        let l = &model.joints[i].limit;
        let (lo, hi) = (l.lower_rad.max(-2.0 * PI), l.upper_rad.min(2.0 * PI));
        lo + (hi - lo) * u[i]
    })
}

fn max_abs(m: DMat3) -> f64 {
    m.x_axis.abs().max_element().max(m.y_axis.abs().max_element()).max(m.z_axis.abs().max_element())
}

/// The four properties of a rotation, checked on the vectors `v`, `p1`, `p2` (m).
fn check_rotation(r: DMat3, v: DVec3, p1: DVec3, p2: DVec3) -> Result<(), TestCaseError> {
    let e = max_abs(r.transpose() * r - DMat3::IDENTITY);
    prop_assert!(e < TOL, "R^T R - I = {e:e} for {r:?}");
    let d = r.determinant();
    prop_assert!((d - 1.0).abs() < TOL, "det R = {d}");
    prop_assert!(rotation_defect(r) < TOL);
    let (lv, lrv) = (v.length(), (r * v).length());
    prop_assert!((lrv - lv).abs() <= TOL * (1.0 + lv), "|Rv| = {lrv}, |v| = {lv}");
    let (d0, d1) = ((p1 - p2).length(), (r * p1 - r * p2).length());
    prop_assert!((d1 - d0).abs() <= TOL * (1.0 + p1.length() + p2.length()), "|Rp1 - Rp2| = {d1}, |p1 - p2| = {d0}");
    Ok(())
}

/// Quaternion to matrix by the textbook formula (independent of glam's).
fn quat_matrix(w: f64, x: f64, y: f64, z: f64) -> DMat3 {
    let n = (w * w + x * x + y * y + z * z).sqrt();
    let (w, x, y, z) = (w / n, x / n, y / n, z / n);
    DMat3::from_cols(
        DVec3::new(1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z), 2.0 * (x * z - w * y)),
        DVec3::new(2.0 * (x * y - w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z + w * x)),
        DVec3::new(2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)),
    )
}

/// The quaternion of a rotation by `angle` (rad) about the unit `axis`.
fn quat_from_axis_angle(axis: DVec3, angle: f64) -> DQuat {
    let (s, c) = (angle / 2.0).sin_cos();
    DQuat::from_xyzw(axis.x * s, axis.y * s, axis.z * s, c)
}

fn vec3(range: f64) -> impl Strategy<Value = DVec3> {
    prop::array::uniform3(-range..range).prop_map(DVec3::from_array)
}

/// A unit axis (from a vector kept away from zero).
fn axis() -> impl Strategy<Value = DVec3> {
    vec3(1.0).prop_filter("axis too short", |v| v.length() > 1e-3).prop_map(DVec3::normalize)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn euler_zyx_is_a_rotation(yaw in -2.0 * PI..2.0 * PI, pitch in -2.0 * PI..2.0 * PI, roll in -2.0 * PI..2.0 * PI,
                               v in vec3(100.0), p1 in vec3(100.0), p2 in vec3(100.0)) {
        let r = rot_from_euler_zyx(yaw, pitch, roll);
        check_rotation(r, v, p1, p2)?;
        // Intrinsic Z-Y-X is the product of the three elementary rotations, whichever way built.
        let by_axis = rot_from_axis_angle(DVec3::Z, yaw) * rot_from_axis_angle(DVec3::Y, pitch)
            * rot_from_axis_angle(DVec3::X, roll);
        prop_assert!(max_abs(r - by_axis) < TOL);
        let q = quat_from_axis_angle(DVec3::Z, yaw) * quat_from_axis_angle(DVec3::Y, pitch)
            * quat_from_axis_angle(DVec3::X, roll);
        prop_assert!(max_abs(r - rot_from_quat(q)) < TOL);
        prop_assert!(max_abs(r - quat_matrix(q.w, q.x, q.y, q.z)) < TOL);
    }

    #[test]
    fn axis_angle_is_a_rotation_and_agrees_with_quaternions(k in axis(), angle in -3.0 * PI..3.0 * PI,
                                                             v in vec3(100.0), p1 in vec3(100.0), p2 in vec3(100.0)) {
        let r = rot_from_axis_angle(k, angle);
        check_rotation(r, v, p1, p2)?;
        // The axis is fixed and the rotation is by `angle` about it (right hand).
        prop_assert!((r * k - k).length() < TOL);
        let q = quat_from_axis_angle(k, angle);
        prop_assert!(max_abs(r - rot_from_quat(q)) < TOL, "Rodrigues vs quaternion");
        prop_assert!(max_abs(r - quat_matrix(q.w, q.x, q.y, q.z)) < TOL, "Rodrigues vs textbook quaternion");
        prop_assert!(max_abs(r - DMat3::from_axis_angle(k, angle)) < TOL, "Rodrigues vs glam");
        // The axis need not be unit: the constructor normalises it.
        prop_assert!(max_abs(r - rot_from_axis_angle(k * 7.5, angle)) < TOL);
        // Trace = 1 + 2 cos(angle).
        let tr = r.x_axis.x + r.y_axis.y + r.z_axis.z;
        prop_assert!((tr - (1.0 + 2.0 * angle.cos())).abs() < TOL);
    }

    #[test]
    fn quaternion_is_a_rotation(w in -1.0..1.0f64, x in -1.0..1.0f64, y in -1.0..1.0f64, z in -1.0..1.0f64,
                                v in vec3(100.0), p1 in vec3(100.0), p2 in vec3(100.0)) {
        prop_assume!((w * w + x * x + y * y + z * z).sqrt() > 1e-3);
        let q = DQuat::from_xyzw(x, y, z, w);
        let r = rot_from_quat(q);
        check_rotation(r, v, p1, p2)?;
        prop_assert!(max_abs(r - quat_matrix(w, x, y, z)) < TOL);
        // q and -q are the same rotation; scale does not matter.
        prop_assert!(max_abs(r - rot_from_quat(-q)) < TOL);
        prop_assert!(max_abs(r - rot_from_quat(q * 3.0)) < TOL);
        // Its axis-angle form (w >= 0 hemisphere) gives the same matrix by Rodrigues.
        let qn = if q.w < 0.0 { -q.normalize() } else { q.normalize() };
        let s = DVec3::new(qn.x, qn.y, qn.z).length();
        prop_assume!(s > 1e-6);
        let angle = 2.0 * s.atan2(qn.w);
        let k = DVec3::new(qn.x, qn.y, qn.z) / s;
        prop_assert!(max_abs(r - rot_from_axis_angle(k, angle)) < TOL);
        prop_assert!((rot_log(r) - k * angle).length() < 1e-9, "log {:?} vs {:?}", rot_log(r), k * angle);
    }

    #[test]
    fn log_inverts_exp(k in axis(), angle in 0.0..PI - 1e-6) {
        let w = k * angle;
        let got = rot_log(rot_from_axis_angle(k, angle));
        prop_assert!((got - w).length() < 1e-9, "log(exp({w:?})) = {got:?}");
        // First order: exp(w) = I + [w]x + O(|w|^2) for small w.
        let small = k * 1e-7;
        let r = rot_from_axis_angle(k, 1e-7);
        prop_assert!(max_abs(r - DMat3::IDENTITY - skew(small)) < 1e-13);
        prop_assert!((rot_log(r) - small).length() < 1e-14);
    }

    #[test]
    fn exp_inverts_log(yaw in -PI..PI, pitch in -PI..PI, roll in -PI..PI) {
        // Any rotation, including ones near a half turn, where the axis sign is ambiguous.
        let r = rot_from_euler_zyx(yaw, pitch, roll);
        let w = rot_log(r);
        prop_assert!(w.length() <= PI + 1e-12);
        let back = if w.length() < 1e-300 { DMat3::IDENTITY } else { rot_from_axis_angle(w, w.length()) };
        prop_assert!(max_abs(back - r) < 1e-9, "exp(log R) vs R: {back:?} vs {r:?}");
    }

    #[test]
    fn arm_body_frames_are_rotations(q in prop::array::uniform3(-2.0 * PI..2.0 * PI),
                                     p1 in vec3(10.0), p2 in vec3(10.0)) {
        check_chain(&ARM, &JVec::from(q), p1, p2)?;
    }

    #[test]
    fn snake_body_frames_are_rotations(q in prop::array::uniform10(-2.0 * PI..2.0 * PI),
                                       p1 in vec3(10.0), p2 in vec3(10.0)) {
        check_chain(&SNAKE, &JVec::from(q), p1, p2)?;
    }

    #[test]
    fn ur5_body_frames_are_its_urdf_link_frames(u in prop::array::uniform6(0.0..1.0f64),
                                                p1 in vec3(10.0), p2 in vec3(10.0)) {
        check_urdf(&UR5, &within_limits(&UR5.model, u), p1, p2)?;
    }

    #[test]
    fn panda_body_frames_are_its_urdf_link_frames(u in prop::array::uniform7(0.0..1.0f64),
                                                  p1 in vec3(10.0), p2 in vec3(10.0)) {
        check_urdf(&PANDA, &within_limits(&PANDA.model, u), p1, p2)?;
    }

    #[test]
    fn scara_body_frames_are_its_urdf_link_frames(u in prop::array::uniform3(0.0..1.0f64),
                                                  p1 in vec3(10.0), p2 in vec3(10.0)) {
        prop_assert_eq!(SCARA.model.joints[2].kind, JointKind::Prismatic);
        check_urdf(&SCARA, &within_limits(&SCARA.model, u), p1, p2)?;
    }
}

/// Every body frame and the tool frame of `model` at `q`: rotation blocks are
/// rotations, the poses are rigid (distances between points kept), and each body
/// frame is its parent's times the joint placement times `Rz(q_i)` (revolute) or the
/// shift `q_i` along z (prismatic).
fn check_chain<const N: usize>(model: &Model<N>, q: &JVec<N>, p1: DVec3, p2: DVec3) -> Result<(), TestCaseError> {
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, q);
    let mut parent = Pose::IDENTITY;
    for (i, body) in data.body.iter().chain([&data.tool]).enumerate() {
        check_rotation(body.rot, p1, p1, p2)?;
        let (a, b) = (body.transform_point(p1), body.transform_point(p2));
        prop_assert!(((a - b).length() - (p1 - p2).length()).abs() < 1e-11, "frame {i} is not rigid");
        // The joint axis is a unit vector.
        prop_assert!((body.rot.z_axis.length() - 1.0).abs() < TOL);
        let expect = if i < N {
            let motion = match model.joints[i].kind {
                JointKind::Revolute => Pose { rot: rot_from_axis_angle(DVec3::Z, q[i]), pos: DVec3::ZERO },
                JointKind::Prismatic => Pose::translation(DVec3::Z * q[i]),
            };
            parent.mul(&model.joints[i].placement).mul(&motion)
        } else {
            parent.mul(&model.tool)
        };
        prop_assert!(max_abs(body.rot - expect.rot) < 1e-11, "frame {i} rotation");
        prop_assert!((body.pos - expect.pos).length() < 1e-11, "frame {i} origin");
        parent = *body;
    }
    Ok(())
}
