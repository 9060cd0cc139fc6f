//! `rtbot snake`: figures and snake.json; the serpenoid propels the snake only with
//! anisotropic friction.

use std::path::Path;
use std::process::Command;

#[test]
fn snake_writes_figures_and_moves_only_with_anisotropic_friction() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("snake-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let o = Command::new(env!("CARGO_BIN_EXE_rtbot"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["snake", "--duration", "4", "--ivk-duration", "2", "--out", dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("snake.json")).unwrap()).unwrap();
    let speed = v["forward_speed_m_s"].as_f64().unwrap();
    assert!(speed > 0.01, "anisotropic friction propels the snake: {speed} m/s");
    let iso = v["isotropic_displacement_m"].as_f64().unwrap();
    assert!(iso < 1e-9, "isotropic friction: no progress, moved {iso} m");
    assert!(v["steered_heading_change_rad"].as_f64().unwrap().abs() > 0.1, "the offset steers");
    // The locomotion runs the robot file's snake: its 5 yaw joints bend the body, the
    // links are pairs of 0.1 m, 0.25 kg modules, +/- 45 deg and 5 N m.
    let loco = &v["locomotion"];
    assert_eq!(loco["links"], 6);
    assert_eq!(loco["planar_joints"], serde_json::json!(["theta2", "theta4", "theta6", "theta8", "theta10"]));
    assert!((loco["half_length_m"].as_f64().unwrap() - 0.1).abs() < 1e-12);
    assert!((loco["mass_kg"].as_f64().unwrap() - 0.5).abs() < 1e-12);
    assert!((loco["joint_limit_deg"].as_f64().unwrap() - 45.0).abs() < 1e-9);
    assert_eq!(loco["max_torque_nm"], 5.0);
    assert_eq!(loco["straight_clamps"]["clamped_samples"], 0);
    assert!((v["gaits"]["hirose_serpenoid_amplitude_deg"].as_f64().unwrap() - 27.81).abs() < 0.01);
    assert!(v["gaits"]["seed_formula_as_written_clamps"]["clamped_samples"].as_u64().unwrap() > 0);
    assert!(v["ivk"]["max_error_m"].as_f64().unwrap() < 0.01);
    for name in [
        "gait_seed_joints",
        "gait_seed_shape",
        "gait_serpenoid_joints",
        "gait_serpenoid_shape",
        "gait_serpenoid_as_written_joints",
        "gait_serpenoid_as_written_shape",
        "ivk_joints",
        "ivk_tracking",
        "locomotion",
    ] {
        let png = std::fs::read(dir.join(format!("{name}.png"))).unwrap();
        assert!(png.len() > 5_000 && &png[..8] == b"\x89PNG\r\n\x1a\n", "{name}.png");
        let info = png::Decoder::new(std::io::Cursor::new(&png)).read_info().unwrap().info().clone();
        assert!(info.width >= 400 && info.height >= 300, "{name}.png");
        let svg = std::fs::read_to_string(dir.join(format!("{name}.svg"))).unwrap();
        assert!(svg.len() > 5_000 && svg.contains("<svg") && svg.trim_end().ends_with("</svg>"), "{name}.svg");
    }
    assert!(String::from_utf8_lossy(&o.stdout).trim_end().ends_with(dir.to_str().unwrap()));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_options_are_errors_not_panics() {
    for args in [vec!["--duration", "-1"], vec!["--duration", "nan"], vec!["--robot", "config/robots/arm.toml"]] {
        let o = Command::new(env!("CARGO_BIN_EXE_rtbot"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .arg("snake")
            .args(&args)
            .output()
            .unwrap();
        assert!(!o.status.success(), "{args:?}");
        assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"), "{args:?}");
    }
}
