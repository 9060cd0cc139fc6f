//! `rtbot export mjcf`: the MuJoCo model is generated from the robot file (no MuJoCo
//! needed for these checks; the physics cross-check is tests/mujoco_crosscheck.rs).

use robot::Model;
use robot::spec::RobotSpec;
use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn export(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rtbot")).current_dir(root()).arg("export").arg("mjcf").args(args).output().unwrap()
}

fn arm() -> Model<3> {
    let text = std::fs::read_to_string(root().join("config/robots/arm.toml")).unwrap();
    RobotSpec::parse(&text, "arm.toml").unwrap().chain.into_model::<3>().unwrap()
}

fn count(hay: &str, needle: &str) -> usize {
    hay.matches(needle).count()
}

#[test]
fn arm_model_has_bodies_joints_limits_inertias_wall_and_hash() {
    let out = export(&["config/robots/arm.toml", "--scenario", "config/scenarios/default.toml"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let xml = String::from_utf8(out.stdout).unwrap();
    let m = arm();
    assert_eq!(count(&xml, "<body "), 3);
    assert_eq!(count(&xml, "<joint name="), 3);
    assert_eq!(count(&xml, "<motor "), 3);
    assert_eq!(count(&xml, "fullinertia="), 3);
    // q1 is unlimited: only q2 and q3 get a range.
    assert!(xml.contains(r#"<joint name="q1"/>"#), "{xml}");
    assert_eq!(count(&xml, " range="), 2);
    assert!(xml.contains(&format!(r#"range="{:?} {:?}""#, -60f64.to_radians(), 60f64.to_radians())));
    assert!(xml.contains(&format!(r#"<text name="rtbot_model_hash" data="{:#018x}"/>"#, m.hash)));
    assert!(xml.contains(r#"timestep="0.0001" integrator="Euler""#));
    assert!(xml.contains(r#"gravity="0 0 -9.81""#));
    assert!(xml.contains(r#"damping="0" armature="0""#));
    assert!(xml.contains(r#"<site name="ee""#));
    // The wall: a plane facing -x, shifted by the end-effector sphere's radius.
    assert!(xml.contains(&format!(r#"type="plane" size="1.5 1.5 0.02" pos="{:?} 0"#, 1.70711 + 0.01)), "{xml}");
    assert!(xml.contains(r#"zaxis="-1 0 0""#));
    // Only the wall and the end-effector sphere collide.
    assert_eq!(count(&xml, r#"contype="1""#), 2);
    assert!(xml.contains(r#"<key name="start" qpos=""#));
    // Masses exactly as the model's.
    assert_eq!(count(&xml, &format!(r#"mass="{:?}""#, m.links[0].mass_kg)), 3);
}

#[test]
fn hash_words_reproduce_the_model_hash() {
    let out = export(&["config/robots/arm.toml"]);
    assert!(out.status.success());
    let xml = String::from_utf8(out.stdout).unwrap();
    let start = xml.find(r#"name="rtbot_hash_words" data=""#).unwrap() + r#"name="rtbot_hash_words" data=""#.len();
    let end = start + xml[start..].find('"').unwrap();
    let words: Vec<u64> = xml[start..end].split(' ').map(|w| u64::from_str_radix(w, 16).unwrap()).collect();
    assert_eq!(words.len(), 1 + 29 * 3 + 15);
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for w in &words {
        for b in w.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    assert_eq!(h, arm().hash);
    // Without a scenario: no wall, no keyframe, the default 1 kHz x 10 substeps.
    assert!(!xml.contains("type=\"plane\""));
    assert!(!xml.contains("<keyframe>"));
    assert!(xml.contains(r#"timestep="0.0001""#));
}

#[test]
fn out_file_equals_stdout_and_a_foreign_scenario_is_refused() {
    let dir = std::env::temp_dir().join(format!("rtbot-mjcf-export-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("arm.xml");
    let a = export(&["config/robots/arm.toml", "--out", file.to_str().unwrap()]);
    assert!(a.status.success());
    let b = export(&["config/robots/arm.toml"]);
    assert_eq!(std::fs::read(&file).unwrap(), b.stdout);
    // The default scenario's robot is the arm, not the snake.
    let c = export(&["config/robots/snake.toml", "--scenario", "config/scenarios/default.toml"]);
    assert!(!c.status.success());
    let err = String::from_utf8_lossy(&c.stderr);
    assert!(err.contains("another robot") || err.contains("is not ROBOT"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
