//! Cross-check against Pinocchio: every URDF robot under `config/robots/` is loaded by
//! `rtbot eval` and by Pinocchio (`tests/pinocchio/crosscheck.py`, joints off the chain
//! locked by the same rule), and at random states the tip's pose (`fk`), its
//! LOCAL_WORLD_ALIGNED Jacobian, `Jdot qd`, `M`, `C qd`, `g` and `tau = RNEA + J^T w`
//! agree to 1e-9 relative (the largest difference over the largest entry of each
//! quantity). The joint names and their order (root to tip) agree too.
//!
//! Runs the script with `$RTBOT_PIN_PYTHON` when set (`.ci/run` sets it). Otherwise with
//! the first of `$RTBOT_PYTHON`, `target/ci-venv-pin/bin/python` (the venv `.ci/run`
//! installs `pin` into) and `python3` that imports pinocchio, so a plain
//! `cargo test --workspace` runs the check once `.ci/run` has made the venv. Skipped,
//! saying so, when none does (install: `pip install -r tests/pinocchio/requirements.txt`).

use robot::spec::RobotSpec;
use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Stdio};

const TOLERANCE: f64 = 1e-9;
const CASES: usize = 40;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The venv `.ci/run` installs Pinocchio into.
const CI_VENV_PYTHON: &str = "target/ci-venv-pin/bin/python";

/// The interpreters tried in order: `$RTBOT_PIN_PYTHON` alone when set.
fn candidates() -> Vec<String> {
    if let Ok(p) = std::env::var("RTBOT_PIN_PYTHON") {
        return vec![p];
    }
    let mut v: Vec<String> = std::env::var("RTBOT_PYTHON").into_iter().collect();
    v.push(root().join(CI_VENV_PYTHON).display().to_string());
    v.push("python3".into());
    v
}

fn imports_pinocchio(python: &str) -> bool {
    Command::new(python).args(["-c", "import pinocchio"]).output().map(|o| o.status.success()).unwrap_or(false)
}

/// The first candidate that imports pinocchio.
fn pinocchio_python() -> Option<String> {
    candidates().into_iter().find(|p| imports_pinocchio(p))
}

static PYTHON: std::sync::OnceLock<Option<String>> = std::sync::OnceLock::new();

fn python() -> String {
    PYTHON.get_or_init(pinocchio_python).clone().unwrap_or_else(|| "python3".into())
}

use robot::rng::XorShift as Rng;

/// Random states within the joint limits (+/- pi where a joint has none).
fn cases(spec: &RobotSpec, seed: u64) -> Vec<serde_json::Value> {
    let mut rng = Rng::from_state(seed | 1);
    (0..CASES)
        .map(|_| {
            let q: Vec<f64> = spec
                .chain
                .joints
                .iter()
                .map(|j| {
                    let (lo, hi) =
                        (j.limit.lower_rad.max(-std::f64::consts::PI), j.limit.upper_rad.min(std::f64::consts::PI));
                    rng.uniform(lo, hi)
                })
                .collect();
            let n = q.len();
            let qd: Vec<f64> = (0..n).map(|_| rng.uniform(-2.0, 2.0)).collect();
            let qdd: Vec<f64> = (0..n).map(|_| rng.uniform(-3.0, 3.0)).collect();
            let w: Vec<f64> = (0..6).map(|k| rng.uniform(-20.0, 20.0) / if k < 3 { 1.0 } else { 10.0 }).collect();
            serde_json::json!({"q": q, "qd": qd, "qdd": qdd, "wrench": w})
        })
        .collect()
}

/// `rtbot eval`'s answers to `cases`.
fn eval(file: &str, tip: Option<&str>, cases: &[serde_json::Value]) -> Vec<serde_json::Value> {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_rtbot"));
    cmd.current_dir(root()).args(["eval", "--robot", file]);
    if let Some(t) = tip {
        cmd.args(["--tip", t]);
    }
    let mut child = cmd.stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let mut input = String::new();
    for c in cases {
        input.push_str(&c.to_string());
        input.push('\n');
    }
    child.stdin.take().unwrap().write_all(input.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "rtbot eval failed: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

/// Every number of a JSON value (arrays flattened).
fn flat(v: &serde_json::Value) -> Vec<f64> {
    match v {
        serde_json::Value::Array(a) => a.iter().flat_map(flat).collect(),
        x => vec![x.as_f64().expect("a number")],
    }
}

/// Largest difference over the largest entry of the reference.
fn relative(ours: &serde_json::Value, theirs: &serde_json::Value) -> f64 {
    let (a, b) = (flat(ours), flat(theirs));
    assert_eq!(a.len(), b.len(), "shapes differ: {ours} vs {theirs}");
    let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(1e-12);
    a.iter().zip(&b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / scale
}

/// Cross-check one robot; returns the worst relative residual of each key.
fn crosscheck(file: &str, tip: Option<&str>, tip_link: &str, seed: u64) -> Vec<(&'static str, f64)> {
    let text = std::fs::read_to_string(root().join(file)).unwrap();
    let spec = RobotSpec::parse_with_tip(&text, file, tip).unwrap();
    assert_eq!(spec.info.tip, tip_link, "{file}: the chain ends at another link");
    let cases = cases(&spec, seed);
    let ours = eval(file, tip, &cases);
    let dir = std::env::temp_dir().join(format!("rtbot-pin-{}-{seed}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases_path = dir.join("cases.json");
    std::fs::write(&cases_path, serde_json::json!({ "cases": cases }).to_string()).unwrap();
    let out = Command::new(python())
        .arg(root().join("tests/pinocchio/crosscheck.py"))
        .arg(root().join(file))
        .arg(tip_link)
        .arg(&cases_path)
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(out.status.success(), "crosscheck.py failed: {}", String::from_utf8_lossy(&out.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("crosscheck.py prints JSON");
    let names: Vec<&str> = spec.chain.joints.iter().map(|j| j.name.as_str()).collect();
    let pin_names: Vec<&str> = doc["joints"].as_array().unwrap().iter().map(|n| n.as_str().unwrap()).collect();
    assert_eq!(names, pin_names, "{file}: the chains differ");
    let theirs = doc["cases"].as_array().unwrap();
    assert_eq!(theirs.len(), CASES);
    let keys = ["fk", "jacobian", "jdot_qd", "mass", "coriolis", "gravity", "tau"];
    let mut worst: Vec<(&str, f64)> = keys.iter().map(|&k| (k, 0.0)).collect();
    for (k, (o, t)) in ours.iter().zip(theirs).enumerate() {
        for (key, w) in worst.iter_mut() {
            let r = relative(&o[*key], &t[*key]);
            assert!(
                r <= TOLERANCE,
                "{file} case {k}: `{key}` differs by {r:.3e} relative\nrtbot: {}\npinocchio: {}",
                o[*key],
                t[*key]
            );
            *w = w.max(r);
        }
    }
    let shown: Vec<String> = worst.iter().map(|(k, r)| format!("{k} {r:.1e}")).collect();
    println!(
        "{file} to `{tip_link}` ({} joints): {CASES} states, Pinocchio {}: worst relative residual {}",
        names.len(),
        doc["pinocchio"].as_str().unwrap_or("?"),
        shown.join(", ")
    );
    worst
}

#[test]
fn urdf_robots_match_pinocchio() {
    if PYTHON.get_or_init(pinocchio_python).is_none() {
        println!(
            "skipped: pinocchio not installed (`import pinocchio` failed with each of {}; pip install -r tests/pinocchio/requirements.txt)",
            candidates().join(", ")
        );
        return;
    }
    println!("Pinocchio from {}", python());
    crosscheck("config/robots/ur5-like.urdf", None, "ee_link", 61);
    crosscheck("config/robots/panda-like.urdf", Some("panda_hand_tcp"), "panda_hand_tcp", 62);
    // Without --tip the Panda-like file's chain ends at the left finger (8 joints, the
    // last prismatic); the mimic right finger is locked.
    crosscheck("config/robots/panda-like.urdf", None, "panda_leftfinger", 63);
    crosscheck("config/robots/scara-like.urdf", None, "tool", 64);
    crosscheck("config/robots/arm.urdf", None, "tool", 65);
}
