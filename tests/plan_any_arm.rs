//! `rtbot plan` on the 6- and 7-joint scenarios (segments, joint-angle start, the
//! scenario's law): the tip of every row on the task's path; infeasible variants (a
//! move toward the edge of the workspace, a move too fast for the joints) refused with
//! exit 2 naming the instant, the joint and the value.

use contract::scenario::Scenario;
use std::path::{Path, PathBuf};
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn plan(scenario: &Path, out: &Path) -> std::process::Output {
    let _ = std::fs::remove_dir_all(out);
    Command::new(env!("CARGO_BIN_EXE_rtbot"))
        .current_dir(ROOT)
        .arg("plan")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .output()
        .expect("run rtbot")
}

fn tmp(name: &str) -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("plan-any-{name}-{}", std::process::id()))
}

#[test]
fn plan_follows_the_segments_on_the_6_and_7_joint_arms() {
    for (name, n) in [("ur5-pose-line", 6), ("ur5-square-press", 6), ("panda-pose-line", 7), ("panda-square-press", 7)]
    {
        let path = Path::new(ROOT).join("config/scenarios").join(format!("{name}.toml"));
        let out = tmp(name);
        let o = plan(&path, &out);
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        let sc = Scenario::load(&path).unwrap();
        let text = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
        let mut lines = text.lines();
        let head: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(head.len(), 1 + 4 * n + 3, "{name}: {head:?}");
        let x = head.iter().position(|h| *h == "x").unwrap();
        let mut rows = 0;
        for l in lines {
            let v: Vec<f64> = l.split(',').map(|c| c.parse().unwrap()).collect();
            let want = sc.trajectory.sample(v[0]).p;
            let err = (glam::DVec3::new(v[x], v[x + 1], v[x + 2]) - want).length();
            assert!(err < 1e-4, "{name} at t = {}: the tip is {err} m off the path", v[0]);
            rows += 1;
        }
        assert_eq!(rows, (sc.trajectory.horizon_s() / 1e-3).round() as usize + 1, "{name}");
        let _ = std::fs::remove_dir_all(&out);
    }
}

/// The ur5 pose line with `edit` applied to its text, the robot path made absolute.
fn variant(name: &str, edit: &dyn Fn(String) -> String) -> PathBuf {
    let text = std::fs::read_to_string(Path::new(ROOT).join("config/scenarios/ur5-pose-line.toml")).unwrap();
    let robot = Path::new(ROOT).join("config/robots/ur5-like.urdf");
    let text = edit(text.replace("../robots/ur5-like.urdf", &robot.display().to_string()));
    let p = tmp(name).with_extension("toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn refused(scenario: &Path) -> String {
    let o = plan(scenario, &tmp("refused"));
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn plan_refuses_an_unreachable_or_too_fast_task_with_exit_2() {
    let far = variant("far", &|t| {
        t.replace("by_m = [0.0, 0.1, 0.0]", "by_m = [0.0, 1.5, 0.0]")
            .replace("by_m = [0.0, -0.1, 0.0]", "by_m = [0.0, -1.5, 0.0]")
            .replace("duration_s = 3.0", "duration_s = 60.0")
    });
    // Toward the edge of the workspace the elbow's speed grows without bound before the
    // point leaves it: whichever comes first is named, with its instant.
    let msg = refused(&far);
    let named = msg.contains("unreachable") || msg.contains("singularity") || msg.contains("elbow_joint");
    assert!(named && msg.contains("t = "), "{msg}");
    let fast = variant("fast", &|t| t.replace("duration_s = 3.0", "duration_s = 0.05"));
    let msg = refused(&fast);
    assert!(msg.contains("joint") && msg.contains("rad/s") && msg.contains("t = "), "{msg}");
    let _ = (std::fs::remove_file(far), std::fs::remove_file(fast));
}
