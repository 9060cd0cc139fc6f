//! The preflight check on the seed's line and on the feasible default.

mod common;
use common::*;
use glam::DVec3;
use robot::JVec;
use robot::arms::elbow::ElbowIk;
use robot::arms::workspace::ElbowWorkspace;
use robot::preflight::{PreflightError, PreflightOptions, preflight};
use robot::trajectory::{Line, Profile, Trajectory};

fn start_q(p: DVec3) -> JVec<3> {
    ElbowIk::from_model(&arm()).unwrap().solve(p, &JVec::<3>::new(0.0, 0.8, -0.8), |_| 0.0).unwrap()
}

#[test]
fn seed_line_violates_joint_3_at_5_859_s() {
    let m = arm();
    let line = Line {
        start: DVec3::new(1.70711, 0.0, 1.90711),
        direction: -DVec3::Z,
        length_m: 0.707,
        duration_s: 10.0,
        profile: Profile::Constant,
    };
    let err = preflight(&m, &Trajectory::Once(line), &start_q(line.start), &PreflightOptions::default(), &|_| None)
        .unwrap_err();
    match &err {
        PreflightError::JointLimit { t_s, joint, limit, worst, .. } => {
            assert_eq!(*joint, 2);
            assert!((t_s - 5.859).abs() < 5e-4, "t = {t_s}");
            assert!((limit.to_degrees() + 60.0).abs() < 1e-9);
            assert!((worst.to_degrees() + 62.80).abs() < 0.01, "{}", worst.to_degrees());
        }
        other => panic!("expected a joint limit, got {other:?}"),
    }
    let msg = err.to_string();
    assert!(msg.contains("joint 3") && msg.contains("t = 5.859 s") && msg.contains("-60.00 deg"), "{msg}");
    // Lifted limits: the same line is feasible.
    let free = m.without_position_limits();
    let r = preflight(&free, &Trajectory::Once(line), &start_q(line.start), &PreflightOptions::default(), &|_| None)
        .unwrap();
    assert!((r.q_end[1].to_degrees() - 31.40).abs() < 0.01 && (r.q_end[2].to_degrees() + 62.80).abs() < 0.01);
}

#[test]
fn feasible_back_and_forth_passes() {
    let m = arm();
    let line = Line {
        start: DVec3::new(1.70711, 0.0, 1.90711),
        direction: -DVec3::Z,
        length_m: 0.35,
        duration_s: 5.0,
        profile: Profile::Quintic,
    };
    let opts = PreflightOptions { horizon_s: 20.0, ..Default::default() };
    let r = preflight(&m, &Trajectory::BackAndForth(line), &start_q(line.start), &opts, &|_| None).unwrap();
    assert!(r.q_min[2] > -60f64.to_radians() && r.samples > 19_000);
}

#[test]
fn unreachable_and_mismatched_starts_are_reported() {
    let m = arm();
    let ik = ElbowIk::from_model(&m).unwrap();
    let ws = ElbowWorkspace::new(ik).unwrap();
    let line = Line {
        start: DVec3::new(1.70711, 0.0, 1.90711),
        direction: DVec3::X,
        length_m: 1.0,
        duration_s: 5.0,
        profile: Profile::Quintic,
    };
    let err = preflight(&m, &Trajectory::Once(line), &start_q(line.start), &PreflightOptions::default(), &|p| {
        Some(ws.distance(p))
    })
    .unwrap_err();
    // Leaving the reach means stretching through the outer singularity, so the check
    // stops at the first of: joint speed, singularity, unreachable point; never later
    // than the first point outside the workspace.
    let leaves = (0..5000).map(|k| k as f64 * 1e-3).find(|&t| ws.distance(line.sample(t).p) > 0.0).unwrap();
    let t_err = match err {
        PreflightError::Unreachable { t_s, .. }
        | PreflightError::Singular { t_s, .. }
        | PreflightError::VelocityLimit { t_s, .. } => t_s,
        other => panic!("{other:?}"),
    };
    assert!(t_err > 0.0 && t_err <= leaves + 1e-3, "stopped at {t_err}, the line leaves at {leaves}");
    let err =
        preflight(&m, &Trajectory::Once(line), &JVec::zeros(), &PreflightOptions::default(), &|_| None).unwrap_err();
    assert!(matches!(err, PreflightError::StartMismatch { .. }));
}

/// On the scara a line down past the quill's travel (0 to 0.2 m) is refused at the
/// prismatic joint, its limit given in metres.
#[test]
fn a_line_past_the_scaras_quill_travel_is_refused_in_metres() {
    let m = scara();
    let q0 = JVec::<3>::new(0.3, 0.9, 0.05);
    let mut d = robot::Data::new(&m);
    robot::kinematics::forward_kinematics(&m, &mut d, &q0);
    let line =
        Line { start: d.tool.pos, direction: -DVec3::Z, length_m: 0.3, duration_s: 3.0, profile: Profile::Constant };
    let err = preflight(&m, &Trajectory::Once(line), &q0, &PreflightOptions::default(), &|_| None).unwrap_err();
    match &err {
        PreflightError::JointLimit { t_s, joint, limit, worst, .. } => {
            assert_eq!(*joint, 2, "the quill");
            assert!((limit - 0.2).abs() < 1e-12, "the quill's upper limit: {limit} m");
            assert!((worst - 0.35).abs() < 1e-4, "it would reach 0.05 + 0.3 m: {worst} m");
            // 0.15 m of 0.3 m at constant speed over 3 s: at 1.5 s.
            assert!((t_s - 1.5).abs() < 5e-3, "t = {t_s}");
        }
        other => panic!("expected the quill's limit, got {other:?}"),
    }
    let msg = err.to_string();
    assert!(msg.contains("joint 3") && msg.contains(" m") && !msg.contains("deg"), "{msg}");
}
