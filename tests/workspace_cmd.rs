//! `rtbot workspace`: reachability answers agree with forward kinematics and with the
//! workspace distance; the figures are real files.

use glam::DVec3;
use robot::arms::elbow::ElbowIk;
use robot::arms::workspace::ElbowWorkspace;
use robot::kinematics::forward_kinematics;
use robot::spec::RobotSpec;
use robot::{Data, JVec, Model};
use std::path::{Path, PathBuf};
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn ws(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rtbot")).current_dir(ROOT).arg("workspace").args(args).output().expect("run rtbot")
}

fn arm() -> Model<3> {
    let text = std::fs::read_to_string(Path::new(ROOT).join("config/robots/arm.toml")).unwrap();
    RobotSpec::parse(&text, "arm.toml").unwrap().chain.into_model::<3>().unwrap()
}

fn query(p: DVec3) -> serde_json::Value {
    let arg = format!("{},{},{}", p.x, p.y, p.z);
    let o = ws(&["--point", &arg, "--json"]);
    assert!(o.status.success(), "exit 0 either way: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("JSON on stdout")
}

#[test]
fn reachable_points_come_with_solutions_whose_fk_is_the_point() {
    let model = arm();
    let mut data = Data::new(&model);
    let lim = 60f64.to_radians();
    // The seed's start point, and points made by FK of configurations within the limits.
    let mut points = vec![DVec3::new(1.70711, 0.0, 1.90711)];
    for (a, b, c) in [(0.3, 0.2, -0.5), (-2.0, -0.7, 0.9), (1.0, 1.0, 0.4), (3.0, -1.0, -1.0)] {
        points.push(forward_kinematics(&model, &mut data, &JVec::<3>::new(a, b, c)).pos);
    }
    for p in points {
        let v = query(p);
        assert_eq!(v["reachable"], true, "{p:?}: {v}");
        assert_eq!(v["distance_m"].as_f64(), Some(0.0));
        let sols = v["solutions"].as_array().unwrap();
        assert!(!sols.is_empty());
        for s in sols {
            let q: Vec<f64> = s["q_rad"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
            let deg: Vec<f64> = s["q_deg"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
            let fk = forward_kinematics(&model, &mut data, &JVec::<3>::new(q[0], q[1], q[2])).pos;
            assert!((fk - p).length() < 1e-9, "{p:?}: FK of {q:?} is {fk:?}");
            assert!(q[1].abs() <= lim + 1e-12 && q[2].abs() <= lim + 1e-12, "within the limits: {q:?}");
            for k in 0..3 {
                assert!((deg[k] - q[k].to_degrees()).abs() < 1e-9);
            }
        }
    }
}

#[test]
fn unreachable_points_report_the_workspace_distance() {
    let model = arm();
    let w = ElbowWorkspace::new(ElbowIk::from_model(&model).unwrap()).unwrap();
    // The seed line's end (needs q3 = -62.8 deg), above the arm, at the base, far away.
    for p in [DVec3::new(1.70711, 0.0, 1.20011), DVec3::new(0.0, 0.0, 5.0), DVec3::ZERO, DVec3::new(-4.0, 3.0, 1.0)] {
        let v = query(p);
        assert_eq!(v["reachable"], false, "{p:?}: {v}");
        assert!(v["solutions"].as_array().unwrap().is_empty());
        let d = v["distance_m"].as_f64().unwrap();
        assert!(d > 0.0 && (d - w.distance(p)).abs() < 1e-9, "{p:?}: {d} vs {}", w.distance(p));
    }
    // Far away: the distance is about |p| minus the reach (2 m from the shoulder at 1.2 m).
    let d = query(DVec3::new(10.0, 0.0, 1.2))["distance_m"].as_f64().unwrap();
    assert!((d - 8.0).abs() < 1e-6, "{d}");
    // Plain text says so too, exit 0.
    let o = ws(&["--point", "1.70711,0,1.20011"]);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("NOT reachable"));
}

#[test]
fn bad_points_are_errors_not_panics() {
    for p in ["1,2", "a,b,c", "1,2,3,4", "nan,0,0", ""] {
        let o = ws(&["--point", p]);
        assert!(!o.status.success(), "{p}");
        assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"), "{p}");
    }
    let o = ws(&["--robot", "config/robots/snake.toml", "--point", "1,0,1"]);
    assert!(!o.status.success());
}

#[test]
fn figures_are_written() {
    let dir: PathBuf = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("workspace-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let o = ws(&["--samples", "40", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for name in ["workspace_section", "workspace_3d"] {
        for ext in ["png", "svg"] {
            let f = dir.join(format!("{name}.{ext}"));
            let b = std::fs::read(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            assert!(b.len() > 5_000, "{}", f.display());
            if ext == "png" {
                assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n");
                let info = png::Decoder::new(std::io::Cursor::new(&b)).read_info().unwrap().info().clone();
                assert!(info.width >= 400 && info.height >= 300);
            } else {
                let s = String::from_utf8(b).unwrap();
                assert!(s.contains("<svg") && s.trim_end().ends_with("</svg>"));
            }
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
