//! A stall of the controller process (the VM did not run it for 80 ms, as happens on
//! this machine): the hardware keeps running with the command it has (a torque held,
//! or in `impedance` mode its own PD about the command's desired motion extrapolated
//! from its receipt, `hardware_sim::plant::extrapolate`). When the controller runs
//! again, its reference has moved on with real time, as the arm did, and its law
//! restarts from the measured state instead of integrating across the gap
//! (`controller::supervisor::GAP_PERIODS`): before that rule, one 81 ms Euler step of
//! the CLIK (gain 50/s) overshot and the tip left the path by 6.6 mm; now it stays
//! within 0.1 mm of it. And a stall of the hardware side longer than the state timeout
//! (a hardware loss): the task goes on where the arm got to, within 0.3 mm. The
//! controller and the simulator are stepped in turn in this process, in simulated time:
//! deterministic.

use contract::scenario::{ControlMode, Scenario};
use contract::wire::phase;
use controller::setup::prepare;
use controller::step::{Controller, Measured};
use hardware::{CommandMode, JointCommand};
use hardware_sim::plant::{EXTRAPOLATE_MAX_S, Plant, PlantConfig, extrapolate};
use robot::JVec;
use std::path::Path;

/// The ticks of the stall (mid-leg, 2.5 s in, near the top speed of 0.13 m/s) and of the
/// window in which the tip error is compared: the stall and the 0.5 s after it.
const STALL: std::ops::Range<usize> = 2500..2580;
const WINDOW: std::ops::Range<usize> = 2500..3080;

/// The largest tip error (m) in [`WINDOW`], with the controller not stepped for the
/// ticks in `stalled` (the plant goes on with the command it has).
fn run(mode: ControlMode, stalled: std::ops::Range<usize>) -> f64 {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenarios/default.toml");
    let mut sc = Scenario::load(&path).unwrap();
    sc.controller.mode = mode;
    let model = sc.robot.chain.clone().into_model::<3>().unwrap();
    let p = prepare(model.clone(), &sc, false).unwrap();
    let mut ctl: Controller<3> = p.controller;
    let cfg = PlantConfig { hw: sc.hardware.clone(), wall: sc.wall, brake_time_constant_s: 0.005 };
    let mut plant = Plant::new(model, cfg, p.q_start);
    let (kp, kd) = (JVec::<3>::from_column_slice(&sc.controller.kp), JVec::<3>::from_column_slice(&sc.controller.kd));
    let dt = 1.0 / sc.rate_hz;
    let mut worst = 0.0f64;
    for k in 0..5000 {
        let t = k as f64 * dt;
        let (q, qd) = plant.measured();
        let force = -sc.wall.normal * plant.contact_force_n();
        if !stalled.contains(&k) {
            let out = ctl.step(t, Some(&Measured { q, qd, force, safe_stop: false }));
            if out.phase == phase::RUNNING {
                let e = (ctl.end_effector(&q).0 - out.ee_ref).length();
                if (WINDOW.start..WINDOW.end).contains(&k) {
                    worst = worst.max(e);
                }
            }
            let mut cmd = JointCommand::torque(out.q_d, out.qd_d, out.tau_ff, out.tau_fb);
            if out.hold {
                cmd = JointCommand::hold();
            } else if mode == ControlMode::Impedance {
                (cmd.mode, cmd.qdd_d, cmd.kp, cmd.kd) = (CommandMode::Impedance, out.qdd_d, kp, kd);
            }
            plant.accept(&cmd, dt).unwrap();
        }
        plant.step(dt);
    }
    worst
}

#[test]
fn through_a_controller_stall_the_tip_stays_on_the_path_in_both_modes() {
    let (imp_calm, imp_stall) = (run(ControlMode::Impedance, 0..0), run(ControlMode::Impedance, STALL));
    let (tq_calm, tq_stall) = (run(ControlMode::Torque, 0..0), run(ControlMode::Torque, STALL));
    println!(
        "tip max: impedance {:.3} mm, {:.3} mm through the stall; torque {:.3} mm, {:.3} mm",
        imp_calm * 1e3,
        imp_stall * 1e3,
        tq_calm * 1e3,
        tq_stall * 1e3
    );
    assert!(imp_calm < 1e-5 && tq_calm < 1e-5, "both modes track to 10 um without a stall");
    for (mode, e) in [("impedance", imp_stall), ("torque", tq_stall)] {
        assert!(e < 2e-4, "{mode} through the stall: {e} m off the path");
        assert!(e > 2.0 * imp_calm.max(tq_calm), "{mode}: the stall left no trace ({e} m): was it simulated?");
    }
}

#[test]
fn extrapolation_is_the_taylor_step_and_stops_at_its_limit() {
    let (q, qd, qdd) = (JVec::<2>::new(0.1, -0.2), JVec::<2>::new(1.0, 0.5), JVec::<2>::new(-2.0, 4.0));
    let (p, v) = extrapolate(q, qd, qdd, 0.05);
    assert!((p - (q + qd * 0.05 + qdd * 0.00125)).norm() < 1e-15 && (v - (qd + qdd * 0.05)).norm() < 1e-15);
    // Past the limit: where the limit got to, at rest.
    let (p, v) = extrapolate(q, qd, qdd, 10.0);
    let a = EXTRAPOLATE_MAX_S;
    assert!((p - (q + qd * a + qdd * (0.5 * a * a))).norm() < 1e-15 && v == JVec::<2>::zeros());
    assert_eq!(extrapolate(q, qd, qdd, 0.0), (q, qd));
}

/// A stall of the hardware side longer than the state timeout: the controller sees the
/// last state age for 20 ticks, then none (hardware lost: it holds, its reference
/// stops); the hardware side, back after 80 ticks, first runs the missed periods with
/// the command then in force (the runner's catch-up), then the newest (the hold). The
/// task then goes on from where it would be, without an approach, and the tip stays on
/// the path. Returns the largest tip error while running in [`WINDOW`] (m) and whether
/// an approach came. Before, the task stopped where it was lost and, the arm being 10 mm
/// on, approached its start again.
fn hardware_loss(stall: std::ops::Range<usize>) -> (f64, bool) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenarios/default.toml");
    let sc = Scenario::load(&path).unwrap();
    let model = sc.robot.chain.clone().into_model::<3>().unwrap();
    let p = prepare(model.clone(), &sc, false).unwrap();
    let mut ctl: Controller<3> = p.controller;
    let cfg = PlantConfig { hw: sc.hardware.clone(), wall: sc.wall, brake_time_constant_s: 0.005 };
    let mut plant = Plant::new(model, cfg, p.q_start);
    let (dt, timeout) = (1.0 / sc.rate_hz, sc.controller.state_timeout_periods as usize);
    let (mut worst, mut approached, mut last_state, mut newest) = (0.0f64, false, None, None);
    for k in 0..5000 {
        let t = k as f64 * dt;
        let stalled = stall.contains(&k);
        if let (true, Some(held)) = (k == stall.end, newest.take()) {
            // Back: the catch-up first (the missed periods with the command then in
            // force, then the newest command sent meanwhile, the hold, for one), then
            // the state.
            for _ in 1..stall.len() {
                plant.step(dt);
            }
            plant.accept(&held, dt).unwrap();
            plant.step(dt);
        }
        if !stalled {
            let (q, qd) = plant.measured();
            last_state = Some(Measured { q, qd, force: -sc.wall.normal * plant.contact_force_n(), safe_stop: false });
        }
        let seen = if stalled && k - stall.start >= timeout { None } else { last_state };
        let out = ctl.step(t, seen.as_ref());
        approached |= k > 1000 && out.phase == phase::APPROACH;
        if out.phase == phase::RUNNING && !stalled && !out.hold && WINDOW.contains(&k) {
            let e = (ctl.end_effector(&plant.measured().0).0 - out.ee_ref).length();
            worst = worst.max(e);
        }
        let cmd = rtbot::closed_loop::torque_command(&out);
        if stalled {
            newest = Some(cmd);
            continue;
        }
        plant.accept(&cmd, dt).unwrap();
        plant.step(dt);
    }
    (worst, approached)
}

#[test]
fn through_a_hardware_loss_the_task_goes_on_and_the_tip_stays_on_the_path() {
    let (calm, _) = hardware_loss(0..0);
    let (lost, approached) = hardware_loss(STALL);
    println!("tip max while running: {:.3} mm calm, {:.3} mm through an 80-tick loss", calm * 1e3, lost * 1e3);
    assert!(!approached, "the task went on, no approach from its start");
    assert!(lost < 1e-3, "tip {lost} m off the path after the loss");
    assert!(lost > 2.0 * calm, "the loss left no trace ({lost} m): was it simulated?");
}
