//! The URDF commands end to end: `rtbot eval --robot FILE.urdf [--tip LINK]`,
//! `rtbot robot info`, `rtbot export urdf`, and a bad URDF file refused with its
//! location and nothing written.

use robot::kinematics::{forward_kinematics, jacobian};
use robot::spec::RobotSpec;
use robot::{Data, JVec, Model};
use serde_json::Value;
use std::io::Write;
use std::process::{Command, Output, Stdio};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn rtbot(args: &[&str], input: &str) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_rtbot"))
        .args(args)
        .current_dir(ROOT)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start rtbot");
    let mut stdin = child.stdin.take().unwrap();
    let input = input.to_owned();
    // A command that refuses its robot file exits without reading: a broken pipe is fine.
    let writer = std::thread::spawn(move || match stdin.write_all(input.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e),
        _ => Ok(()),
    });
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap().expect("writing rtbot's stdin");
    out
}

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
    let out = rtbot(&["eval", "--robot", file, "--tip", "panda_hand_tcp"], &line);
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
    let out = rtbot(&["eval", "--robot", file], &line8);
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
    let out = rtbot(&["eval", "--robot", &p], &"{\"q\":[0,0,0]}\n".repeat(10_000));
    assert_eq!(out.status.code(), Some(2));
    assert!(out.stdout.is_empty(), "nothing on stdout");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(&format!("{p}:{line}:")), "{err}");
    assert!(err.contains("link[@name=\"link2\"]/inertial/mass/@value") && err.contains("negative"), "{err}");
    let out = rtbot(&["robot", "info", &p], "");
    assert!(!out.status.success() && out.stdout.is_empty());
    assert!(String::from_utf8_lossy(&out.stderr).contains(&format!("{p}:{line}:")));
    let urdf_out = dir.join("never.urdf");
    let out = rtbot(&["export", "mjcf", &p, "--out", &urdf_out.display().to_string()], "");
    assert!(!out.status.success() && !urdf_out.exists(), "no file written");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn robot_info_shows_the_chain_the_locked_joints_and_the_hash() {
    let out = rtbot(&["robot", "info", "config/robots/scara-like.urdf"], "");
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
    let out = rtbot(&["export", "urdf", "config/robots/arm.toml"], "");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let shipped = std::fs::read_to_string(format!("{ROOT}/config/robots/arm.urdf")).unwrap();
    assert_eq!(String::from_utf8(out.stdout).unwrap(), shipped);
    let hash = |file: &str| {
        let out = rtbot(&["robot", "info", file], "");
        let s = String::from_utf8(out.stdout).unwrap();
        s.lines().find(|l| l.starts_with("model hash:")).unwrap().to_string()
    };
    assert_eq!(hash("config/robots/arm.toml"), hash("config/robots/arm.urdf"));
    // The snake's gravity is along -y: no URDF can say that.
    let out = rtbot(&["export", "urdf", "config/robots/snake.toml"], "");
    assert!(!out.status.success() && out.stdout.is_empty());
    assert!(String::from_utf8_lossy(&out.stderr).contains("gravity"));
}

#[test]
fn export_mjcf_takes_urdf_arms_with_prismatic_joints_as_slides() {
    let out = rtbot(&["export", "mjcf", "config/robots/ur5-like.urdf"], "");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let m: Model<6> = load("config/robots/ur5-like.urdf", None);
    assert!(String::from_utf8(out.stdout).unwrap().contains(&format!("data=\"{:#018x}\"", m.hash)));
    let out = rtbot(&["export", "mjcf", "config/robots/scara-like.urdf", "--tip", "tool"], "");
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
    let out = rtbot(&args, "");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let xml = String::from_utf8(out.stdout).unwrap();
    let m: Model<7> = load("config/robots/panda-like.urdf", Some("panda_hand_tcp"));
    assert!(xml.contains(&format!("data=\"{:#018x}\"", m.hash)), "the 7-joint model's hash");
    assert_eq!(xml.matches("<joint name=").count(), 7);
}
