//! The scenario file: the shipped default loads with its numbers, and every refused
//! file names the file, the line and the field.

use contract::scenario::{Scenario, ScenarioError};
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn default_text() -> String {
    let arm = root().join("config/robots/arm.toml");
    std::fs::read_to_string(root().join("config/scenarios/default.toml"))
        .unwrap()
        .replace("\"../robots/arm.toml\"", &format!("{:?}", arm.display().to_string()))
}

/// Write `text` as a scenario file of its own and load it.
fn load(tag: &str, text: &str) -> (Result<Scenario, ScenarioError>, PathBuf) {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("scenario-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("s.toml");
    std::fs::write(&path, text).unwrap();
    (Scenario::load(&path), path)
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).expect("the needle is in the text") + 1
}

#[test]
fn the_default_scenario_loads_with_its_numbers() {
    let s = Scenario::load(&root().join("config/scenarios/default.toml")).unwrap();
    assert_eq!(s.rate_hz, 1000.0);
    assert_eq!(s.duration_s, 30.0);
    assert_eq!(s.hardware.watchdog_periods, 20);
    assert_eq!(s.controller.state_timeout_periods, 20);
    assert_eq!(s.start_point.to_array(), [1.70711, 0.0, 1.90711]);
    assert_eq!(s.q_hint.len(), 3);
    assert!((s.q_hint[1] - 45f64.to_radians()).abs() < 1e-15, "q_hint_deg is read in degrees");
    // [verdict] is absent: its defaults hold.
    assert_eq!(s.verdict.max_stale_fraction, 0.005);
}

#[test]
fn the_same_text_from_its_own_folder_loads_the_same() {
    let (s, _) = load("same", &default_text());
    let d = Scenario::load(&root().join("config/scenarios/default.toml")).unwrap();
    let s = s.unwrap();
    assert_eq!((s.rate_hz, s.duration_s, s.start_point), (d.rate_hz, d.duration_s, d.start_point));
}

#[test]
fn an_unknown_key_is_refused_at_its_line_with_its_name() {
    let text = default_text().replace("clik_gain_per_s = 50.0", "clik_gain_per_sec = 50.0");
    let (r, path) = load("unknown", &text);
    let msg = r.expect_err("an unknown key").to_string();
    let line = line_of(&text, "clik_gain_per_sec");
    assert!(msg.contains(&path.display().to_string()), "names the file: {msg}");
    assert!(msg.contains(&format!(":{line}:")), "names line {line}: {msg}");
    assert!(msg.contains("clik_gain_per_sec"), "names the key: {msg}");
}

#[test]
fn a_rate_outside_its_range_is_refused_naming_the_field() {
    let text = default_text().replace("rate_hz = 1000.0", "rate_hz = 50000.0");
    let (r, _) = load("rate", &text);
    let msg = r.expect_err("50 kHz is outside 100..=10000 Hz").to_string();
    assert!(msg.contains("rate_hz"), "{msg}");
    assert!(msg.contains(&format!(":{}:", line_of(&text, "rate_hz = 50000.0"))), "{msg}");
}

#[test]
fn a_scenario_without_a_robot_or_with_a_missing_robot_file_says_so() {
    let text = default_text();
    let no_robot: String = text.lines().filter(|l| !l.starts_with("robot =")).collect::<Vec<_>>().join("\n");
    let msg = load("norobot", &no_robot).0.expect_err("no robot").to_string();
    assert!(msg.contains("missing field `robot`"), "{msg}");
    let gone = text.replace("config/robots/arm.toml", "config/robots/no-such-arm.toml");
    let msg = load("gone", &gone).0.expect_err("a robot file that is not there").to_string();
    assert!(msg.contains("no-such-arm.toml"), "names the missing file: {msg}");
}

#[test]
fn a_start_given_as_a_tip_pose_is_solved_to_that_pose_and_rpy_needs_a_point() {
    use glam::{DQuat, EulerRot};
    use robot::ik::start::start_configuration;
    // The ur5 pose line starts at joint values; the same start as a tip pose (point and
    // roll-pitch-yaw) from a hint 3 deg off solves to the same tip pose.
    let path = root().join("config/scenarios/ur5-pose-line.toml");
    let joints = Scenario::load(&path).unwrap();
    let model = joints.robot.chain.clone().into_model::<6>().unwrap();
    let q0 = start_configuration(&model, &joints.start()).unwrap();
    let mut d = robot::Data::new(&model);
    let tip = robot::kinematics::forward_kinematics(&model, &mut d, &q0);
    let (yaw, pitch, roll) = DQuat::from_mat3(&tip.rot).to_euler(EulerRot::ZYX);
    let rpy = [roll, pitch, yaw].map(f64::to_degrees);
    let hint: Vec<String> = q0.iter().map(|q| format!("{:.4}", q.to_degrees() + 3.0)).collect();
    let robot = root().join("config/robots/ur5-like.urdf");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("\"../robots/ur5-like.urdf\"", &format!("{:?}", robot.display().to_string()))
        .replace(
            "q_deg = [0.0, -68.7549, 103.1324, -124.3318, -90.0002, 0.0]",
            &format!(
                "point_m = [{}, {}, {}]\nrpy_deg = [{}, {}, {}]\nq_hint_deg = [{}]",
                tip.pos.x,
                tip.pos.y,
                tip.pos.z,
                rpy[0],
                rpy[1],
                rpy[2],
                hint.join(", ")
            ),
        );
    let (pose, _) = load("rpy", &text);
    let pose = pose.unwrap();
    assert!(pose.start_q.is_none() && pose.start_rot.is_some());
    let q = start_configuration(&model, &pose.start()).unwrap();
    let got = robot::kinematics::forward_kinematics(&model, &mut d, &q);
    assert!((got.pos - tip.pos).length() < 1e-9);
    assert!(robot::spatial::rot_log(got.rot * tip.rot.transpose()).length() < 1e-8, "rpy read as Rz Ry Rx");
    // With joint values there is no pose to solve for: rpy_deg is refused by name.
    let text = default_text()
        .replace("[start]", "[start]\nrpy_deg = [0.0, 0.0, 0.0]")
        .replace("point_m = [1.70711, 0.0, 1.90711]", "q_deg = [0.0, 45.0, -45.0]");
    let msg = load("rpy-q", &text).0.expect_err("rpy without a point").to_string();
    assert!(msg.contains("start.rpy_deg") && msg.contains("needs point_m"), "{msg}");
}

/// The ur5 joint-space scenario's text, its robot path made absolute.
fn ur5_joint_moves_text() -> String {
    let robot = root().join("config/robots/ur5-like.urdf");
    std::fs::read_to_string(root().join("config/scenarios/ur5-joint-moves.toml"))
        .unwrap()
        .replace("\"../robots/ur5-like.urdf\"", &format!("{:?}", robot.display().to_string()))
}

#[test]
fn a_joint_space_move_puts_the_tip_where_fk_of_its_target_does_and_later_moves_start_there() {
    let s = Scenario::load(&root().join("config/scenarios/ur5-joint-moves.toml")).unwrap();
    let model = s.robot.chain.clone().into_model::<6>().unwrap();
    let mut d = robot::Data::new(&model);
    let q0 = robot::JVec::<6>::from_column_slice(s.start_q.as_ref().unwrap());
    let r0 = robot::kinematics::forward_kinematics(&model, &mut d, &q0).rot;
    let to = s.trajectory.joint_move(1.0).expect("the first segment is a joint-space move").to;
    let q1 = robot::JVec::<6>::from_fn(|i, _| to[i]);
    let expect: Vec<f64> = [20.0f64, -62.0, 96.0, -124.0, -90.0, 15.0].iter().map(|d| d.to_radians()).collect();
    assert_eq!(&to[..6], expect.as_slice(), "q_deg read in degrees, in order");
    let tip = robot::kinematics::forward_kinematics(&model, &mut d, &q1);
    // End of the move (2 s), and after the hold and the 6 cm rise with a 10 deg pitch.
    let at_end = s.trajectory.sample_pose(2.0, &r0);
    assert!((at_end.p - tip.pos).length() < 1e-12, "the path continues at FK of the target");
    assert!(robot::spatial::rot_log(at_end.rot * tip.rot.transpose()).length() < 1e-12);
    let after = s.trajectory.sample_pose(4.3, &r0);
    assert!((after.p - (tip.pos + glam::DVec3::new(0.0, 0.0, 0.06))).length() < 1e-12);
    let turned = robot::spatial::rot_from_axis_angle(glam::DVec3::Y, 10f64.to_radians()) * tip.rot;
    assert!(robot::spatial::rot_log(after.rot * turned.transpose()).length() < 1e-12);
    // The profile's rates are those of the move's 2 s minimum-jerk profile.
    let (h, j) = (1e-6, s.trajectory.joint_move(0.7).unwrap());
    let (a, b) = (s.trajectory.joint_move(0.7 + h).unwrap(), s.trajectory.joint_move(0.7 - h).unwrap());
    assert!(((a.s - b.s) / (2.0 * h) - j.ds).abs() < 1e-7 && ((a.ds - b.ds) / (2.0 * h) - j.dds).abs() < 1e-5);
    // The next pass's move has another key: the controller captures its start again.
    assert_ne!(s.trajectory.joint_move(0.5).unwrap().key, s.trajectory.joint_move(7.4 + 0.5).unwrap().key);
}

#[test]
fn a_bad_joint_space_move_is_refused_naming_the_segment_and_the_joint() {
    let good = "q_deg = [20.0, -62.0, 96.0, -124.0, -90.0, 15.0]";
    for (tag, bad, expect) in [
        ("short", "q_deg = [20.0, -62.0, 96.0]", "needs 6 finite angles (deg), one per joint"),
        ("limit", "q_deg = [20.0, -62.0, 96.0, -124.0, -90.0, 400.0]", "joint 6"),
        (
            "both",
            "q_deg = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\nq = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
            "give one of task.segments[0].q_deg (deg) and task.segments[0].q (rad or m)",
        ),
        ("mixed", &format!("{good}\nby_m = [0.0, 0.0, 0.1]"), "has q_deg or q, duration_s and profile only"),
    ] {
        let text = ur5_joint_moves_text().replacen(good, bad, 1);
        let msg = load(&format!("joint-{tag}"), &text).0.expect_err(tag).to_string();
        assert!(msg.contains("task.segments[0]") && msg.contains(expect), "{tag}: {msg}");
        if tag == "limit" {
            assert!(msg.contains("beyond its limit"), "{msg}");
        }
    }
    // In rad, the same target loads the same.
    let rad: Vec<String> =
        [20.0f64, -62.0, 96.0, -124.0, -90.0, 15.0].iter().map(|d| d.to_radians().to_string()).collect();
    let text = ur5_joint_moves_text().replacen(good, &format!("q = [{}]", rad.join(", ")), 1);
    let (s, _) = load("joint-rad", &text);
    let to = s.unwrap().trajectory.joint_move(1.0).unwrap().to;
    assert!((to[5] - 15f64.to_radians()).abs() < 1e-15);
}

#[test]
fn a_start_with_a_prismatic_joint_is_given_in_rad_and_m_and_refused_in_degrees() {
    let scara = root().join("config/robots/scara-like.urdf");
    let text = default_text()
        .replace(
            &format!("{:?}", root().join("config/robots/arm.toml").display().to_string()),
            &format!("{:?}\ntip = \"tool\"", scara.display().to_string()),
        )
        .replace("point_m = [1.70711, 0.0, 1.90711]", "q = [0.3, 0.8, 0.1]")
        .replace("q_hint_deg = [0.0, 45.0, -45.0]", "");
    let (s, _) = load("scara-q", &text);
    let s = s.unwrap();
    assert_eq!(s.start_q.as_deref(), Some(&[0.3, 0.8, 0.1][..]), "rad, rad, m as written");
    // In degrees the quill's 0.1 would be read as 0.1 deg: refused, naming the joint.
    let deg = text.replace("q = [0.3, 0.8, 0.1]", "q_deg = [17.0, 46.0, 0.1]");
    let msg = load("scara-deg", &deg).0.expect_err("q_deg with a prismatic joint").to_string();
    assert!(msg.contains("start.q_deg") && msg.contains("joint 3 (quill) is prismatic"), "{msg}");
    let hint = text.replace("q = [0.3, 0.8, 0.1]", "point_m = [0.5, 0.2, 0.1]\nq_hint_deg = [17.0, 46.0, 0.1]");
    let msg = load("scara-hint", &hint).0.expect_err("q_hint_deg with a prismatic joint").to_string();
    assert!(msg.contains("start.q_hint_deg") && msg.contains("prismatic"), "{msg}");
}

/// A joint-space move after a start given as a tip pose: the contract solves no IK, so
/// the start's orientation comes from `rpy_deg`; a point alone is refused by name.
#[test]
fn a_joint_space_move_after_a_tip_pose_start_takes_the_start_orientation_from_rpy() {
    let s = Scenario::load(&root().join("config/scenarios/ur5-joint-moves.toml")).unwrap();
    let model = s.robot.chain.clone().into_model::<6>().unwrap();
    let mut d = robot::Data::new(&model);
    let q0 = s.start_q.clone().unwrap();
    let tip0 = robot::kinematics::forward_kinematics(&model, &mut d, &robot::JVec::<6>::from_column_slice(&q0));
    let m = |r: usize, c: usize| tip0.rot.col(c)[r];
    // URDF's rpy: R = Rz(yaw) Ry(pitch) Rx(roll).
    let rpy = [m(2, 1).atan2(m(2, 2)), -m(2, 0).asin(), m(1, 0).atan2(m(0, 0))].map(f64::to_degrees);
    let hint: Vec<String> = q0.iter().map(|q| format!("{}", q.to_degrees() + 2.0)).collect();
    let q_line = ur5_joint_moves_text().lines().find(|l| l.starts_with("q_deg = ")).unwrap().to_string();
    let point =
        format!("point_m = [{}, {}, {}]\nq_hint_deg = [{}]", tip0.pos.x, tip0.pos.y, tip0.pos.z, hint.join(", "));
    let text = ur5_joint_moves_text().replacen(&q_line, &point, 1);
    let msg = load("joint-point", &text).0.expect_err("a point alone").to_string();
    assert!(msg.contains("task.segments") && msg.contains("rpy_deg"), "{msg}");
    let with_rpy = text.replacen("point_m", &format!("rpy_deg = [{}, {}, {}]\npoint_m", rpy[0], rpy[1], rpy[2]), 1);
    let p = load("joint-rpy", &with_rpy).0.unwrap();
    let to = p.trajectory.joint_move(1.0).unwrap().to;
    let tip = robot::kinematics::forward_kinematics(&model, &mut d, &robot::JVec::<6>::from_fn(|i, _| to[i]));
    let r0 = p.start_rot.expect("the start pose's orientation");
    let at_end = p.trajectory.sample_pose(2.0, &r0);
    assert!((at_end.p - tip.pos).length() < 1e-12);
    assert!(robot::spatial::rot_log(at_end.rot * tip.rot.transpose()).length() < 1e-9);
}
