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

#[test]
fn plan_gives_a_prismatic_joint_in_metres_and_runs_a_joint_space_move_to_it() {
    // The SCARA-like arm (shoulder, elbow: revolute; quill: prismatic, 0 to 0.2 m): a
    // joint-space move to q = (0.5 rad, 0.6 rad, 0.15 m), then a hold.
    let robot = Path::new(ROOT).join("config/robots/scara-like.urdf");
    let spec = robot::spec::RobotSpec::parse_with_tip(
        &std::fs::read_to_string(&robot).unwrap(),
        "scara-like.urdf",
        Some("tool"),
    )
    .unwrap();
    let model: robot::Model<3> = spec.chain.clone().into_model().unwrap();
    let q0 = robot::JVec::<3>::new(0.3, 0.8, 0.1);
    let p = robot::kinematics::forward_kinematics(&model, &mut robot::Data::new(&model), &q0).pos;
    let text = format!(
        "name = \"scara-joint-move\"\nrobot = {:?}\ntip = \"tool\"\nrate_hz = 1000.0\nduration_s = 2.0\n\
         [start]\npoint_m = [{:?}, {:?}, {:?}]\nq_hint = [0.3, 0.8, 0.1]\n\
         [task]\n[[task.segments]]\nq = [0.5, 0.6, 0.15]\nduration_s = 1.0\nprofile = \"min_jerk\"\n\
         [[task.segments]]\nhold_s = 0.2\n\
         [controller]\nmode = \"torque\"\nclik_gain_per_s = 50.0\nkp_nm_per_rad = [400.0, 400.0, 400.0]\n\
         kd_nm_s_per_rad = [40.0, 40.0, 40.0]\nspin_us = 100\ndeadline_periods = 1.0\nstate_timeout_periods = 20\n\
         approach_speed_m_s = 0.05\nforce_gain_m_per_n_s = 0.0\nauto_resume = true\nfifo_priority = 80\n",
        robot.display().to_string(),
        p.x,
        p.y,
        p.z
    );
    let path = tmp("scara").with_extension("toml");
    std::fs::write(&path, text).unwrap();
    let out = tmp("scara");
    let o = plan(&path, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("q at the end: 28.65 deg, 34.38 deg, 0.1500 m"), "{stdout}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["joint_kinds"], serde_json::json!(["revolute", "revolute", "prismatic"]));
    assert!(s["q_end_deg"][2].is_null(), "a length has no degrees: {}", s["q_end_deg"]);
    assert!((s["q_end_deg"][0].as_f64().unwrap() - 0.5f64.to_degrees()).abs() < 1e-6);
    assert!((s["q_end"][2].as_f64().unwrap() - 0.15).abs() < 1e-9, "{}", s["q_end"]);
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_file(&path);
}
