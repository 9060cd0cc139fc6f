//! The simulated arm (`Plant`) against independent computations: energy, the first
//! step's acceleration from CRBA and gravity, the brakes, the torque-rate check, the
//! wall's spring and the impedance command's extrapolation.

use contract::scenario::{Scenario, Wall};
use contract::wire::Reject;
use glam::DVec3;
use hardware::{CommandMode, JointCommand};
use hardware_sim::plant::{EXTRAPOLATE_MAX_S, Plant, PlantConfig, extrapolate};
use robot::dynamics::crba::{crba, kinetic_energy};
use robot::dynamics::gravity::{gravity, potential_energy};
use robot::kinematics::forward_kinematics;
use robot::{Data, JVec, Model};
use std::path::Path;

/// The seed's arm, its default scenario's hardware settings, the wall as given.
fn setup(wall: Wall) -> (Model<3>, PlantConfig, JVec<3>) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/default.toml");
    let sc = Scenario::load(&path).unwrap();
    let model = sc.robot.chain.clone().into_model::<3>().unwrap();
    let q0 = JVec::<3>::from_column_slice(sc.start_q.as_deref().unwrap_or(&[0.0, 0.7, -1.2]));
    (model, PlantConfig { hw: sc.hardware.clone(), wall, brake_time_constant_s: 0.005 }, q0)
}

fn no_wall() -> Wall {
    Wall::at_x(false, 10.0, 1e4, 10.0)
}

fn torque(tau: JVec<3>) -> JointCommand<3> {
    JointCommand::torque(JVec::zeros(), JVec::zeros(), tau, JVec::zeros())
}

#[test]
fn an_unactuated_arm_keeps_its_energy() {
    let (model, cfg, q0) = setup(no_wall());
    let mut d = Data::new(&model);
    let mut plant = Plant::new(model.clone(), cfg, q0);
    plant.accept(&torque(JVec::zeros()), 1e-3).unwrap();
    let e0 = potential_energy(&model, &mut d, &q0);
    let mut swing = 0.0f64;
    for _ in 0..300 {
        plant.step(1e-3);
        let (q, qd) = (*plant.q(), *plant.qd());
        let e = kinetic_energy(&model, &mut d, &q, &qd) + potential_energy(&model, &mut d, &q);
        swing = swing.max(kinetic_energy(&model, &mut d, &q, &qd));
        assert!((e - e0).abs() < 0.01 * swing.max(1.0), "energy {e} J against {e0} J");
    }
    assert!(swing > 1.0, "the arm fell and moved ({swing} J of kinetic energy)");
}

#[test]
fn the_first_step_accelerates_as_m_inverse_times_torque_minus_gravity() {
    let (model, cfg, q0) = setup(no_wall());
    let mut d = Data::new(&model);
    let g = gravity(&model, &mut d, &q0);
    let tau = g * 0.5;
    let m = crba(&model, &mut d, &q0);
    let want = m.try_inverse().unwrap() * (tau - g);
    let mut plant = Plant::new(model, cfg.clone(), q0);
    // The applied torque ramps at the rate limit: let it reach the target first, with
    // the arm held by a gravity-compensating command (the ramp's share is then 0).
    plant.accept(&torque(g), 1e-3).unwrap();
    for _ in 0..20 {
        plant.step(1e-3);
    }
    assert!((plant.tau_applied() - g).norm() < 1e-9, "the ramp reached g");
    let qd_before = *plant.qd();
    plant.accept(&torque(tau), 1e-3).unwrap();
    let ramp_s = (g - tau).abs().max() / cfg.hw.torque_rate_limit_nm_per_s;
    assert!(ramp_s < 1e-3, "the torque change ramps within a period");
    plant.step(2e-2);
    let got = (plant.qd() - qd_before) / 2e-2;
    assert!((got - want).norm() < 0.05 * want.norm(), "qdd {got:?} against M^-1 (tau - g) {want:?}");
}

#[test]
fn the_brakes_stop_the_arm_and_apply_no_torque() {
    let (model, cfg, q0) = setup(no_wall());
    let mut plant = Plant::new(model, cfg, q0);
    plant.accept(&torque(JVec::zeros()), 1e-3).unwrap();
    for _ in 0..100 {
        plant.step(1e-3);
    }
    assert!(plant.qd().norm() > 0.1, "falling");
    plant.accept(&JointCommand::hold(), 1e-3).unwrap();
    for _ in 0..50 {
        plant.step(1e-3);
    }
    assert!(plant.qd().norm() < 1e-3 && plant.tau_applied().norm() == 0.0, "{:?}", plant.qd());
}

#[test]
fn a_torque_jump_beyond_the_rate_limit_is_refused_naming_the_joint() {
    let (model, cfg, q0) = setup(no_wall());
    let limit = cfg.hw.torque_rate_limit_nm_per_s;
    let mut plant = Plant::new(model, cfg, q0);
    plant.accept(&torque(JVec::zeros()), 1e-3).unwrap();
    plant.step(1e-3);
    let jump = JVec::<3>::new(0.0, 2.0 * limit * 1e-3, 0.0);
    match plant.accept(&torque(jump), 1e-3) {
        Err(Reject::TorqueRate { joint, jump_nm, limit_nm }) => {
            assert_eq!(joint, 1);
            assert!((jump_nm - 2.0 * limit * 1e-3).abs() < 1e-9 && (limit_nm - limit * 1e-3).abs() < 1e-9);
        }
        other => panic!("{other:?}"),
    }
    plant.accept(&torque(jump * 0.4), 1e-3).expect("within the limit");
    let mut pos = torque(JVec::zeros());
    pos.mode = CommandMode::Position;
    assert!(plant.accept(&pos, 1e-3).is_err(), "position commands are for position hardware");
}

#[test]
fn the_wall_pushes_back_as_its_spring_and_damper() {
    let (model, _, q0) = setup(no_wall());
    let mut d = Data::new(&model);
    let tip = forward_kinematics(&model, &mut d, &q0).pos;
    // A wall 2 mm behind the held tip, normal along -x: the tip is 2 mm inside it.
    let wall = Wall::at_x(true, tip.x - 0.002, 5e4, 0.0);
    let (_, cfg, _) = setup(wall);
    let mut plant = Plant::new(model, cfg, q0);
    plant.step(1e-3);
    let depth = wall.depth_m(plant.ee_position());
    assert!((depth - 0.002).abs() < 1e-4, "depth {depth} m");
    assert!((plant.contact_force_n() - 5e4 * depth).abs() < 1.0, "{} N", plant.contact_force_n());
    assert_eq!(wall.normal.dot(DVec3::X).abs(), 1.0);
}

#[test]
fn an_impedance_command_is_extrapolated_for_at_most_its_limit() {
    let (q, qd, qdd) = (JVec::<3>::new(0.1, 0.2, 0.3), JVec::<3>::new(1.0, -1.0, 0.5), JVec::<3>::new(2.0, 0.0, -4.0));
    let a = 0.5 * EXTRAPOLATE_MAX_S;
    let (qa, qda) = extrapolate(q, qd, qdd, a);
    for i in 0..3 {
        assert!((qa[i] - (q[i] + qd[i] * a + 0.5 * qdd[i] * a * a)).abs() < 1e-15);
        assert!((qda[i] - (qd[i] + qdd[i] * a)).abs() < 1e-15);
    }
    let (late, v) = extrapolate(q, qd, qdd, 10.0 * EXTRAPOLATE_MAX_S);
    let cap = extrapolate(q, qd, qdd, EXTRAPOLATE_MAX_S).0;
    assert_eq!(late, cap, "no farther than the limit");
    assert_eq!(v, JVec::<3>::zeros(), "and no speed from there");
}
