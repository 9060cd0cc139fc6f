//! The 6- and 7-joint URDF arms in the three-process loop (`rtbot run`): each presses
//! 10 N on its plane while its tip draws the 8 cm square, with the scenario's law
//! (`clik_rnea_pd` on the ur5-like arm, `cartesian_impedance` on the panda-like one). The
//! run's report passes its task verdict (tip within 1 mm and 0.1 deg of its reference,
//! the mean contact force within 0.5 N of 10 N) and its folder holds one column per
//! joint and the figures. Timing is not the subject: the deadline rule is lifted and the
//! timeouts are 200 periods ([`common::tolerant`]).

mod common;
use common::*;
use monitor::report::Report;
use std::path::PathBuf;

/// A run of `scenario` for 6 s into a fresh folder; its report.
fn run(scenario: &str, tag: &str) -> (Report, PathBuf) {
    let args = ["--scenario", scenario, "--duration", "6", "--view", "none", "--max-miss-fraction", "1"];
    let (r, out, _) = run_to_report(&format!("any-arm-{tag}"), &args);
    (r, out)
}

/// A run the machine left alone: no hardware loss or safe stop, no skipped ticks, the
/// tracking known, and no state older than 10 ms (with the 200-period timeouts a stall of
/// the hardware side up to 200 ms counts as fresh, and the arm runs its last torque
/// command through it: 1.9 and 4.3 mm once, with a 199 ms and a 27 ms stall). The
/// report names each disturbance; none is these tests' subject.
fn undisturbed(r: &Report) -> bool {
    let short = ((r.ticks - r.waiting_ticks) as f64) < 0.99 * r.rate_hz * r.planned_duration_s;
    let t = &r.tracking;
    let unknown = t.unknown_ticks as f64 > 0.005 * (t.samples + t.unknown_ticks) as f64;
    let stalled = r.latency.state_age.max_ns > 10_000_000;
    if short || unknown || stalled {
        eprintln!(
            "a disturbed run (short {short}, unknown {unknown}, state age max {} ns): again",
            r.latency.state_age.max_ns
        );
    }
    r.safety.stale_states == 0 && r.safety.safe_stop_events == 0 && !short && !unknown && !stalled
}

#[test]
fn the_six_and_seven_joint_arms_press_their_square_in_the_three_process_loop() {
    let _alone = alone();
    for (name, joints) in [("ur5-square-press.toml", 6), ("panda-square-press.toml", 7)] {
        let sc = tolerant(name);
        // A stall of the whole VM longer than 200 ms is a hardware loss, skipped ticks fail
        // the verdict's coverage, and a hardware side that falls behind leaves ticks
        // without a measurement at a known instant (83 of 5979 once, under the whole test
        // suite): the report names each, and none is this test's subject; then one more try.
        let (r, out) = (1..=3)
            .map(|k| run(&sc, &format!("{joints}-{k}")))
            .find(|(r, _)| undisturbed(r))
            .unwrap_or_else(|| {
                panic!("{name}: three runs, each with a hardware loss, a safe stop, skipped ticks, unknown errors or a stall")
            });
        assert_eq!(r.verdict, monitor::Verdict::Pass, "{name}: {:?}", r.verdict_reasons);
        assert!(r.tracking.ee_error_max_m < 1e-3, "{name}: {:?}", r.tracking);
        assert!(r.tracking.orientation_error_max_rad < 0.1f64.to_radians(), "{name}: {:?}", r.tracking);
        assert!((r.contact_force.mean_n - 10.0).abs() < 0.5 && r.contact_force.samples > 1000, "{name}");
        // One column per joint, no more.
        let csv = std::fs::read_to_string(out.join("samples.csv")).unwrap();
        let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        assert!(header.contains(&format!("q{joints}").as_str()), "{name}: {header:?}");
        assert!(!header.contains(&format!("q{}", joints + 1).as_str()), "{name}: {header:?}");
        assert!(csv.lines().count() > 5000, "{name}: {} rows", csv.lines().count());
        for fig in ["rt_joint_angles.svg", "rt_torques.svg", "rt_ee_path.svg", "rt_contact_force.svg"] {
            assert!(out.join(fig).metadata().is_ok_and(|m| m.len() > 1000), "{name}: {fig}");
        }
    }
}

#[test]
fn the_six_joint_arm_runs_its_joint_space_moves_in_the_three_process_loop_and_the_report_counts_them() {
    let _alone = alone();
    let sc = tolerant("ur5-joint-moves.toml");
    // 6 s: the first joint-space move (2 s), the Cartesian move, and most of the move back.
    let (r, out) =
        (1..=3).map(|k| run(&sc, &format!("joint-moves-{k}"))).find(|(r, _)| undisturbed(r)).unwrap_or_else(|| {
            panic!("three runs, each with a hardware loss, a safe stop, skipped ticks, unknown errors or a stall")
        });
    // The subject is the joint-space moves and their report, not the 1 mm verdict, which
    // a stall of a few ms can break (1.5 mm once after a 7.3 ms stall): bounded at 5 mm.
    let t = &r.tracking;
    assert!(t.ee_error_max_m < 5e-3, "{t:?}: {:?}", r.verdict_reasons);
    assert!(t.joint_move_samples > 3000 && t.joint_move_samples < t.samples, "{t:?}");
    assert!(t.joint_move_error_max_rad > 0.0 && t.joint_move_error_max_rad < 0.5f64.to_radians(), "{t:?}");
    // The report's joint-space figures are those of the run's own rows: RUNNING ticks
    // flagged JOINT_MOVE (256) whose error is known.
    let csv = std::fs::read_to_string(out.join("samples.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (flags, ph, err) = (col("flags"), col("phase"), col("joint_error_rad"));
    let (mut n, mut max) = (0u64, 0.0f64);
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        let joint_move = f[flags].parse::<u32>().unwrap() & 256 != 0;
        if joint_move && f[ph] == "2" && !f[err].is_empty() {
            n += 1;
            max = max.max(f[err].parse::<f64>().unwrap().abs());
        }
    }
    assert_eq!(n, t.joint_move_samples, "rows flagged as joint-space moves");
    assert!((max - t.joint_move_error_max_rad).abs() < 1e-12, "{max} vs {}", t.joint_move_error_max_rad);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("joint-space moves (RUNNING ticks:"), "{md}");
}
