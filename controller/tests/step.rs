//! The pure controller step: phases, pausing, approach, resume, and the torque it
//! computes against inverse dynamics.

use contract::scenario::Scenario;
use contract::wire::phase;
use controller::setup::prepare;
use controller::step::{Controller, Measured};
use glam::DVec3;
use robot::dynamics::Wrench;
use robot::dynamics::rnea::rnea;
use robot::{Data, JVec};
use std::path::Path;

fn setup() -> (Controller<3>, JVec<3>, Scenario) {
    let sc = Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/default.toml")).unwrap();
    let model = sc.robot.chain.clone().into_model::<3>().unwrap();
    let p = prepare(model, &sc, false).unwrap();
    (p.controller, p.q_start, sc)
}

fn follow(c: &mut Controller<3>, m: &mut Measured<3>, t0: f64, t1: f64) -> u32 {
    let mut t = t0;
    let mut ph = 0;
    while t < t1 {
        let o = c.step(t, Some(m));
        m.q = o.q_d;
        m.qd = o.qd_d;
        ph = o.phase;
        t += 1e-3;
    }
    ph
}

#[test]
fn starts_running_at_once_and_the_torque_is_inverse_dynamics_plus_the_wrench() {
    let (mut c, q0, sc) = setup();
    let mut m = Measured { q: q0, qd: JVec::zeros(), force: DVec3::new(10.0, 0.0, 0.0), safe_stop: false };
    let o = c.step(0.0, Some(&m));
    assert_eq!(o.phase, phase::RUNNING);
    follow(&mut c, &mut m, 1e-3, 1.0);
    let o = c.step(1.0, Some(&m));
    let model = sc.robot.chain.clone().into_model::<3>().unwrap();
    let mut d = Data::new(&model);
    let w = Wrench::from_array(sc.wrench);
    let tau = rnea(&model, &mut d, &o.q_d, &o.qd_d, &o.qdd_d, &w);
    assert!((tau - o.tau_ff).norm() < 1e-9, "{tau:?} vs {:?}", o.tau_ff);
    // Following the reference exactly: no PD torque.
    let m2 = Measured { q: o.q_d, qd: o.qd_d, ..m };
    let o2 = c.step(1.001, Some(&m2));
    assert!(o2.tau_fb.norm() < 1e-6 * o2.tau_ff.norm() + 1.0);
}

#[test]
fn a_lost_hardware_pauses_the_trajectory_and_it_continues_where_it_paused() {
    let (mut c, q0, _) = setup();
    let mut m = Measured { q: q0, qd: JVec::zeros(), force: DVec3::ZERO, safe_stop: false };
    follow(&mut c, &mut m, 0.0, 2.0);
    let before = c.step(2.0, Some(&m));
    for k in 0..50 {
        let o = c.step(2.001 + k as f64 * 1e-3, None);
        assert!(o.hold);
        assert_eq!(o.phase, phase::HOLDING);
    }
    // Back, at the same place: running again, trajectory time continues from 2 s.
    let o = c.step(2.5, Some(&m));
    assert_eq!(o.phase, phase::RUNNING);
    assert!((o.t_traj_s - before.t_traj_s).abs() < 2e-3, "{} vs {}", o.t_traj_s, before.t_traj_s);
}

#[test]
fn after_a_safe_stop_it_asks_to_resume_and_approaches_the_start_along_a_line() {
    let (mut c, q0, sc) = setup();
    let model = sc.robot.chain.clone().into_model::<3>().unwrap();
    let mut d = Data::new(&model);
    let mut m = Measured { q: q0, qd: JVec::zeros(), force: DVec3::ZERO, safe_stop: false };
    follow(&mut c, &mut m, 0.0, 3.0);
    let stopped = Measured { safe_stop: true, ..m };
    let o = c.step(3.0, Some(&stopped));
    assert!(o.hold && o.resume, "auto-resume asks the hardware to resume");
    // Resumed, away from the start: a straight approach, then running from t = 0.
    let p_now = robot::kinematics::forward_kinematics(&model, &mut d, &m.q).pos;
    let start = sc.start_point;
    let mut t = 3.001;
    let mut saw_approach = false;
    for _ in 0..20_000 {
        let o = c.step(t, Some(&m));
        m.q = o.q_d;
        m.qd = o.qd_d;
        if o.phase == phase::APPROACH {
            saw_approach = true;
            let dir = (start - p_now).normalize();
            let r = o.ee_ref - p_now;
            let off_line = (r - dir * r.dot(dir)).length();
            assert!(off_line < 1e-9, "approach leaves the straight line by {off_line} m");
        }
        if o.phase == phase::RUNNING {
            assert!(o.t_traj_s < 0.01);
            break;
        }
        t += 1e-3;
    }
    assert!(saw_approach);
    assert_eq!(c.phase(), phase::RUNNING);
}

/// The measured tip, as the node takes it (the step's where the law computed FK at the
/// measured `q` anyway, else FK after the step), is FK of the measured `q` for every
/// law; a law that needs no FK there leaves it out of the step; none in a hold.
#[test]
fn the_measured_tip_is_fk_of_the_measured_q_for_every_law() {
    for law in controller::law::LAWS {
        let (_, q0, mut sc) = setup();
        sc.controller.law = law.to_string();
        let model = sc.robot.chain.clone().into_model::<3>().unwrap();
        let mut c = prepare(model.clone(), &sc, false).unwrap().controller;
        let mut d = Data::new(&model);
        let q = q0 + JVec::<3>::new(0.01, -0.02, 0.015);
        let m = Measured { q, qd: JVec::repeat(0.1), force: DVec3::ZERO, safe_stop: false };
        for k in 0..3 {
            let out = c.step(k as f64 * 1e-3, Some(&m));
            let needs_fk = *law != controller::law::clik_rnea_pd::NAME;
            assert_eq!(out.ee.is_some(), needs_fk, "{law}: the step's own measured tip");
            let (p, r) = out.ee.unwrap_or_else(|| c.end_effector(&q));
            let fk = robot::kinematics::forward_kinematics(&model, &mut d, &q);
            assert!((p - fk.pos).length() < 1e-12, "{law}: {p} against {}", fk.pos);
            let r_fk = glam::DQuat::from_mat3(&fk.rot);
            assert!(r.dot(r_fk).abs() > 1.0 - 1e-12, "{law}");
        }
        assert!(c.step(0.003, None).ee.is_none(), "{law}: no state, no measured tip");
    }
}
