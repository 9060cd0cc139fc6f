//! The position-controlled arm (`PositionServo`): first-order tracking of `q_d`, the
//! hold, refused modes, and the torque it reports (RNEA of its motion).

use contract::scenario::{Scenario, Wall};
use hardware::{CommandMode, Hardware, JointCommand};
use hardware_sim::position::{PositionServo, ServoConfig};
use robot::dynamics::gravity::gravity;
use robot::{Data, JVec, Model};
use std::path::Path;

fn setup() -> (Model<3>, ServoConfig, JVec<3>) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/default.toml");
    let sc = Scenario::load(&path).unwrap();
    let model = sc.robot.chain.clone().into_model::<3>().unwrap();
    let cfg = ServoConfig {
        time_constant_s: 0.02,
        accel_limit_rad_s2: 1e6,
        substeps: 10,
        wall: Wall::at_x(false, 10.0, 1e4, 10.0),
    };
    (model, cfg, JVec::<3>::new(0.0, 0.7, -1.2))
}

fn position(q_d: JVec<3>) -> JointCommand<3> {
    let mut c = JointCommand::torque(q_d, JVec::zeros(), JVec::zeros(), JVec::zeros());
    c.mode = CommandMode::Position;
    c
}

#[test]
fn a_step_in_q_d_decays_with_the_servo_time_constant() {
    let (model, cfg, q0) = setup();
    let mut s = PositionServo::new(model, cfg, q0);
    let step = JVec::<3>::new(0.01, -0.01, 0.005);
    s.write(&position(q0 + step), 1e-3).unwrap();
    let t = cfg.time_constant_s;
    for _ in 0..20 {
        s.step(1e-3).unwrap();
    }
    let e = s.read().q - (q0 + step);
    // After one time constant the error is e^-1 of the step (Euler with 0.1 ms substeps).
    for i in 0..3 {
        let want = step[i] * (-0.02f64 / t).exp();
        assert!((-e[i] - want).abs() < 0.01 * step[i].abs(), "joint {i}: {} against {want}", -e[i]);
    }
}

#[test]
fn a_hold_stops_the_arm_where_it_is() {
    let (model, cfg, q0) = setup();
    let mut s = PositionServo::new(model, cfg, q0);
    s.write(&position(q0 + JVec::repeat(0.2)), 1e-3).unwrap();
    for _ in 0..10 {
        s.step(1e-3).unwrap();
    }
    assert!(s.read().qd.norm() > 0.1, "moving");
    s.write(&JointCommand::hold(), 1e-3).unwrap();
    for _ in 0..10 {
        s.step(1e-3).unwrap();
    }
    let (q_a, qd) = (s.read().q, s.read().qd);
    assert!(qd.norm() < 1e-9, "{qd:?}");
    s.step(1e-3).unwrap();
    assert_eq!(s.read().q, q_a, "held");
}

#[test]
fn torque_commands_are_refused() {
    let (model, cfg, q0) = setup();
    let mut s = PositionServo::new(model, cfg, q0);
    for m in [CommandMode::Torque, CommandMode::Impedance] {
        let mut c = position(q0);
        c.mode = m;
        assert!(s.write(&c, 1e-3).is_err(), "{m:?}");
    }
}

#[test]
fn at_rest_it_reports_the_gravity_torque() {
    let (model, cfg, q0) = setup();
    let mut d = Data::new(&model);
    let g = gravity(&model, &mut d, &q0);
    let mut s = PositionServo::new(model, cfg, q0);
    s.write(&position(q0), 1e-3).unwrap();
    s.step(1e-3).unwrap();
    let r = s.read();
    assert!((r.tau_applied - g).norm() < 1e-9 * g.norm().max(1.0), "{:?} against g {g:?}", r.tau_applied);
    assert!(!r.contact && r.wrench == [0.0; 6]);
}
