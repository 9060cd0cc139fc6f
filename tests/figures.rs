//! Run-folder figures from a synthetic monitor `samples.csv` (`rtbot figures RUN_DIR`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

fn run_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("figures-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// 3 s at 1 kHz of a plausible run, with an extra column the reader must tolerate.
fn synthetic_csv(n_joints: usize) -> String {
    let mut head: Vec<String> = ["t_s", "tick", "phase", "flags", "wake_latency_ns", "compute_ns", "state_age_ns"]
        .into_iter()
        .chain(["round_trip_ns", "command_delivery_ns"])
        .map(String::from)
        .collect();
    head.extend((1..=n_joints).map(|j| format!("q_d{j}")));
    head.extend((1..=n_joints).map(|j| format!("q{j}")));
    head.extend((1..=n_joints).map(|j| format!("tau{j}")));
    head.extend(
        ["ee_ref_x", "ee_ref_y", "ee_ref_z", "ee_x", "ee_y", "ee_z", "force_x", "force_y", "force_z"].map(String::from),
    );
    head.push("tracking_error_m".into());
    head.push("joint_error_rad".into());
    head.push("extra_column".into());
    let mut s = head.join(",") + "\n";
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for k in 0..3000 {
        let t = k as f64 * 1e-3;
        let tail = if rnd() < 0.001 { 400_000.0 } else { 0.0 };
        write!(
            s,
            "{t},{k},2,{},{},{},{},{},{}",
            if (1.0..2.0).contains(&t) { 256 } else { 0 },
            20_000.0 + 30_000.0 * rnd() + tail,
            80_000.0 + 20_000.0 * rnd(),
            50_000.0,
            60_000.0 + 40_000.0 * rnd(),
            30_000.0 + 20_000.0 * rnd()
        )
        .unwrap();
        for j in 0..n_joints {
            write!(s, ",{}", 0.5 * (t + j as f64).sin()).unwrap();
        }
        for j in 0..n_joints {
            write!(s, ",{}", 0.5 * (t + j as f64).sin() + 1e-4 * rnd()).unwrap();
        }
        for j in 0..n_joints {
            write!(s, ",{}", 100.0 * (t + j as f64).cos()).unwrap();
        }
        let z = 1.9 - 0.05 * t;
        write!(
            s,
            ",1.70711,0,{z},{},{},{},{},0,{}",
            1.70711 + 1e-5 * rnd(),
            1e-6,
            z + 1e-5 * rnd(),
            10.0 + rnd(),
            rnd()
        )
        .unwrap();
        writeln!(s, ",{},{},x", 1e-5 * rnd(), 1e-4 * rnd()).unwrap();
    }
    s
}

fn figures(dir: &Path, extra: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rtbot")).arg("figures").arg(dir).args(extra).output().unwrap()
}

const EXPECTED: [&str; 12] = [
    "rt_ee_path",
    "rt_ee_path_3d",
    "rt_joint_angles",
    "rt_torques",
    "rt_contact_force",
    "rt_tracking_error",
    "rt_joint_error",
    "rt_latency_wake",
    "rt_latency_compute",
    "rt_latency_round_trip",
    "rt_latency_command_delivery",
    "rt_latency_percentiles",
];

fn check(dir: &Path, name: &str) -> String {
    let png = std::fs::read(dir.join(format!("{name}.png"))).unwrap_or_else(|e| panic!("{name}.png: {e}"));
    assert!(png.len() > 5_000 && &png[..8] == b"\x89PNG\r\n\x1a\n", "{name}.png");
    let info = png::Decoder::new(std::io::Cursor::new(&png)).read_info().unwrap().info().clone();
    assert!(info.width >= 400 && info.height >= 300, "{name}.png");
    let svg = std::fs::read_to_string(dir.join(format!("{name}.svg"))).unwrap();
    assert!(svg.len() > 5_000 && svg.contains("<svg") && svg.trim_end().ends_with("</svg>"), "{name}.svg");
    svg
}

#[test]
fn run_figures_from_synthetic_samples_with_the_deadline_from_report_json() {
    let dir = run_dir("report");
    std::fs::write(dir.join("samples.csv"), synthetic_csv(3)).unwrap();
    std::fs::write(dir.join("report.json"), r#"{"rate_hz": 1000.0, "other": 1}"#).unwrap();
    std::fs::write(dir.join("controller.json"), r#"{"law": "computed_torque"}"#).unwrap();
    let o = figures(&dir, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for name in EXPECTED {
        let svg = check(&dir, name);
        if name.starts_with("rt_latency") {
            assert!(svg.contains("deadline 1000 µs"), "{name} has the deadline line");
            assert!(svg.contains("99.9%") || svg.contains("99%"), "{name} has a percentile axis");
        }
    }
    let joints = std::fs::read_to_string(dir.join("rt_joint_angles.svg")).unwrap();
    assert!(joints.contains("q3 desired") && joints.contains("q3 measured"));
    // The law that ran is named on the task's figures; the joint-space moves (flag 256,
    // t in [1, 2) s here) are drawn apart on the joint error's.
    for name in ["rt_joint_angles", "rt_torques", "rt_tracking_error", "rt_contact_force", "rt_joint_error"] {
        let svg = std::fs::read_to_string(dir.join(format!("{name}.svg"))).unwrap();
        assert!(svg.contains("control law: computed_torque"), "{name} names the law");
    }
    let je = std::fs::read_to_string(dir.join("rt_joint_error.svg")).unwrap();
    assert!(je.contains("during joint-space moves") && je.contains("every tick"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn deadline_from_the_argument_and_errors_without_panics() {
    let dir = run_dir("arg");
    std::fs::write(dir.join("samples.csv"), synthetic_csv(2)).unwrap();
    let o = figures(&dir, &["--rate-hz", "500"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(check(&dir, "rt_latency_percentiles").contains("deadline 2000 µs"));

    let empty = run_dir("empty");
    for text in [None, Some(""), Some("a,b\n1,2\n"), Some("t_s,q1\n")] {
        if let Some(t) = text {
            std::fs::write(empty.join("samples.csv"), t).unwrap();
        }
        let o = figures(&empty, &[]);
        assert!(!o.status.success(), "{text:?}");
        assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"), "{text:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
    std::fs::remove_dir_all(&empty).unwrap();
}
