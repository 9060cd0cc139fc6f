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
