//! The URDF commands end to end: `rtbot eval --robot FILE.urdf [--tip LINK]`,
//! `rtbot robot info [--tip LINK]`, `rtbot export urdf`, `--tip` on `workspace` and
//! `snake`, and a bad URDF file refused with its location and nothing written.

mod common;

use common::run_with_stdin;
use robot::kinematics::{forward_kinematics, jacobian};
use robot::spec::RobotSpec;
use robot::{Data, JVec, Model};
use serde_json::Value;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn load<const N: usize>(file: &str, tip: Option<&str>) -> Model<N> {
    let text = std::fs::read_to_string(format!("{ROOT}/{file}")).unwrap();
    RobotSpec::parse_with_tip(&text, file, tip).unwrap().chain.into_model().unwrap()
}

fn numbers(v: &Value) -> Vec<f64> {
    match v {
        Value::Array(a) => a.iter().flat_map(numbers).collect(),
        x => vec![x.as_f64().unwrap()],
    }
}

#[test]
fn eval_answers_for_the_seven_joint_arm_in_chain_order() {
    let file = "config/robots/panda-like.urdf";
    let q = [0.1, -0.4, 0.2, -2.0, 0.3, 1.8, -0.5];
    let line = serde_json::json!({"q": q, "qd": vec![0.1; 7], "wrench": [1, 2, 3, 0, 0, 0.5]}).to_string() + "\n";
    let out = run_with_stdin(&["eval", "--robot", file, "--tip", "panda_hand_tcp"], &line);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let a: Value = serde_json::from_slice(&out.stdout).unwrap();
    let m: Model<7> = load(file, Some("panda_hand_tcp"));
    let mut d = Data::new(&m);
    let qv = JVec::<7>::from_column_slice(&q);
    let t = forward_kinematics(&m, &mut d, &qv).to_matrix4();
    let fk = numbers(&a["fk"]);
    for (k, e) in t.iter().flatten().enumerate() {
        assert!((fk[k] - e).abs() < 1e-12, "fk[{k}] {} vs {e}", fk[k]);
    }
    let j = *jacobian(&m, &mut d, &qv);
    let rows = a["jacobian"].as_array().unwrap();
    assert_eq!(rows.len(), 6);
    for (r, row) in rows.iter().enumerate() {
        let row = numbers(row);
        assert_eq!(row.len(), 7, "6 x n, n = 7");
        for c in 0..7 {
            assert!((row[c] - j[(r, c)]).abs() < 1e-12);
        }
    }
    assert_eq!(numbers(&a["mass"]).len(), 49);
    // Without --tip the chain ends at the left finger: 8 joints.
    let line8 = serde_json::json!({"q": vec![0.0; 8]}).to_string() + "\n";
    let out = run_with_stdin(&["eval", "--robot", file], &line8);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let a: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(numbers(&a["tau"]).len(), 8);
}

#[test]
fn a_bad_urdf_is_refused_with_its_location_and_nothing_written() {
    let dir = std::env::temp_dir().join(format!("rtbot-urdf-cmd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(format!("{ROOT}/config/robots/scara-like.urdf")).unwrap();
    let bad = text.replacen("<mass value=\"2.5\"/>", "<mass value=\"-2.5\"/>", 1);
    assert_ne!(bad, text);
    let line = bad.lines().position(|l| l.contains("<mass value=\"-2.5\"/>")).unwrap() + 1;
    let path = dir.join("bad.urdf");
    std::fs::write(&path, &bad).unwrap();
    let p = path.display().to_string();
    let out = run_with_stdin(&["eval", "--robot", &p], &"{\"q\":[0,0,0]}\n".repeat(10_000));
    assert_eq!(out.status.code(), Some(2));
    assert!(out.stdout.is_empty(), "nothing on stdout");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(&format!("{p}:{line}:")), "{err}");
    assert!(err.contains("link[@name=\"link2\"]/inertial/mass/@value") && err.contains("negative"), "{err}");
    let out = run_with_stdin(&["robot", "info", &p], "");
    assert!(!out.status.success() && out.stdout.is_empty());
    assert!(String::from_utf8_lossy(&out.stderr).contains(&format!("{p}:{line}:")));
    let urdf_out = dir.join("never.urdf");
    let out = run_with_stdin(&["export", "mjcf", &p, "--out", &urdf_out.display().to_string()], "");
    assert!(!out.status.success() && !urdf_out.exists(), "no file written");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn robot_info_shows_the_chain_the_locked_joints_and_the_hash() {
    let out = run_with_stdin(&["robot", "info", "config/robots/scara-like.urdf"], "");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let s = String::from_utf8(out.stdout).unwrap();
    let m: Model<3> = load("config/robots/scara-like.urdf", None);
    assert!(s.contains(&format!("model hash: {:#018x}", m.hash)), "{s}");
    for want in ["shoulder", "elbow", "quill", "prismatic", "(0.0000, 0.0000, -1.0000)", "0.2000 m"] {
        assert!(s.contains(want), "`{want}` in\n{s}");
    }
    assert!(s.contains("camera_tilt") && s.contains("0.4000 rad (middle of its limits)"), "{s}");
    assert!(s.contains("-> link `link1`") && s.contains("5.0000 kg fixed to the base"), "{s}");
    assert!(s.contains(&format!("mass: {:.4} kg", m.total_mass_kg())), "{s}");
}

#[test]
fn export_urdf_of_the_seed_arm_is_the_shipped_file_with_the_same_hash() {
    let out = run_with_stdin(&["export", "urdf", "config/robots/arm.toml"], "");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let shipped = std::fs::read_to_string(format!("{ROOT}/config/robots/arm.urdf")).unwrap();
    assert_eq!(String::from_utf8(out.stdout).unwrap(), shipped);
    let hash = |file: &str| {
        let out = run_with_stdin(&["robot", "info", file], "");
        let s = String::from_utf8(out.stdout).unwrap();
        s.lines().find(|l| l.starts_with("model hash:")).unwrap().to_string()
    };
    assert_eq!(hash("config/robots/arm.toml"), hash("config/robots/arm.urdf"));
    // The snake's gravity is along -y: no URDF can say that.
    let out = run_with_stdin(&["export", "urdf", "config/robots/snake.toml"], "");
    assert!(!out.status.success() && out.stdout.is_empty());
    assert!(String::from_utf8_lossy(&out.stderr).contains("gravity"));
}

#[test]
fn export_mjcf_takes_urdf_arms_with_prismatic_joints_as_slides() {
    let out = run_with_stdin(&["export", "mjcf", "config/robots/ur5-like.urdf"], "");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let m: Model<6> = load("config/robots/ur5-like.urdf", None);
    assert!(String::from_utf8(out.stdout).unwrap().contains(&format!("data=\"{:#018x}\"", m.hash)));
    let out = run_with_stdin(&["export", "mjcf", "config/robots/scara-like.urdf", "--tip", "tool"], "");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let xml = String::from_utf8(out.stdout).unwrap();
    let quill = xml.lines().find(|l| l.contains(r#"<joint name="quill""#)).expect("the quill joint");
    assert!(quill.contains(r#"type="slide""#), "{quill}");
    let shoulder = xml.lines().find(|l| l.contains(r#"<joint name="shoulder""#)).expect("the shoulder joint");
    assert!(!shoulder.contains("type="), "a revolute joint is the default hinge: {shoulder}");
}

#[test]
fn export_mjcf_with_a_scenario_ends_the_robot_at_the_scenarios_tip() {
    // panda-like's default leaf is a finger (8 joints); the scenario's tip is the TCP (7).
    let args =
        ["export", "mjcf", "config/robots/panda-like.urdf", "--scenario", "config/scenarios/panda-square-press.toml"];
    let out = run_with_stdin(&args, "");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let xml = String::from_utf8(out.stdout).unwrap();
    let m: Model<7> = load("config/robots/panda-like.urdf", Some("panda_hand_tcp"));
    assert!(xml.contains(&format!("data=\"{:#018x}\"", m.hash)), "the 7-joint model's hash");
    assert_eq!(xml.matches("<joint name=").count(), 7);
}

/// The masses of every `<inertial>` of a URDF text, summed here from the text.
fn urdf_total_mass(text: &str) -> f64 {
    text.split("<mass value=\"").skip(1).map(|s| s[..s.find('"').unwrap()].parse::<f64>().unwrap()).sum()
}

#[test]
fn robot_info_with_a_tip_shows_the_seven_joint_arm_with_its_gripper_locked() {
    let file = "config/robots/panda-like.urdf";
    let out = run_with_stdin(&["robot", "info", file, "--tip", "panda_hand_tcp"], "");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let s = String::from_utf8(out.stdout).unwrap();
    let m: Model<7> = load(file, Some("panda_hand_tcp"));
    assert!(s.contains("tip (tool) frame: link `panda_hand_tcp`") && s.contains("chain: 7 movable joints"), "{s}");
    assert!(s.contains(&format!("model hash: {:#018x}", m.hash)), "{s}");
    let finger = |name: &str, kind: &str| {
        s.lines().any(|l| l.trim_start().starts_with(name) && l.contains(kind) && l.contains("-> link `panda_link7`"))
    };
    assert!(finger("panda_finger_joint1", "prismatic"), "{s}");
    assert!(finger("panda_finger_joint2", "prismatic (mimic)"), "{s}");
    // The whole robot's mass: every <inertial> of the file (nothing is lost by locking).
    let text = std::fs::read_to_string(format!("{ROOT}/{file}")).unwrap();
    assert!(s.contains(&format!("total {:.4} kg", urdf_total_mass(&text))), "{s}");
    // Without --tip the chain runs to the left finger.
    let out = run_with_stdin(&["robot", "info", file], "");
    let s = String::from_utf8(out.stdout).unwrap();
    assert!(s.contains("tip (tool) frame: link `panda_leftfinger`") && s.contains("chain: 8 movable joints"), "{s}");
    assert!(s.contains(&format!("total {:.4} kg", urdf_total_mass(&text))), "{s}");
    let out = run_with_stdin(&["robot", "info", file, "--tip", "nowhere"], "");
    assert!(!out.status.success() && out.stdout.is_empty());
    assert!(String::from_utf8_lossy(&out.stderr).contains("`nowhere` is not defined"));
}

#[test]
fn workspace_takes_a_tip_for_the_urdf_of_the_seed_arm() {
    let point = ["--point", "1.70711,0,1.5", "--json"];
    let answer = |args: &[&str]| {
        let out = run_with_stdin(&[&["workspace"][..], args, &point[..]].concat(), "");
        assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice::<Value>(&out.stdout).unwrap()
    };
    let toml = answer(&[]);
    assert_eq!(toml["reachable"], true, "{toml}");
    // The exported URDF to its tool link is the same arm, so the same solutions.
    let urdf = answer(&["--robot", "config/robots/arm.urdf", "--tip", "tool"]);
    assert_eq!(numbers(&urdf["solutions"][0]["q_rad"]), numbers(&toml["solutions"][0]["q_rad"]));
    assert_eq!(urdf["solutions"].as_array().unwrap().len(), toml["solutions"].as_array().unwrap().len());
    // A tip before the third joint leaves a 2-joint chain, which is not the elbow arm.
    let out = run_with_stdin(
        &[&["workspace", "--robot", "config/robots/arm.urdf", "--tip", "link2"][..], &point[..]].concat(),
        "",
    );
    assert!(!out.status.success() && out.stdout.is_empty());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("3-joint elbow arm") && err.contains("has 2 joints"), "{err}");
}

/// A 10-joint snake as URDF (the seed's DH rows: about z, then 0.1 m along x and
/// +-90 deg about x), with a 6-joint branch off the fifth module, so that the leaf with
/// the most movable joints is the branch's end (11 joints), not the head.
fn snake_urdf_with_a_branch() -> String {
    let inertial = r#"<inertial><origin xyz="0.05 0 0"/><mass value="0.25"/><inertia ixx="1.125e-4" ixy="0" ixz="0" iyy="2.6458e-4" iyz="0" izz="2.6458e-4"/></inertial>"#;
    let mut s = String::from("<?xml version=\"1.0\"?>\n<robot name=\"snake-urdf\">\n<link name=\"f0\"/>\n");
    for i in 1..=10 {
        let alpha = if i % 2 == 1 { -std::f64::consts::FRAC_PI_2 } else { std::f64::consts::FRAC_PI_2 };
        s += &format!(
            "<joint name=\"theta{i}\" type=\"revolute\"><parent link=\"f{p}\"/><child link=\"m{i}\"/><axis xyz=\"0 0 1\"/><limit lower=\"-0.7853981633974483\" upper=\"0.7853981633974483\" velocity=\"4\" effort=\"5\"/></joint>\n<link name=\"m{i}\">{inertial}</link>\n<joint name=\"row{i}\" type=\"fixed\"><parent link=\"m{i}\"/><child link=\"f{i}\"/><origin xyz=\"0.1 0 0\" rpy=\"{alpha} 0 0\"/></joint>\n<link name=\"f{i}\"/>\n",
            p = i - 1
        );
    }
    s += "<joint name=\"head_joint\" type=\"fixed\"><parent link=\"f10\"/><child link=\"head\"/></joint>\n<link name=\"head\"/>\n";
    for k in 1..=6 {
        let parent = if k == 1 { "m5".to_string() } else { format!("b{}", k - 1) };
        s += &format!(
            "<joint name=\"branch{k}\" type=\"revolute\"><parent link=\"{parent}\"/><child link=\"b{k}\"/><origin xyz=\"0 0.05 0\"/><axis xyz=\"0 0 1\"/><limit lower=\"-0.5\" upper=\"0.5\" velocity=\"1\" effort=\"1\"/></joint>\n<link name=\"b{k}\"/>\n"
        );
    }
    s + "</robot>\n"
}

#[test]
fn snake_takes_a_tip_that_ends_a_urdf_chain_at_the_head() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("snake-tip-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let robot = dir.join("snake.urdf");
    std::fs::write(&robot, snake_urdf_with_a_branch()).unwrap();
    let r = robot.display().to_string();
    let short = ["--duration", "0.5", "--ivk-duration", "0.2"];
    // The automatic tip is the branch's end: 11 joints, not the snake.
    let out = run_with_stdin(&[&["snake", "--robot", &r][..], &short[..]].concat(), "");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("10-joint snake") && err.contains("has 11 joints"), "{err}");
    // To the head: the 10 modules, the branch locked.
    let out_dir = dir.join("out");
    let o = out_dir.display().to_string();
    let out = run_with_stdin(&[&["snake", "--robot", &r, "--tip", "head", "--out", &o][..], &short[..]].concat(), "");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(out_dir.join("snake.json").exists(), "snake.json written");
    let _ = std::fs::remove_dir_all(&dir);
}
