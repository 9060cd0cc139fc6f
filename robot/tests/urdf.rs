//! The URDF reader: every rejected file names the file, the line and the element or
//! attribute; joint kinds, axes, origins, lumping and locking give the numbers an
//! independent construction gives; the seed's arm round-trips through URDF to the
//! same model hash.

mod common;
use common::*;
use glam::DVec3;
use robot::dynamics::crba::crba;
use robot::dynamics::gravity::gravity;
use robot::kinematics::forward_kinematics;
use robot::spec::urdf_write::to_urdf;
use robot::spec::{RobotSpec, SpecError};
use robot::{Data, JVec, JointKind, Model};

const LABEL: &str = "test.urdf";

const BASE: &str = common::TWO_JOINT_ARM;

fn edit(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "`{from}` not in the text");
    text.replacen(from, to, 1)
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).map(|i| i + 1).expect("needle")
}

/// Parse `text` (to the tool), expecting an error on the line holding `needle`, whose
/// element path ends in `field`.
fn rejected(text: &str, needle: &str, field: &str) -> SpecError {
    let e = RobotSpec::parse_with_tip(text, LABEL, Some("tool")).expect_err("the file should be rejected");
    assert_eq!(e.file, LABEL, "{e}");
    assert_eq!(e.line, line_of(text, needle), "{e}");
    assert!(e.field.ends_with(field), "field `{}` should end in `{field}` ({e})", e.field);
    assert!(e.to_string().starts_with(&format!("{LABEL}:{}:{}: ", e.line, e.column)), "{e}");
    e
}

#[test]
fn base_text_parses_to_its_chain() {
    let spec = RobotSpec::parse_with_tip(BASE, LABEL, Some("tool")).unwrap();
    assert_eq!(spec.info.tip, "tool");
    let names: Vec<&str> = spec.chain.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["j1", "j2"]);
    assert_eq!(spec.chain.joints[1].kind, JointKind::Prismatic);
    assert_eq!(spec.info.joints[0].axis, DVec3::Y, "the axis is normalized");
    assert_eq!(spec.chain.gravity, DVec3::new(0.0, 0.0, -9.81));
    let finger = &spec.info.locked[0];
    assert_eq!((finger.name.as_str(), finger.value, finger.why), ("finger", 0.02, "middle of its limits"));
    assert_eq!(finger.into.as_deref(), Some("l1"));
    // Lumped: l1 carries the finger.
    assert_close(spec.chain.links[0].mass_kg, 2.5, 1e-15, "l1 + finger");
}

#[test]
fn malformed_xml_is_located() {
    let text = edit(BASE, "<child link=\"l2\"/>", "<child link=\"l2\">");
    let e = RobotSpec::parse(&text, LABEL).unwrap_err();
    assert_eq!(e.field, "(xml)");
    assert!(e.message.contains("malformed XML"), "{e}");
    // The message names the element left open and the one that closed it.
    assert!(e.message.contains("'child'") && e.message.contains("'joint'"), "{e}");
    // The unclosed <child> is closed by </joint>: the parser stops at that line.
    let unclosed = line_of(&text, "<child link=\"l2\">");
    let closing = text.lines().enumerate().skip(unclosed).find(|(_, l)| l.contains("</joint>")).map(|(i, _)| i + 1);
    assert_eq!(Some(e.line), closing, "{e}");
}

#[test]
fn undefined_links_and_joints_are_named() {
    let e = rejected(&edit(BASE, "<child link=\"l2\"/>", "<child link=\"nowhere\"/>"), "nowhere", "child/@link");
    assert!(e.message.contains("`nowhere` is not defined"), "{e}");
    let e = rejected(&edit(BASE, "<parent link=\"l1\"/>", "<parent link=\"ghost\"/>"), "ghost", "parent/@link");
    assert!(e.message.contains("`ghost`"), "{e}");
    let text = edit(BASE, "<limit lower=\"0.01\"", "<mimic joint=\"j9\"/><limit lower=\"0.01\"");
    let e = rejected(&text, "j9", "mimic/@joint");
    assert!(e.message.contains("`j9` is not defined"), "{e}");
}

#[test]
fn two_parents_and_loops_are_refused() {
    // finger_link -> l1 makes l1 a child twice.
    let text = edit(BASE, "<child link=\"finger_link\"/>", "<child link=\"l1\"/>");
    let e = RobotSpec::parse_with_tip(&text, LABEL, Some("tool")).unwrap_err();
    assert_eq!(e.line, line_of(&text, "<joint name=\"finger\"") + 2, "{e}");
    assert!(e.field.ends_with("joint[@name=\"finger\"]/child/@link"), "{e}");
    assert!(e.message.contains("two parents (joints `j1` and `finger`)"), "{e}");
    // A loop: base becomes the child of tool, so no link is the root.
    let text = edit(
        BASE,
        "<link name=\"finger_link\">",
        "<joint name=\"back\" type=\"fixed\"><parent link=\"tool\"/><child link=\"base\"/></joint>\n  <link name=\"finger_link\">",
    );
    let e = RobotSpec::parse_with_tip(&text, LABEL, Some("tool")).unwrap_err();
    assert!(e.message.contains("loop (") && e.message.contains("joint `back` closes it, making `base` a child"), "{e}");
    assert_eq!(e.line, line_of(&text, "<joint name=\"back\""), "{e}");
    assert!(e.field.ends_with("joint[@name=\"back\"]"), "{e}");
    // A loop beside a valid root: x -> y -> x hangs from nothing while base stays the
    // only root, so the loop check (not the root check) finds it, at the joint whose
    // child is the loop's first link in the file.
    let pair = concat!(
        "<link name=\"x\"/>\n  <link name=\"y\"/>\n",
        "  <joint name=\"xy\" type=\"fixed\"><parent link=\"x\"/><child link=\"y\"/></joint>\n",
        "  <joint name=\"yx\" type=\"fixed\"><parent link=\"y\"/><child link=\"x\"/></joint>\n",
        "  <link name=\"finger_link\">"
    );
    let text = edit(BASE, "<link name=\"finger_link\">", pair);
    let e = rejected(&text, "<joint name=\"yx\"", "joint[@name=\"yx\"]");
    assert!(e.message.contains("loop (x -> y -> x)") || e.message.contains("loop (y -> x -> y)"), "{e}");
    assert!(e.message.contains("do not reach the root") && e.message.contains("joint `yx` closes it"), "{e}");
    // Two trees.
    let text = edit(BASE, "<link name=\"tool\"/>", "<link name=\"tool\"/>\n  <link name=\"stray\"/>");
    let e = rejected(&text, "stray", "link[@name=\"stray\"]");
    assert!(e.message.contains("base, stray"), "{e}");
}

#[test]
fn bad_mass_properties_are_located() {
    let e = rejected(&edit(BASE, "<mass value=\"2.0\"/>", "<mass value=\"-2.0\"/>"), "-2.0", "mass/@value");
    assert!(e.message.contains("negative"), "{e}");
    let not_psd = edit(BASE, "ixx=\"0.01\" ixy=\"0.001\"", "ixx=\"0.01\" ixy=\"0.05\"");
    let e = rejected(&not_psd, "ixy=\"0.05\"", "inertial/inertia");
    assert!(e.message.contains("positive semidefinite"), "{e}");
    let triangle = edit(BASE, "iyy=\"0.002\" iyz=\"0\" izz=\"0.002\"", "iyy=\"0.002\" iyz=\"0\" izz=\"0.004\"");
    let e = rejected(&triangle, "izz=\"0.004\"", "inertial/inertia");
    assert!(e.message.contains("triangle inequality"), "{e}");
    let e = rejected(&edit(BASE, "<mass value=\"1.0\"/>", "<mass value=\"NaN\"/>"), "NaN", "mass/@value");
    assert!(e.message.contains("finite"), "{e}");
}

#[test]
fn bad_joints_are_located() {
    let e = rejected(
        &edit(BASE, "lower=\"-1.5\" upper=\"1.5\"", "lower=\"1.5\" upper=\"-1.5\""),
        "lower=\"1.5\"",
        "limit/@lower",
    );
    assert!(e.message.contains("above the upper limit"), "{e}");
    let e = rejected(&edit(BASE, "type=\"prismatic\"", "type=\"helical\""), "helical", "joint[@name=\"j2\"]/@type");
    assert!(e.message.contains("unknown joint type `helical`"), "{e}");
    let e = rejected(&edit(BASE, "<axis xyz=\"0 2 0\"/>", "<axis xyz=\"0 0 0\"/>"), "\"0 0 0\"", "axis/@xyz");
    assert!(e.message.contains("zero"), "{e}");
    let e = rejected(&edit(BASE, "rpy=\"0.1 0.2 0.3\"", "rpy=\"0.1 nan 0.3\""), "nan", "origin/@rpy");
    assert!(e.message.contains("finite"), "{e}");
    let e = rejected(&edit(BASE, "xyz=\"0.4 0 0\"", "xyz=\"0.4 0\""), "\"0.4 0\"", "origin/@xyz");
    assert!(e.message.contains("needs 3"), "{e}");
    let e = rejected(
        &edit(BASE, "<limit lower=\"0\" upper=\"0.3\" effort=\"50\" velocity=\"0.5\"/>", ""),
        "<joint name=\"j2\"",
        "joint[@name=\"j2\"]/limit",
    );
    assert!(e.message.contains("needs a <limit"), "{e}");
    // A mimic joint on the chain.
    let e =
        rejected(&edit(BASE, "<axis xyz=\"1 0 0\"/>", "<axis xyz=\"1 0 0\"/><mimic joint=\"j1\"/>"), "<mimic", "mimic");
    assert!(e.message.contains("mimics"), "{e}");
}

/// A chain of `n` revolute joints in a line.
fn long_chain(n: usize) -> String {
    let mut s = String::from("<robot name=\"long\">\n<link name=\"l0\"/>\n");
    for i in 1..=n {
        s += &format!(
            "<joint name=\"j{i}\" type=\"continuous\"><parent link=\"l{}\"/><child link=\"l{i}\"/><origin xyz=\"0.1 0 0\"/><axis xyz=\"0 0 1\"/></joint>\n<link name=\"l{i}\"><inertial><mass value=\"1\"/><inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/></inertial></link>\n",
            i - 1
        );
    }
    s + "</robot>\n"
}

#[test]
fn more_than_twelve_joints_are_refused_at_the_thirteenth() {
    assert_eq!(RobotSpec::parse(&long_chain(12), LABEL).unwrap().chain.dof(), 12);
    let text = long_chain(13);
    let e = RobotSpec::parse(&text, LABEL).unwrap_err();
    assert_eq!(e.line, line_of(&text, "<joint name=\"j13\""), "{e}");
    assert!(e.field.ends_with("joint[@name=\"j13\"]") && e.message.contains("more than 12"), "{e}");
}

#[test]
fn the_tip_is_chosen_or_the_candidates_are_listed() {
    // Without a tip the finger's chain (j1, finger) ties with the tool's (j1, j2); a
    // fixed finger unties them.
    let untied = edit(
        BASE,
        "type=\"prismatic\">\n    <parent link=\"l1\"/>\n    <child link=\"finger_link\"",
        "type=\"fixed\">\n    <parent link=\"l1\"/>\n    <child link=\"finger_link\"",
    );
    assert_eq!(RobotSpec::parse(&untied, LABEL).unwrap().info.tip, "tool");
    let e = RobotSpec::parse_with_tip(BASE, LABEL, Some("nope")).unwrap_err();
    assert!(e.message.contains("`nope` is not defined"), "{e}");
    assert_eq!(RobotSpec::parse_with_tip(BASE, LABEL, Some("finger_link")).unwrap().chain.dof(), 2);
}

#[test]
fn an_ambiguous_tip_lists_the_candidates() {
    let e = RobotSpec::parse(BASE, LABEL).unwrap_err();
    assert!(e.message.contains("`tool`") && e.message.contains("`finger_link`") && e.message.contains("--tip"), "{e}");
}

#[test]
fn a_tip_for_a_toml_robot_is_an_error() {
    let text = std::fs::read_to_string(format!("{}/../config/robots/arm.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let e = RobotSpec::parse_with_tip(&text, "arm.toml", Some("tool")).unwrap_err();
    assert!(e.message.contains("URDF"), "{e}");
}

/// FK of the chain of [`BASE`] (an axis along y of a turned frame, a prismatic joint
/// along x) against the product of the URDF's own transforms.
#[test]
fn any_axis_gives_the_product_of_the_urdf_transforms() {
    let spec = RobotSpec::parse_with_tip(BASE, LABEL, Some("tool")).unwrap();
    let m: Model<2> = spec.chain.into_model().unwrap();
    let mut d = Data::new(&m);
    let mut rng = Rng::new(7);
    for _ in 0..20 {
        let q = JVec::<2>::new(rng.uniform(-1.5, 1.5), rng.uniform(0.0, 0.3));
        let t = forward_kinematics(&m, &mut d, &q);
        // base -> j1 origin -> Ry(q1) -> j2 origin -> Tx(q2) -> tool.
        let r0 = robot::spatial::rot_from_rpy(0.1, 0.2, 0.3);
        let r1 = r0 * glam::DMat3::from_rotation_y(q[0]);
        let p =
            DVec3::new(0.0, 0.0, 0.5) + r1 * (DVec3::new(0.4, 0.0, 0.0) + DVec3::X * q[1] + DVec3::new(0.1, 0.0, 0.0));
        assert!((t.pos - p).length() < 1e-14, "{:?} vs {p:?}", t.pos);
        assert!((t.rot - r1).abs_diff_eq(glam::DMat3::ZERO, 1e-14));
    }
}

#[test]
fn lumped_masses_give_the_hand_computed_gravity_torque() {
    // At q = 0, j1 (axis y of its frame) carries l1 (2 kg at 0.2 m along x, turned
    // inertial frame), the finger (0.5 kg at (0.1, 0.05 + 0.02) m) and l2 (1 kg at
    // 0.4 m): g_1 = -g . (a x sum m (c - o)) with everything in j1's frame.
    let spec = RobotSpec::parse_with_tip(BASE, LABEL, Some("tool")).unwrap();
    let m: Model<2> = spec.chain.into_model().unwrap();
    let mut d = Data::new(&m);
    let g = gravity(&m, &mut d, &JVec::zeros());
    let r0 = robot::spatial::rot_from_rpy(0.1, 0.2, 0.3);
    let moment = DVec3::new(0.2, 0.0, 0.0) * 2.0 + DVec3::new(0.1, 0.07, 0.0) * 0.5 + DVec3::new(0.4, 0.0, 0.0) * 1.0;
    let expect = -DVec3::new(0.0, 0.0, -9.81).dot((r0 * DVec3::Y).cross(r0 * moment));
    assert_close(g[0], expect, 1e-12, "g_1");
    // The prismatic joint along x of j1's frame carries l2: g_2 = -g . x m.
    assert_close(g[1], 9.81 * (r0 * DVec3::X).z * 1.0, 1e-12, "g_2");
    // Total mass: 2 + 0.5 + 1 (the base has none).
    assert_close(m.total_mass_kg(), 3.5, 1e-15, "mass");
    assert!(crba(&m, &mut d, &JVec::zeros()).cholesky().is_some());
}

#[test]
fn the_seed_arm_round_trips_through_urdf_hash_for_hash() {
    let text = std::fs::read_to_string(format!("{}/../config/robots/arm.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let toml = RobotSpec::parse(&text, "arm.toml").unwrap();
    let urdf_text = to_urdf(&toml).unwrap();
    let back = RobotSpec::parse(&urdf_text, "arm.urdf").unwrap();
    let (a, b): (Model<3>, Model<3>) = (toml.chain.into_model().unwrap(), back.chain.into_model().unwrap());
    assert_eq!(a.hash, b.hash);
    assert_eq!(a.hash, 0x0afb_b848_46be_acdc, "the seed arm's hash of before joint kinds existed");
    // The shipped arm.urdf is that export.
    let shipped = std::fs::read_to_string(format!("{}/../config/robots/arm.urdf", env!("CARGO_MANIFEST_DIR"))).unwrap();
    assert_eq!(shipped, urdf_text, "config/robots/arm.urdf is stale: rtbot export urdf config/robots/arm.toml");
    assert_eq!(arm().hash, b.hash);
}

#[test]
fn shipped_urdf_robots_load() {
    let m = ur5();
    assert_eq!(m.joints.iter().filter(|j| j.kind == JointKind::Revolute).count(), 6);
    let p = panda();
    assert!(
        p.joints[4].limit.lower_rad.is_infinite() && p.joints[6].limit.upper_rad.is_infinite(),
        "continuous 5 and 7"
    );
    assert_eq!(panda_finger().joints[7].kind, JointKind::Prismatic);
    // The SCARA's quill moves the tool down by q3 (axis -z).
    let s = scara();
    let mut d = Data::new(&s);
    let z0 = forward_kinematics(&s, &mut d, &JVec::<3>::new(0.3, -0.2, 0.0)).pos.z;
    let z1 = forward_kinematics(&s, &mut d, &JVec::<3>::new(0.3, -0.2, 0.15)).pos.z;
    assert_close(z0 - z1, 0.15, 1e-14, "quill stroke");
    assert_eq!(d.joint_axis(2), DVec3::new(0.0, 0.0, -1.0));
}

#[test]
fn the_fuzz_corpus_loads_or_is_refused_at_a_line_of_its_text() {
    let dir = format!("{}/../fuzz/corpus/robot_urdf", env!("CARGO_MANIFEST_DIR"));
    let mut files = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let bytes = std::fs::read(entry.unwrap().path()).unwrap();
        let Ok(text) = std::str::from_utf8(&bytes) else { continue };
        files += 1;
        if let Err(e) = RobotSpec::parse(text, "corpus.urdf") {
            assert!(e.line >= 1 && e.line <= text.split('\n').count(), "{e}");
        }
    }
    assert!(files >= 6, "the corpus has the shipped robots and the test texts");
}

#[test]
fn sampled_workspace_of_the_scara_lies_in_its_reach() {
    // Arms of 0.325 m and 0.275 m about z at height 0.4 m; the tool is 0.05 m below
    // the quill's end, which strokes 0 to 0.2 m down.
    let s = scara();
    let pts = robot::workspace::sample_tip_positions(&s, 2000, 3).unwrap();
    let (mut r_max, mut z_min, mut z_max) = (0.0f64, f64::INFINITY, f64::NEG_INFINITY);
    for p in &pts {
        r_max = r_max.max(p.x.hypot(p.y));
        z_min = z_min.min(p.z);
        z_max = z_max.max(p.z);
    }
    assert!(r_max <= 0.6 + 1e-12 && r_max > 0.55, "{r_max}");
    assert!(z_max <= 0.35 + 1e-12 && z_min >= 0.15 - 1e-12 && z_max - z_min > 0.18, "{z_min} {z_max}");
    // An unlimited prismatic joint has no sampled range.
    let mut m = s.clone();
    m.joints[2].limit.upper_rad = f64::INFINITY;
    assert!(robot::workspace::sample_tip_positions(&m, 10, 3).is_none());
}

#[test]
fn sampled_workspace_of_the_panda_with_its_continuous_joints_lies_in_its_reach() {
    // Joints 5 and 7 are continuous: sampled on (-pi, pi), not refused as unlimited.
    let p = panda();
    for i in [4, 6] {
        assert_eq!(
            robot::workspace::sample_range(&p, i),
            (-std::f64::consts::PI, std::f64::consts::PI),
            "joint {}",
            i + 1
        );
    }
    let pts = robot::workspace::sample_tip_positions(&p, 4000, 5).expect("every joint has a sampled range");
    // From the shoulder (0.333 m up) the tool point is at most the sum of the link
    // offsets of the file away: 0.316 + 0.0825 + |(0.0825, 0.384)| + 0.088 + 0.107 +
    // 0.1034 m.
    let reach = 0.316 + 0.0825 + 0.0825f64.hypot(0.384) + 0.088 + 0.107 + 0.1034;
    let shoulder = DVec3::new(0.0, 0.0, 0.333);
    let far = pts.iter().map(|x| (*x - shoulder).length()).fold(0.0f64, f64::max);
    assert!(far <= reach + 1e-12 && far > 0.8 * reach, "{far} vs {reach}");
    // Around the base: points on every side (joint 1 spans +-166 deg).
    for (sx, sy) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
        assert!(pts.iter().any(|x| x.x * sx > 0.2 && x.y * sy > 0.2), "quadrant ({sx}, {sy})");
    }
}

#[test]
fn the_snake_keeps_its_hash_of_before_joint_kinds_existed() {
    let text = std::fs::read_to_string(format!("{}/../config/robots/snake.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let m: Model<10> = RobotSpec::parse(&text, "snake.toml").unwrap().chain.into_model().unwrap();
    assert_eq!(m.hash, 0x3370_93b4_7e27_48a7, "the snake's model numbers changed");
}
