//! `rtbot plan`: the CSV agrees with the model row by row, the figures are real files,
//! and the seed's infeasible line is refused before anything is computed.

use glam::DVec3;
use robot::dynamics::Wrench;
use robot::dynamics::rnea::rnea;
use robot::kinematics::forward_kinematics;
use robot::spec::RobotSpec;
use robot::{Data, JVec, Model};
use std::path::{Path, PathBuf};
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn out_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("plan-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn plan(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rtbot")).current_dir(ROOT).arg("plan").args(args).output().expect("run rtbot")
}

fn arm() -> Model<3> {
    let text = std::fs::read_to_string(Path::new(ROOT).join("config/robots/arm.toml")).unwrap();
    RobotSpec::parse(&text, "arm.toml").unwrap().chain.into_model::<3>().unwrap()
}

/// A PNG that decodes, with its size, and an SVG document, both > 5 kB.
fn check_figure(dir: &Path, name: &str) {
    let png = dir.join(format!("{name}.png"));
    let bytes = std::fs::read(&png).unwrap_or_else(|e| panic!("{}: {e}", png.display()));
    assert!(bytes.len() > 5_000, "{} is only {} bytes", png.display(), bytes.len());
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{} is not a PNG", png.display());
    let decoder = png::Decoder::new(std::io::Cursor::new(&bytes));
    let mut reader = decoder.read_info().unwrap_or_else(|e| panic!("{}: {e}", png.display()));
    let (w, h) = (reader.info().width, reader.info().height);
    assert!(w >= 400 && h >= 300, "{}: {w}x{h}", png.display());
    let mut buf = vec![0; reader.output_buffer_size()];
    reader.next_frame(&mut buf).unwrap_or_else(|e| panic!("{}: {e}", png.display()));
    assert!(buf.iter().any(|&b| b < 128), "{} is blank", png.display());
    let svg_path = dir.join(format!("{name}.svg"));
    let svg = std::fs::read_to_string(&svg_path).unwrap_or_else(|e| panic!("{}: {e}", svg_path.display()));
    assert!(svg.len() > 5_000, "{} is only {} bytes", svg_path.display(), svg.len());
    assert!(
        svg.contains("<svg") && svg.trim_end().ends_with("</svg>"),
        "{} is not an SVG document",
        svg_path.display()
    );
    assert_eq!(svg.matches('<').count(), svg.matches('>').count(), "{}: unbalanced tags", svg_path.display());
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head: Vec<String> = lines.next().unwrap().split(',').map(str::to_string).collect();
    let rows = lines.map(|l| l.split(',').map(|c| c.parse::<f64>().unwrap()).collect()).collect();
    (head, rows)
}

#[test]
fn default_scenario_rows_match_rnea_and_fk_and_figures_are_real() {
    let dir = out_dir("default");
    let o = plan(&["config/scenarios/default.toml", "--dt", "0.01", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "stderr: {}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.trim_end().ends_with(dir.to_str().unwrap()), "prints the folder last: {stdout}");

    let (head, rows) = read_csv(&dir.join("trajectory.csv"));
    let expected = "t,q1,q2,q3,qd1,qd2,qd3,qdd1,qdd2,qdd3,x,y,z,tau1,tau2,tau3";
    assert_eq!(head.join(","), expected);
    // One period of the back-and-forth trajectory (2 legs of 5 s) at 10 ms.
    assert_eq!(rows.len(), 1001);
    assert!((rows.last().unwrap()[0] - 10.0).abs() < 1e-9);
    let model = arm();
    let mut data = Data::new(&model);
    let w = Wrench::from_array([10.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let mut max_tau = [0.0f64; 3];
    for r in &rows {
        assert_eq!(r.len(), 16);
        let q = JVec::<3>::new(r[1], r[2], r[3]);
        let qd = JVec::<3>::new(r[4], r[5], r[6]);
        let qdd = JVec::<3>::new(r[7], r[8], r[9]);
        let p = forward_kinematics(&model, &mut data, &q).pos;
        assert!((p - DVec3::new(r[10], r[11], r[12])).length() < 1e-12, "FK at t = {}", r[0]);
        let tau = rnea(&model, &mut data, &q, &qd, &qdd, &w);
        for j in 0..3 {
            assert!((tau[j] - r[13 + j]).abs() < 1e-9 * (1.0 + tau[j].abs()), "tau{} at t = {}", j + 1, r[0]);
            max_tau[j] = max_tau[j].max(tau[j].abs());
        }
        // On the line, within the limits.
        assert!((r[10] - 1.70711).abs() < 1e-5 && r[11].abs() < 1e-9, "off the line at t = {}", r[0]);
        assert!(r[2].abs() <= 60f64.to_radians() && r[3].abs() <= 60f64.to_radians());
    }
    // Shoulder torque of the order of the static load (3 links of 12.92 kg).
    assert!(max_tau[1] > 150.0 && max_tau[1] < 300.0, "{max_tau:?}");

    for name in ["ee_path_3d", "joint_angles", "joint_velocities", "joint_accelerations", "joint_torques", "deviation"]
    {
        check_figure(&dir, name);
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert!(summary["max_deviation_from_line_m"].as_f64().unwrap() < 1e-5);

    // Never overwrite an earlier run.
    let again = plan(&["config/scenarios/default.toml", "--dt", "0.01", "--out", dir.to_str().unwrap()]);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("not empty"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn seed_line_is_refused_with_the_crossing_and_exit_code_2() {
    let dir = out_dir("refused");
    let o = plan(&["config/scenarios/seed-line.toml", "--dt", "0.01", "--out", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("joint 3") && err.contains("5.859"), "stderr: {err}");
    assert!(!err.contains("panicked"));
    assert!(!dir.exists(), "nothing is written for a refused scenario");
}

#[test]
fn seed_line_with_ignored_limits_reproduces_the_seed_with_notes_and_the_seed_method() {
    let dir = out_dir("ignored");
    let o = plan(&[
        "config/scenarios/seed-line.toml",
        "--dt",
        "0.01",
        "--ignore-joint-limits",
        "--compare-seed-method",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "stderr: {}", String::from_utf8_lossy(&o.stderr));
    let (_, rows) = read_csv(&dir.join("trajectory.csv"));
    let last = rows.last().unwrap();
    assert!((last[3].to_degrees() + 62.80).abs() < 0.05, "q3 at the end: {}", last[3].to_degrees());
    assert!((last[2].to_degrees() - 31.40).abs() < 0.05, "q2 at the end: {}", last[2].to_degrees());
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["limit_crossing"]["joint"], 3);
    assert!((s["limit_crossing"]["t_s"].as_f64().unwrap() - 5.859).abs() < 1e-3);
    let seed = s["seed_method_max_deviation_m"].as_f64().unwrap();
    let ours = s["max_deviation_from_line_m"].as_f64().unwrap();
    assert!((0.2..0.35).contains(&seed), "seed method: {seed} m");
    assert!(ours < 1e-5, "CLIK: {ours} m");
    for name in ["ee_path_3d", "joint_angles", "joint_velocities", "joint_torques", "deviation", "path_xz_seed_method"]
    {
        check_figure(&dir, name);
        let svg = std::fs::read_to_string(dir.join(format!("{name}.svg"))).unwrap();
        if name != "path_xz_seed_method" {
            assert!(svg.contains("passes its limit"), "{name} has the note");
        }
    }
    let angles = std::fs::read_to_string(dir.join("joint_angles.svg")).unwrap();
    assert!(angles.contains("limit crossed at t = 5.859 s") && angles.contains("joint 3 limit -60°"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    for args in [
        vec!["config/scenarios/missing.toml"],
        vec!["config/scenarios/default.toml", "--dt", "0"],
        vec!["config/scenarios/default.toml", "--dt", "nan"],
        vec!["config/robots/arm.toml"],
    ] {
        let o = plan(&args);
        assert!(!o.status.success(), "{args:?}");
        assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"), "{args:?}");
    }
}
