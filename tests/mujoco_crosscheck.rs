//! Cross-check of the two physics engines: at random states, MuJoCo's mass matrix
//! (`mj_fullM` after `mj_forward`) and bias forces (`qfrc_bias`) of the model that
//! `rtbot export mjcf` generates equal this project's `M(q)` (CRBA) and
//! `C(q, qd) qd + g(q)` (RNEA) to 1e-6 relative, and the model hash the Python side
//! recomputes from the MJCF equals `robot::Model::hash`.
//!
//! Runs `drivers/mujoco/crosscheck.py` with the Python the launcher would run the MuJoCo
//! driver with (`$RTBOT_PYTHON`, else the venv `rtbot setup mujoco` makes, else
//! `python3`). Skipped, with a message, when that Python cannot import the driver's
//! packages (`cargo run --release -- setup mujoco` installs them; `.ci/run` does).

mod common;

use robot::dynamics::crba::crba;
use robot::dynamics::rnea::bias;
use robot::spec::RobotSpec;
use robot::{Data, JVec, Model};
use std::path::PathBuf;
use std::process::Command;

const TOLERANCE: f64 = 1e-6;
const CASES: usize = 64;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

use robot::rng::XorShift as Rng;

/// Largest relative residual of (M, bias) over the cases, as (mass, bias).
fn crosscheck<const N: usize>(
    python: &str,
    model: &Model<N>,
    robot_file: &str,
    extra: &[&str],
    tag: &str,
) -> (f64, f64) {
    let dir = std::env::temp_dir().join(format!("rtbot-mj-crosscheck-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let xml = dir.join("model.xml");
    let mut export = Command::new(env!("CARGO_BIN_EXE_rtbot"));
    export.current_dir(root()).args(["export", "mjcf", robot_file, "--out"]).arg(&xml);
    export.args(extra);
    let out = export.output().unwrap();
    assert!(out.status.success(), "rtbot export mjcf failed: {}", String::from_utf8_lossy(&out.stderr));

    let mut rng = Rng::from_state(0x9E37_79B9_7F4A_7C15 ^ N as u64);
    let mut data = Data::new(model);
    let mut states = Vec::new();
    let mut expected = Vec::new();
    for _ in 0..CASES {
        let q = JVec::<N>::from_fn(|i, _| {
            let l = model.joints[i].limit;
            rng.uniform(l.lower_rad.max(-std::f64::consts::PI), l.upper_rad.min(std::f64::consts::PI))
        });
        let qd = JVec::<N>::from_fn(|_, _| rng.uniform(-3.0, 3.0));
        let m = crba(model, &mut data, &q);
        let b = bias(model, &mut data, &q, &qd);
        states.push(serde_json::json!({"q": q.as_slice(), "qd": qd.as_slice()}));
        expected.push((m, b));
    }
    let cases = dir.join("cases.json");
    std::fs::write(&cases, serde_json::json!({ "cases": states }).to_string()).unwrap();
    let out =
        Command::new(python).arg(root().join("drivers/mujoco/crosscheck.py")).arg(&xml).arg(&cases).output().unwrap();
    assert!(out.status.success(), "crosscheck.py failed: {}", String::from_utf8_lossy(&out.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("crosscheck.py prints JSON");
    assert_eq!(
        doc["model_hash"].as_str().unwrap(),
        format!("{:#018x}", model.hash),
        "the hash recomputed in Python differs from robot::Model::hash"
    );
    let got = doc["cases"].as_array().unwrap();
    assert_eq!(got.len(), CASES);
    let (mut worst_m, mut worst_b) = (0.0f64, 0.0f64);
    for (k, (g, (m, b))) in got.iter().zip(&expected).enumerate() {
        let gm = g["mass"].as_array().unwrap();
        let gb = g["bias"].as_array().unwrap();
        let m_scale = m.abs().max();
        let b_scale = b.abs().max().max(1e-9);
        let mut dm = 0.0f64;
        let mut db = 0.0f64;
        for i in 0..N {
            let row = gm[i].as_array().unwrap();
            for j in 0..N {
                dm = dm.max((row[j].as_f64().unwrap() - m[(i, j)]).abs());
            }
            db = db.max((gb[i].as_f64().unwrap() - b[i]).abs());
        }
        let (rm, rb) = (dm / m_scale, db / b_scale);
        assert!(
            rm <= TOLERANCE,
            "{tag} case {k}: mass matrix differs by {rm:.3e} relative\nrtbot: {m}\nmujoco: {gm:?}"
        );
        assert!(rb <= TOLERANCE, "{tag} case {k}: bias forces differ by {rb:.3e} relative\nrtbot: {b}\nmujoco: {gb:?}");
        worst_m = worst_m.max(rm);
        worst_b = worst_b.max(rb);
    }
    println!(
        "{tag}: {CASES} random states, MuJoCo {}: max relative residual M {worst_m:.3e}, bias {worst_b:.3e}; model hash {:#018x} matches",
        doc["mujoco"].as_str().unwrap_or("?"),
        model.hash
    );
    let _ = std::fs::remove_dir_all(&dir);
    (worst_m, worst_b)
}

/// The driver's Python, or `None` (saying that the test is skipped).
fn python() -> Option<String> {
    let py = common::mujoco_python();
    if py.is_none() {
        println!(
            "skipped: the MuJoCo driver's Python packages are not installed (`cargo run --release -- setup mujoco`)"
        );
    }
    py
}

fn load<const N: usize>(file: &str, tip: Option<&str>) -> Model<N> {
    let text = std::fs::read_to_string(root().join(file)).unwrap();
    RobotSpec::parse_with_tip(&text, file, tip).unwrap().chain.into_model::<N>().unwrap()
}

#[test]
fn mujoco_mass_matrix_and_bias_equal_crba_and_rnea() {
    let Some(py) = python() else { return };
    let arm: Model<3> = load("config/robots/arm.toml", None);
    crosscheck(&py, &arm, "config/robots/arm.toml", &["--scenario", "config/scenarios/default.toml"], "arm");
    let snake: Model<10> = load("config/robots/snake.toml", None);
    crosscheck(&py, &snake, "config/robots/snake.toml", &[], "snake");
}

/// The URDF arms: rotated joint frames, axes other than z, a prismatic joint (SCARA).
#[test]
fn mujoco_agrees_on_the_urdf_arms() {
    let Some(py) = python() else { return };
    let ur5: Model<6> = load("config/robots/ur5-like.urdf", None);
    crosscheck(&py, &ur5, "config/robots/ur5-like.urdf", &[], "ur5-like");
    // The arm to its flange-side tool point (the default leaf is a finger: 8 joints).
    let tcp = "panda_hand_tcp";
    let panda: Model<7> = load("config/robots/panda-like.urdf", Some(tcp));
    crosscheck(&py, &panda, "config/robots/panda-like.urdf", &["--tip", tcp], "panda-like");
    let scara: Model<3> = load("config/robots/scara-like.urdf", Some("tool"));
    crosscheck(&py, &scara, "config/robots/scara-like.urdf", &["--tip", "tool"], "scara-like");
}
