//! Closed-form IK against FK; CLIK and the seed's method along the seed's line.

mod common;
use common::*;
use glam::{DMat3, DVec3};
use robot::arms::elbow::ElbowIk;
use robot::arms::seed_method::seed_step;
use robot::arms::workspace::ElbowWorkspace;
use robot::ik::IkError;
use robot::ik::dls::{Clik, Damping, Task, dls_solve};
use robot::kinematics::forward_kinematics;
use robot::trajectory::{Line, Profile, Trajectory};
use robot::{Data, JVec};

fn seed_line() -> Line {
    Line {
        start: DVec3::new(1.70711, 0.0, 1.90711),
        direction: -DVec3::Z,
        length_m: 0.707,
        duration_s: 10.0,
        profile: Profile::Constant,
    }
}

#[test]
fn closed_form_solutions_reproduce_the_target() {
    let m = arm();
    let ik = ElbowIk::from_model(&m).unwrap();
    let mut d = Data::new(&m);
    let mut rng = Rng::new(61);
    for _ in 0..500 {
        let q = JVec::<3>::new(rng.uniform(-3.0, 3.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
        let target = forward_kinematics(&m, &mut d, &q).pos;
        let (sols, n) = ik.all_solutions(target, 0.0);
        assert!(n >= 2, "both elbow branches");
        let mut found_original = false;
        for s in sols.iter().take(n).flatten() {
            let p = forward_kinematics(&m, &mut d, &s.q).pos;
            assert!((p - target).length() < 1e-9, "branch {:?} misses by {}", s.branch, (p - target).length());
            if (s.q - q).norm() < 1e-7 {
                found_original = true;
            }
        }
        assert!(found_original, "the configuration {q:?} is among the solutions");
        // Within the limits, `solve` returns a solution near the original.
        let sol = ik.solve(target, &q, |_| 0.0).unwrap();
        assert!((sol - q).norm() < 1e-7);
    }
}

#[test]
fn seed_start_point_solves_to_45_minus_45() {
    let ik = ElbowIk::from_model(&arm()).unwrap();
    let q = ik.solve(DVec3::new(1.70711, 0.0, 1.90711), &JVec::<3>::new(0.0, 0.8, -0.8), |_| 0.0).unwrap();
    assert!((q[1].to_degrees() - 45.0).abs() < 1e-3 && (q[2].to_degrees() + 45.0).abs() < 1e-3, "{q:?}");
}

#[test]
fn seed_line_end_needs_joint_3_beyond_its_limit() {
    // ERRATA 4: the end of the line needs q = [0, 31.40, -62.80] deg; either branch |q3| = 62.80.
    let ik = ElbowIk::from_model(&arm()).unwrap();
    let ws = ElbowWorkspace::new(ik.clone()).unwrap();
    let end = seed_line().end();
    let (sols, n) = ik.all_solutions(end, 0.0);
    let unflipped: Vec<_> = sols.iter().take(n).flatten().filter(|s| !s.branch.shoulder_flipped).collect();
    assert_eq!(unflipped.len(), 2);
    for s in &unflipped {
        assert!((s.q[2].to_degrees().abs() - 62.80).abs() < 0.01, "{:?}", s.q);
    }
    let low = unflipped.iter().find(|s| s.q[2] < 0.0).unwrap();
    assert!((low.q[1].to_degrees() - 31.40).abs() < 0.01);
    match ik.solve(end, &JVec::zeros(), |p| ws.distance(p)) {
        Err(IkError::OutsideLimits { violation, distance_m, .. }) => {
            assert_eq!(violation.joint, 2);
            assert!(distance_m > 0.0 && distance_m < 0.1, "{distance_m}");
        }
        other => panic!("expected OutsideLimits, got {other:?}"),
    }
}

#[test]
fn unreachable_point_reports_its_distance() {
    let ik = ElbowIk::from_model(&arm()).unwrap();
    let ws = ElbowWorkspace::new(ik.clone()).unwrap();
    // Straight out at shoulder height, 1 m beyond the 2 m reach.
    match ik.solve(DVec3::new(3.0, 0.0, 1.2), &JVec::zeros(), |p| ws.distance(p)) {
        Err(IkError::Unreachable { distance_m, .. }) => assert!((distance_m - 1.0).abs() < 1e-9, "{distance_m}"),
        other => panic!("expected Unreachable, got {other:?}"),
    }
    assert!(matches!(
        ik.solve(DVec3::new(f64::NAN, 0.0, 1.0), &JVec::zeros(), |_| 0.0),
        Err(IkError::Unreachable { .. })
    ));
}

#[test]
fn workspace_distance_agrees_with_brute_force() {
    let m = arm();
    let ik = ElbowIk::from_model(&m).unwrap();
    let ws = ElbowWorkspace::new(ik.clone()).unwrap();
    let grid = ws.section_samples(600);
    let mut rng = Rng::new(62);
    for _ in 0..40 {
        let p = DVec3::new(rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0), rng.uniform(-1.0, 3.5));
        let rho = p.x.hypot(p.y);
        let brute = grid
            .iter()
            .map(|&(r, z)| {
                ((r - rho).powi(2) + (z - p.z).powi(2)).sqrt().min(((r + rho).powi(2) + (z - p.z).powi(2)).sqrt())
            })
            .fold(f64::INFINITY, f64::min);
        let d = ws.distance(p);
        // The grid spacing bounds the brute-force error (about 3.5 mm here).
        assert!(d <= brute + 1e-9 && brute - d < 6e-3, "distance {d} vs brute force {brute} at {p:?}");
        // Inside points: an IK solution within the limits reproduces the point.
        if d == 0.0 {
            let q = ik.solve(p, &JVec::zeros(), |_| 0.0).unwrap();
            let mut data = Data::new(&m);
            assert!((forward_kinematics(&m, &mut data, &q).pos - p).length() < 1e-9);
        }
    }
}

#[test]
fn dls_damping_grows_at_the_stretched_singularity() {
    let m = arm();
    let mut d = Data::new(&m);
    // q3 = 0: the arm is stretched, the position Jacobian is singular.
    let j = *robot::kinematics::jacobian(&m, &mut d, &JVec::<3>::new(0.0, 0.2, 0.0));
    let jv = j.fixed_rows::<3>(0).into_owned();
    let damping = Damping::default();
    let (qd, w, l2) = dls_solve(&jv, &nalgebra::Vector3::new(0.1, 0.0, 0.0), &damping);
    assert!(w < 1e-9 && (l2 - damping.lambda_max.powi(2)).abs() < 1e-12);
    assert!(qd.iter().all(|x| x.is_finite()) && qd.norm() < 100.0);
    // Away from singularities there is no damping.
    let j = *robot::kinematics::jacobian(&m, &mut d, &JVec::<3>::new(0.0, 0.7, -0.7));
    let (_, w, l2) = dls_solve(&j.fixed_rows::<3>(0).into_owned(), &nalgebra::Vector3::zeros(), &damping);
    assert!(w > damping.w_threshold && l2 == 0.0);
}

fn max_deviation(gain: f64, dt: f64) -> f64 {
    let m = arm().without_position_limits();
    let mut d = Data::new(&m);
    let traj = Trajectory::Once(seed_line());
    let clik = Clik { gain_per_s: gain, damping: Damping::default(), task: Task::Position, enforce_limits: false };
    let mut q = JVec::<3>::new(0.0, 45f64.to_radians(), -45f64.to_radians());
    let steps = (10.0 / dt).round() as usize;
    let mut worst = 0.0f64;
    for k in 0..=steps {
        let t = k as f64 * dt;
        let s = clik.step(&m, &mut d, &mut q, &traj.sample(t), &DMat3::IDENTITY, dt);
        worst = worst.max((s.position - traj.sample(t).p).length());
    }
    worst
}

#[test]
fn errata_3_drift_figures() {
    // Plain Euler on the 3x3 linear block at dt = 0.05 s: about 0.9 mm; at 1 kHz about
    // 18 um; with error feedback a few um.
    let open_coarse = max_deviation(0.0, 0.05);
    let open_fine = max_deviation(0.0, 1e-3);
    let closed = max_deviation(50.0, 1e-3);
    assert!((0.5e-3..1.5e-3).contains(&open_coarse), "open loop, dt 0.05: {open_coarse}");
    assert!((8e-6..40e-6).contains(&open_fine), "open loop, 1 kHz: {open_fine}");
    assert!(closed < 10e-6, "CLIK, 1 kHz: {closed}");
}

#[test]
fn seed_full_jacobian_method_drifts_off_the_line() {
    let m = arm().without_position_limits();
    let mut d = Data::new(&m);
    let line = seed_line();
    let traj = Trajectory::Once(line);
    let mut q = JVec::<3>::new(0.0, 45f64.to_radians(), -45f64.to_radians());
    let mut worst = 0.0f64;
    for k in 0..=200 {
        let t = k as f64 * 0.05;
        let p = seed_step(&m, &mut d, &mut q, line.sample(t).v, 0.05);
        worst = worst.max(traj.distance_from_line(p));
    }
    // ERRATA 3: about 0.27 m off the line over the 10 s move.
    assert!((0.2..0.35).contains(&worst), "{worst}");
}

/// A start given as a tip pose: solved from a hint near a known configuration, the
/// solution's FK is the pose asked for; joint values are taken as they are, and a count
/// that does not match, or a pose out of reach, is a typed error.
#[test]
fn a_start_pose_is_solved_to_the_pose_and_bad_starts_are_named() {
    use robot::ik::start::{Start, StartError, start_configuration};
    let m = ur5();
    let mut d = Data::new(&m);
    let q_true = JVec::<6>::from([0.3, -1.1, 1.6, -2.0, -1.4, 0.5]);
    let tip = forward_kinematics(&m, &mut d, &q_true);
    let hint = [0.25, -1.0, 1.5, -1.9, -1.5, 0.4];
    let q = start_configuration(&m, &Start::Tip { point: tip.pos, rot: Some(tip.rot), hint: &hint }).unwrap();
    let got = forward_kinematics(&m, &mut d, &q);
    assert!((got.pos - tip.pos).length() < 1e-9, "{:?} vs {:?}", got.pos, tip.pos);
    assert!(robot::spatial::rot_log(got.rot * tip.rot.transpose()).length() < 1e-9);
    // Position only: the orientation is free, the position is reached.
    let q = start_configuration(&m, &Start::Tip { point: tip.pos, rot: None, hint: &hint }).unwrap();
    assert!((forward_kinematics(&m, &mut d, &q).pos - tip.pos).length() < 1e-9);
    // Joint values as given.
    let q = start_configuration(&m, &Start::Joints(q_true.as_slice())).unwrap();
    assert_eq!(q, q_true);
    assert_eq!(start_configuration(&m, &Start::Joints(&[0.0; 5])), Err(StartError::Length { expected: 6, got: 5 }));
    // 10 m away: out of reach of a 1 m arm.
    let far = DVec3::new(10.0, 0.0, 0.0);
    match start_configuration(&m, &Start::Tip { point: far, rot: Some(DMat3::IDENTITY), hint: &hint }) {
        Err(StartError::Unreached { residual_m, .. }) => assert!(residual_m > 8.0, "{residual_m}"),
        other => panic!("{other:?}"),
    }
}

/// A chain with a prismatic joint: CLIK follows a line that moves the quill (z) and the
/// two revolute joints (x, y) at once, to micrometres, and the quill's displacement (m)
/// is the line's descent.
#[test]
fn clik_follows_a_line_on_the_scara_with_its_prismatic_quill() {
    let m = scara();
    let mut d = Data::new(&m);
    let mut q = JVec::<3>::new(0.3, 0.9, 0.02);
    forward_kinematics(&m, &mut d, &q);
    let start = d.tool.pos;
    let line = Line {
        start,
        direction: DVec3::new(-0.1, 0.1, -0.12).normalize(),
        length_m: 0.15,
        duration_s: 2.0,
        profile: Profile::Quintic,
    };
    let traj = Trajectory::Once(line);
    let clik = Clik { gain_per_s: 50.0, damping: Damping::default(), task: Task::Position, enforce_limits: true };
    let dt = 1e-3;
    let mut worst = 0.0f64;
    for k in 0..=2000 {
        let s = clik.step(&m, &mut d, &mut q, &traj.sample(k as f64 * dt), &DMat3::IDENTITY, dt);
        assert!(s.limit_violation.is_none(), "{:?}", s.limit_violation);
        worst = worst.max(s.error_m);
    }
    assert!(worst < 1e-5, "max deviation {worst} m");
    forward_kinematics(&m, &mut d, &q);
    let end = start + line.direction * line.length_m;
    assert!((d.tool.pos - end).length() < 1e-6, "ends at {:?}, not {end:?}", d.tool.pos);
    // The quill points down (-z): its displacement grew by the line's descent.
    let descent = start.z - end.z;
    assert!((q[2] - 0.02 - descent).abs() < 1e-6, "quill at {} m, descent {descent} m", q[2]);
}
