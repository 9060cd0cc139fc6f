//! Every shipped scenario passes the preflight; default.toml and its segments form give
//! the same run tick by tick; and each law on the 6- and 7-joint URDF arms, in closed
//! loop with the simulator (`hardware_sim::plant`, in this process, 1 kHz of simulated
//! time), tracks the pose line and the pressed square within the targets of issue 13:
//! tip error < 1 mm and < 0.1 deg while running, contact force 10 +/- 0.5 N (mean) while
//! pressing; and the joint-space moves of the 6- and 7-joint scenarios.

use contract::scenario::{ControlMode, Scenario};
use contract::wire::phase;
use controller::law::LAWS;
use controller::setup::prepare;
use controller::step::{Controller, Measured};
use glam::DVec3;
use hardware_sim::plant::{Plant, PlantConfig};
use robot::JVec;
use std::path::Path;

fn scenario(name: &str) -> Scenario {
    Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenarios").join(name)).unwrap()
}

#[test]
fn the_segments_form_of_default_toml_is_the_same_run() {
    let (a, b) = (scenario("default.toml"), scenario("wall-press-segments.toml"));
    assert_eq!(a.wall, b.wall, "[wall] and [contact] describe the same plane");
    let model = a.robot.chain.clone().into_model::<3>().unwrap();
    let (mut ca, mut cb) = (prepare(model.clone(), &a, false).unwrap(), prepare(model, &b, false).unwrap());
    assert_eq!(ca.q_start, cb.q_start);
    let mut m = Measured { q: ca.q_start, qd: JVec::zeros(), force: DVec3::new(9.7, 0.0, 0.0), safe_stop: false };
    for k in 0..25_000 {
        let t = k as f64 * 1e-3;
        let (oa, ob) = (ca.controller.step(t, Some(&m)), cb.controller.step(t, Some(&m)));
        assert!((oa.q_d - ob.q_d).norm() < 1e-9 && (oa.tau_ff - ob.tau_ff).norm() < 1e-6, "tick {k}");
        assert!((oa.ee_ref - ob.ee_ref).length() < 1e-9 && oa.phase == ob.phase, "tick {k}");
        // Slightly off the reference, so that the PD and the force loop work.
        m.q = oa.q_d + JVec::from_element(1e-5);
        m.qd = oa.qd_d;
    }
}

#[test]
fn every_shipped_scenario_passes_the_preflight_or_is_refused_as_documented() {
    for name in ["default.toml", "wall-press-segments.toml"] {
        let sc = scenario(name);
        prepare(sc.robot.chain.clone().into_model::<3>().unwrap(), &sc, false).unwrap();
    }
    for law in LAWS {
        for name in ["ur5-pose-line.toml", "ur5-square-press.toml", "ur5-joint-moves.toml"] {
            let mut sc = scenario(name);
            sc.controller.law = law.to_string();
            let p = prepare(sc.robot.chain.clone().into_model::<6>().unwrap(), &sc, false);
            assert!(p.is_ok(), "{name} with {law}: {}", p.err().unwrap());
        }
        for name in ["panda-pose-line.toml", "panda-square-press.toml", "panda-joint-moves.toml"] {
            let mut sc = scenario(name);
            sc.controller.law = law.to_string();
            let p = prepare(sc.robot.chain.clone().into_model::<7>().unwrap(), &sc, false);
            assert!(p.is_ok(), "{name} with {law}: {}", p.err().unwrap());
        }
    }
    let seed = scenario("seed-line.toml");
    let e = prepare(seed.robot.chain.clone().into_model::<3>().unwrap(), &seed, false).err().unwrap();
    assert!(e.to_string().contains("joint 3"), "{e}");
}

/// What a closed-loop run measured while running (after `settle_s` of it).
#[derive(Debug, Default)]
struct Run {
    tip_max_m: f64,
    rot_max_rad: f64,
    force_mean_n: f64,
    force_std_n: f64,
    running_ticks: usize,
    rejected: usize,
    /// Running ticks of joint-space moves, and the largest `|q_d - q|` on them (rad).
    joint_move_ticks: usize,
    joint_move_err_max_rad: f64,
    /// The joint reference on the first running tick at trajectory time `probe_s`.
    q_d_at_probe: Option<Vec<f64>>,
}

/// `duration_s` of the scenario with `law`, the controller and the simulator stepped in
/// turn at the scenario's rate, the commands in the scenario's `[controller] mode`.
fn closed_loop<const N: usize>(sc: &Scenario, law: &str, duration_s: f64, settle_s: f64) -> Run {
    closed_loop_probed::<N>(sc, law, duration_s, settle_s, f64::INFINITY, None)
}

/// Stalls of both processes (the VM) of `len` periods every `every` ticks, from the
/// second second on: the arm runs on with the command in force meanwhile, as the
/// hardware side's catch-up does, and the controller's first tick after one answers the
/// last state from before it, carried forward to now as the controller process does
/// ([`Measured::predicted`]) when `predict`.
#[derive(Clone, Copy)]
struct Stalls {
    every: usize,
    len: usize,
    predict: bool,
}

/// [`closed_loop`], keeping the joint reference at trajectory time `probe_s` (s), with
/// `stalls`.
fn closed_loop_probed<const N: usize>(
    sc: &Scenario,
    law: &str,
    duration_s: f64,
    settle_s: f64,
    probe_s: f64,
    stalls: Option<Stalls>,
) -> Run {
    let mut sc = sc.clone();
    sc.controller.law = law.to_string();
    let model = sc.robot.chain.clone().into_model::<N>().unwrap();
    let p = prepare(model.clone(), &sc, false).unwrap();
    let mut ctl: Controller<N> = p.controller;
    let cfg = PlantConfig { hw: sc.hardware.clone(), wall: sc.wall, brake_time_constant_s: 0.005 };
    let mut plant = Plant::new(model, cfg, p.q_start);
    let dt = 1.0 / sc.rate_hz;
    let (mut run, mut forces) = (Run::default(), Vec::new());
    let stalled = |k: usize| stalls.is_some_and(|s| k > 1000 && k % s.every < s.len);
    let mut before_stall: Option<Measured<N>> = None;
    for k in 0..(duration_s / dt) as usize {
        if stalled(k) {
            plant.step(dt);
            continue;
        }
        let (q, qd) = plant.measured();
        let force = -sc.wall.normal * plant.contact_force_n();
        let mut m = Measured { q, qd, force, safe_stop: false };
        // The first tick after a stall answers the state from before it (the hardware
        // side had not published since), so the law works on a state `len` periods old.
        if let (Some(s), Some(b), true) = (stalls, before_stall, k > 0 && stalled(k - 1)) {
            // Taken a period before the stall began: `len + 1` periods old.
            m = if s.predict { b.predicted((s.len + 1) as f64 * dt, dt) } else { b };
        }
        before_stall = Some(m);
        let out = ctl.step(k as f64 * dt, Some(&m));
        if out.phase == phase::RUNNING && k as f64 * dt > settle_s {
            let (pos, rot) = ctl.end_effector(&q);
            run.tip_max_m = run.tip_max_m.max((pos - out.ee_ref).length());
            run.rot_max_rad = run.rot_max_rad.max(rot.angle_between(out.ee_ref_rot));
            run.running_ticks += 1;
            forces.push(force.length());
            if out.joint_move {
                run.joint_move_ticks += 1;
                run.joint_move_err_max_rad = run.joint_move_err_max_rad.max((out.q_d - q).amax());
            }
        }
        if out.phase == phase::RUNNING && run.q_d_at_probe.is_none() && out.t_traj_s >= probe_s {
            run.q_d_at_probe = Some(out.q_d.iter().copied().collect());
        }
        let cmd = rtbot::closed_loop::command(&out, &m, &sc.controller);
        run.rejected += usize::from(plant.accept(&cmd, dt).is_err());
        plant.step(dt);
        if plant.take_failure() || run.rejected > 100 {
            break;
        }
    }
    let n = forces.len().max(1) as f64;
    run.force_mean_n = forces.iter().sum::<f64>() / n;
    run.force_std_n = (forces.iter().map(|f| (f - run.force_mean_n).powi(2)).sum::<f64>() / n).sqrt();
    run
}

fn check<const N: usize>(name: &str, pressing: bool, laws: &[&str]) {
    let sc = scenario(name);
    for law in laws {
        let r = closed_loop::<N>(&sc, law, 12.0, 1.0);
        println!(
            "{name} {law}: tip max {:.1} um, orientation max {:.4} deg, force {:.3} +/- {:.3} N over {} ticks, {} rejected",
            r.tip_max_m * 1e6,
            r.rot_max_rad.to_degrees(),
            r.force_mean_n,
            r.force_std_n,
            r.running_ticks,
            r.rejected
        );
        assert!(r.running_ticks > 10_000 && r.rejected == 0, "{name} {law}: it ran ({r:?})");
        assert!(r.tip_max_m < 1e-3, "{name} {law}: tip error {:.3} mm", r.tip_max_m * 1e3);
        assert!(r.rot_max_rad < 0.1f64.to_radians(), "{name} {law}: {:.4} deg", r.rot_max_rad.to_degrees());
        if pressing {
            assert!((r.force_mean_n - 10.0).abs() < 0.5, "{name} {law}: force {:.3} N", r.force_mean_n);
        } else {
            assert_eq!(r.force_mean_n, 0.0, "{name} {law}: no contact");
        }
    }
}

#[test]
fn every_law_tracks_the_pose_line_on_the_6_and_7_joint_arms() {
    check::<6>("ur5-pose-line.toml", false, LAWS);
    check::<7>("panda-pose-line.toml", false, LAWS);
}

#[test]
fn every_law_presses_10_n_while_drawing_a_square_on_the_6_and_7_joint_arms() {
    check::<6>("ur5-square-press.toml", true, LAWS);
    check::<7>("panda-square-press.toml", true, LAWS);
}

/// Every law on a scenario of joint-space moves: the tip and orientation bounds of the
/// other scenarios (against FK of the joint reference during the moves), the joints on
/// their reference during the moves, and the reference on the move's target when it
/// ends (a redundant arm's CLIK then pulls the elbow toward the rest posture in the
/// hold that follows: probed on the hold's first tick).
fn check_joint_moves<const N: usize>(name: &str) {
    let sc = scenario(name);
    let end_of_first_move = 2.0;
    let target =
        sc.trajectory.joint_move(end_of_first_move - 1e-9).expect("the task starts with a joint-space move").to;
    assert!(sc.trajectory.joint_move(end_of_first_move + 0.1).is_none(), "{name}: a hold follows");
    for law in LAWS {
        let r = closed_loop_probed::<N>(&sc, law, 12.0, 1.0, end_of_first_move, None);
        println!(
            "{name} {law}: tip max {:.1} um, orientation max {:.4} deg, joints max {:.4} deg over {} joint-move ticks",
            r.tip_max_m * 1e6,
            r.rot_max_rad.to_degrees(),
            r.joint_move_err_max_rad.to_degrees(),
            r.joint_move_ticks
        );
        assert!(r.running_ticks > 10_000 && r.rejected == 0, "{name} {law}: it ran ({r:?})");
        assert!(r.joint_move_ticks > 5_000, "{name} {law}: the joint-space moves ran ({r:?})");
        assert!(r.tip_max_m < 1e-3, "{name} {law}: tip error {:.3} mm", r.tip_max_m * 1e3);
        assert!(r.rot_max_rad < 0.1f64.to_radians(), "{name} {law}: {:.4} deg", r.rot_max_rad.to_degrees());
        assert!(
            r.joint_move_err_max_rad < 0.1f64.to_radians(),
            "{name} {law}: joints {:.4} deg",
            r.joint_move_err_max_rad.to_degrees()
        );
        let q_d = r.q_d_at_probe.expect("the probe tick ran");
        for i in 0..N {
            assert!(
                (q_d[i] - target[i]).abs() < 1e-6,
                "{name} {law}: joint {} at {} rad, target {}",
                i + 1,
                q_d[i],
                target[i]
            );
        }
    }
}

#[test]
fn every_law_follows_joint_space_moves_on_the_6_and_7_joint_arms() {
    check_joint_moves::<6>("ur5-joint-moves.toml");
    check_joint_moves::<7>("panda-joint-moves.toml");
}

/// A 9 ms stall of both processes every 1.5 s, through the joint-space moves and the
/// Cartesian move between them, with torque and with impedance commands: every law stays
/// within the targets, because its first tick after a stall answers the old state
/// carried forward to now; answering the old state as it was throws the arm off its
/// path (so the stalls are real).
fn check_stalls<const N: usize>(name: &str) {
    let (predicted, as_it_was) =
        (Stalls { every: 1500, len: 9, predict: true }, Stalls { every: 1500, len: 9, predict: false });
    for mode in [ControlMode::Torque, ControlMode::Impedance] {
        let mut sc = scenario(name);
        sc.controller.mode = mode;
        for law in LAWS {
            let r = closed_loop_probed::<N>(&sc, law, 8.0, 1.0, f64::INFINITY, Some(predicted));
            let old = closed_loop_probed::<N>(&sc, law, 8.0, 1.0, f64::INFINITY, Some(as_it_was));
            println!(
                "{name} {law} {mode:?}, 9 ms stalls: tip {:.1} um / {:.4} deg (the old state as it was: {:.1} um / {:.4} deg)",
                r.tip_max_m * 1e6,
                r.rot_max_rad.to_degrees(),
                old.tip_max_m * 1e6,
                old.rot_max_rad.to_degrees()
            );
            assert!(r.running_ticks > 5_000 && r.rejected == 0, "{name} {law} {mode:?}: it ran ({r:?})");
            assert!(r.tip_max_m < 0.2e-3, "{name} {law} {mode:?}: tip error {:.3} mm", r.tip_max_m * 1e3);
            assert!(
                r.rot_max_rad < 0.1f64.to_radians(),
                "{name} {law} {mode:?}: {:.4} deg",
                r.rot_max_rad.to_degrees()
            );
            assert!(old.tip_max_m > 3.0 * r.tip_max_m, "{name} {law} {mode:?}: the stalls left no trace");
        }
    }
}

#[test]
fn through_stalls_an_old_state_carried_forward_keeps_every_law_on_its_path() {
    check_stalls::<6>("ur5-joint-moves.toml");
    check_stalls::<7>("panda-joint-moves.toml");
}

#[test]
fn a_joint_space_move_too_fast_for_a_joint_is_refused_by_the_preflight_with_its_time_and_joint() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let robot = root.join("config/robots/ur5-like.urdf");
    // The first move in 0.1 s instead of 2 s: the shoulder's 20 deg need 375 deg/s at
    // the profile's peak (1.875 x 200 deg/s).
    let text = std::fs::read_to_string(root.join("config/scenarios/ur5-joint-moves.toml"))
        .unwrap()
        .replace("\"../robots/ur5-like.urdf\"", &format!("{:?}", robot.display().to_string()))
        .replacen("duration_s = 2.0", "duration_s = 0.1", 1);
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("joint-fast-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("s.toml"), text).unwrap();
    let sc = Scenario::load(&dir.join("s.toml")).unwrap();
    let model = sc.robot.chain.clone().into_model::<6>().unwrap();
    let limit = model.joints.iter().map(|j| j.limit.velocity_rad_s).fold(f64::INFINITY, f64::min);
    let e = prepare(model, &sc, false).err().expect("too fast").to_string();
    println!("{e} (the slowest joint's limit {limit:.3} rad/s)");
    assert!(e.contains("needs") && e.contains("above its limit") && e.contains("at t = 0.0"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
