//! Impedance commands and stale states, as the controller process sends and answers
//! them (`controller::step::impedance_feedforward`, `Measured::predicted`): through the
//! wire sample and the simulator's plant, for every law on the 7-joint arm.

use contract::scenario::{ControlMode, Scenario};
use contract::wire::phase;
use controller::law::LAWS;
use controller::setup::prepare;
use controller::step::{Controller, Measured, Output};
use glam::DVec3;
use hardware::CommandMode;
use hardware_sim::plant::{Plant, PlantConfig};
use robot::JVec;
use std::path::Path;

fn panda_pose_line(law: &str) -> Scenario {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenarios/panda-pose-line.toml");
    let mut sc = Scenario::load(&p).unwrap();
    sc.controller.law = law.to_string();
    sc
}

/// Two seconds into the running phase with the arm on its reference, then one tick
/// answering a state off it (every joint 2 mrad behind the reference, at rest).
fn off_reference(ctl: &mut Controller<7>, q0: JVec<7>) -> (Output<7>, Measured<7>) {
    let mut m = Measured { q: q0, qd: JVec::zeros(), force: DVec3::ZERO, safe_stop: false };
    let mut out = ctl.step(0.0, Some(&m));
    for k in 1..3000 {
        m.q = out.q_d;
        m.qd = out.qd_d;
        out = ctl.step(k as f64 * 1e-3, Some(&m));
    }
    assert_eq!(out.phase, phase::RUNNING);
    let m = Measured { q: out.q_d - JVec::from_element(2e-3), qd: JVec::zeros(), ..m };
    (ctl.step(3.0, Some(&m)), m)
}

#[test]
fn at_the_answered_state_the_hardware_applies_the_laws_own_torque() {
    for law in LAWS {
        let mut sc = panda_pose_line(law);
        sc.controller.mode = ControlMode::Impedance;
        sc.hardware.substeps = 1;
        sc.hardware.torque_rate_limit_nm_per_s = 1e12;
        let model = sc.robot.chain.clone().into_model::<7>().unwrap();
        let p = prepare(model.clone(), &sc, false).unwrap();
        let mut ctl = p.controller;
        let (out, m) = off_reference(&mut ctl, p.q_start);
        let cmd = rtbot::closed_loop::command(&out, &m, &sc.controller);
        assert_eq!(cmd.mode, CommandMode::Impedance);
        let law_torque = out.tau_ff + out.tau_fb;
        assert!(out.tau_fb.norm() > 1.0, "{law}: the state is off the reference, the law corrects");
        // The plant at the answered state: its first substep applies the command there.
        let cfg = PlantConfig { hw: sc.hardware.clone(), wall: sc.wall, brake_time_constant_s: 0.005 };
        let mut plant = Plant::new(model, cfg, m.q);
        plant.accept(&cmd, 1e-3).unwrap();
        plant.step(1e-3);
        let applied = *plant.tau_applied();
        assert!((applied - law_torque).norm() < 1e-9 * law_torque.norm(), "{law}: {applied} against {law_torque}");
        let recorded = cmd.tau_ff + cmd.tau_fb;
        assert!(
            (recorded - law_torque).norm() < 1e-9 * law_torque.norm(),
            "{law}: tau_ff + tau_fb is the law's torque"
        );
        if *law == "clik_rnea_pd" {
            // Its feedback is the joint PD itself: the feed-forward goes as it is.
            assert!((cmd.tau_ff - out.tau_ff).norm() < 1e-9 * out.tau_ff.norm(), "{law}");
        } else {
            assert!((cmd.tau_ff - out.tau_ff).norm() > 1e-3, "{law}: its own feedback goes in the feed-forward");
        }
        // A torque command applies the same torque at that state.
        let mut torque = sc.controller.clone();
        torque.mode = ControlMode::Torque;
        let t = rtbot::closed_loop::command(&out, &m, &torque);
        assert_eq!((t.mode, t.total_torque()), (CommandMode::Torque, law_torque), "{law}");
    }
}

#[test]
fn a_state_older_than_a_period_is_carried_forward_at_its_velocity() {
    let q = JVec::<7>::from_fn(|i, _| 0.1 * i as f64);
    let qd = JVec::<7>::from_fn(|i, _| 0.5 - 0.2 * i as f64);
    let m = Measured { q, qd, force: DVec3::new(1.0, 2.0, 3.0), safe_stop: false };
    let period = 1e-3;
    assert_eq!(m.predicted(0.4e-3, period), m, "a state within a period is as it was");
    assert_eq!(m.predicted(period, period), m);
    assert_eq!(m.predicted(f64::NAN, period), m, "an unknown age changes nothing");
    let p = m.predicted(9e-3, period);
    assert!((p.q - (q + qd * 9e-3)).norm() < 1e-15, "{}", p.q);
    assert_eq!((p.qd, p.force, p.safe_stop), (qd, m.force, false));
}
