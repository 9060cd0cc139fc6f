//! The control laws against independent computations: computed torque against
//! `M(q) (qdd_d + Kd e_dot + Kp e) + C(q, qd) qd + g(q) + J^T w` from CRBA, the
//! Christoffel symbols and the potential energy; the impedance law against
//! `J^T (K x_err + D v_err) + ... + (I - J^T (J J^T)^-1 J) tau_0` with a dense inverse;
//! `clik_rnea_pd` against the same dynamics at the reference. Then each law in closed
//! loop with forward dynamics of each arm, following a line.

use controller::law::{ControlLaw, ImpedanceGains, Law, LawConfig, LawOutput, Reference};
use controller::step::Measured;
use glam::{DMat3, DVec3};
use nalgebra::{DMatrix, DVector};
use robot::dynamics::Wrench;
use robot::dynamics::coriolis::coriolis_matrix;
use robot::dynamics::crba::crba;
use robot::dynamics::forward::forward_dynamics;
use robot::dynamics::gravity::gravity;
use robot::ik::dls::{Clik, Damping, Posture, Task};
use robot::kinematics::{forward_kinematics, jacobian};
use robot::spatial::{rot_from_axis_angle, rot_log};
use robot::spec::RobotSpec;
use robot::trajectory::PoseSample;
use robot::{Data, JVec, Model};
use std::path::Path;

fn model<const N: usize>(file: &str, tip: Option<&str>) -> Model<N> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/robots").join(file);
    let text = std::fs::read_to_string(&p).unwrap();
    RobotSpec::parse_with_tip(&text, &p.display().to_string(), tip).unwrap().chain.into_model().unwrap()
}

/// Natural frequency of the Cartesian gains (rad/s).
const W: f64 = 40.0;

/// Gains for `model` at `q0`: joint gains in proportion to the mass matrix's diagonal
/// (20 rad/s, critically damped), Cartesian ones to the smallest task-space inertia
/// ([`W`]): the same error dynamics on light wrists and heavy shoulders. (The ur5's
/// wrist, 1.3e-4 kg m^2, goes unstable at 1 kHz from 60 rad/s.)
fn config<const N: usize>(model: &Model<N>, q0: &JVec<N>) -> LawConfig<N> {
    let task = if N >= 6 { Task::Pose } else { Task::Position };
    let rows = if N >= 6 { 6 } else { 3 };
    let mut d = Data::new(model);
    let mass = crba(model, &mut d, q0);
    let j = *jacobian(model, &mut d, q0);
    let lambda = (j * mass.try_inverse().unwrap() * j.transpose()).pseudo_inverse(1e-9).unwrap();
    let smallest = |r: usize| {
        let b = DMatrix::from_fn(3, 3, |a, c| lambda[(r + a, r + c)]);
        b.symmetric_eigenvalues().iter().copied().fold(f64::INFINITY, f64::min).max(1e-6)
    };
    let (lin, ang) = (smallest(0), if rows == 6 { smallest(3) } else { 1.0 });
    LawConfig {
        clik: Clik { gain_per_s: 50.0, damping: Damping::default(), task, enforce_limits: false },
        posture: (N > rows).then_some(Posture { rest: *q0, gain_per_s: 2.0 }),
        kp_nm_per_rad: JVec::from_fn(|i, _| 400.0 * mass[(i, i)]),
        kd_nm_s_per_rad: JVec::from_fn(|i, _| 40.0 * mass[(i, i)]),
        ct_kp_per_s2: JVec::from_fn(|i, _| 400.0 + 20.0 * i as f64),
        ct_kd_per_s: JVec::from_fn(|i, _| 40.0 + i as f64),
        impedance: ImpedanceGains {
            stiffness_n_per_m: W * W * lin,
            stiffness_nm_per_rad: W * W * ang,
            damping_n_s_per_m: 2.0 * W * lin,
            damping_nm_s_per_rad: 2.0 * W * ang,
        },
        posture_kp_nm_per_rad: 2.0,
        posture_kd_nm_s_per_rad: 0.5,
    }
}

/// The arms and a start configuration away from singularities.
struct Arm<const N: usize> {
    model: Model<N>,
    q0: JVec<N>,
}

fn arm3() -> Arm<3> {
    Arm { model: model("arm.toml", None), q0: JVec::<3>::new(0.0, 45f64.to_radians(), -45f64.to_radians()) }
}
fn ur5() -> Arm<6> {
    Arm { model: model("ur5-like.urdf", None), q0: JVec::<6>::from_column_slice(&[0.0, -1.0, 1.6, -2.2, -1.57, 0.3]) }
}
fn panda() -> Arm<7> {
    let q0 = JVec::<7>::from_column_slice(&[0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8]);
    Arm { model: model("panda-like.urdf", Some("panda_hand_tcp")), q0 }
}

/// A reference near the tip at `q0`, moving, turning, and a wrench; a measured state off
/// the reference.
fn situation<const N: usize>(arm: &Arm<N>) -> (Reference, Measured<N>) {
    let mut d = Data::new(&arm.model);
    let tip = forward_kinematics(&arm.model, &mut d, &arm.q0);
    let pose = PoseSample {
        p: tip.pos + DVec3::new(0.004, -0.003, 0.002),
        v: DVec3::new(0.05, 0.02, -0.03),
        a: DVec3::new(0.1, -0.2, 0.3),
        rot: rot_from_axis_angle(DVec3::new(1.0, 2.0, 0.5).normalize(), 0.02) * tip.rot,
        w: DVec3::new(0.1, -0.05, 0.2),
        dw: DVec3::new(0.3, 0.1, -0.2),
    };
    let wrench = Wrench { force: DVec3::new(10.0, -2.0, 3.0), moment: DVec3::new(0.5, 0.2, -0.1) };
    let m = Measured {
        q: arm.q0 + JVec::from_fn(|i, _| 0.01 * (i as f64 - 1.5)),
        qd: JVec::from_fn(|i, _| 0.2 - 0.07 * i as f64),
        force: DVec3::ZERO,
        safe_stop: false,
    };
    (Reference { pose, wrench, joint: None }, m)
}

fn run_law<const N: usize>(name: &str, arm: &Arm<N>) -> (LawOutput<N>, Reference, Measured<N>) {
    let mut law = Law::configure(name, &config(&arm.model, &arm.q0)).unwrap();
    assert_eq!(law.name(), name);
    law.reset(&arm.q0);
    let (r, m) = situation(arm);
    let mut out = LawOutput::default();
    let mut d = Data::new(&arm.model);
    law.update(&arm.model, &mut d, &r, &m, 1e-3, &mut out);
    assert_eq!(out.q_d, arm.q0, "the command is for the reference the law was reset to");
    (out, r, m)
}

/// `C(q, qd) qd + g(q) + J(q)^T w` from the Christoffel symbols and the potential energy.
fn bias_and_wrench<const N: usize>(model: &Model<N>, q: &JVec<N>, qd: &JVec<N>, w: &Wrench) -> JVec<N> {
    let mut d = Data::new(model);
    let j = *jacobian(model, &mut d, q);
    let wv = nalgebra::Vector6::new(w.force.x, w.force.y, w.force.z, w.moment.x, w.moment.y, w.moment.z);
    coriolis_matrix(model, &mut d, q, qd) * qd + gravity(model, &mut d, q) + j.transpose() * wv
}

fn close<const N: usize>(what: &str, a: &JVec<N>, b: &JVec<N>) {
    let err = (a - b).norm();
    assert!(err <= 1e-7 * (1.0 + b.norm()), "{what}: {a:?} vs {b:?} (|diff| {err:.3e})");
}

fn computed_torque_is_inverse_dynamics<const N: usize>(arm: &Arm<N>) {
    let (out, r, m) = run_law("computed_torque", arm);
    let cfg = config(&arm.model, &arm.q0);
    let mut d = Data::new(&arm.model);
    let mass = crba(&arm.model, &mut d, &m.q);
    let a_fb = (out.q_d - m.q).component_mul(&cfg.ct_kp_per_s2) + (out.qd_d - m.qd).component_mul(&cfg.ct_kd_per_s);
    let bias = bias_and_wrench(&arm.model, &m.q, &m.qd, &r.wrench);
    close("tau_ff", &out.tau_ff, &(mass * out.qdd_d + bias));
    close("tau_fb", &out.tau_fb, &(mass * a_fb));
    assert!(out.tau_fb.norm() > 1e-3, "the test state is off the reference");
}

#[test]
fn computed_torque_is_m_times_the_servo_acceleration_plus_bias() {
    computed_torque_is_inverse_dynamics(&arm3());
    computed_torque_is_inverse_dynamics(&ur5());
    computed_torque_is_inverse_dynamics(&panda());
}

/// The impedance torque from dense matrices: the task rows of J, the spring and damper,
/// the null-space projector `I - J^T (J J^T)^-1 J`.
fn impedance_is_a_spring_on_the_tip<const N: usize>(arm: &Arm<N>) {
    let (out, r, m) = run_law("cartesian_impedance", arm);
    let cfg = config(&arm.model, &arm.q0);
    let g = cfg.impedance;
    let mut d = Data::new(&arm.model);
    let j6 = *jacobian(&arm.model, &mut d, &m.q);
    let (p, rot) = (d.tool.pos, d.tool.rot);
    let rows = if N >= 6 { 6 } else { 3 };
    let j = DMatrix::from_fn(rows, N, |a, b| j6[(a, b)]);
    let v = j6 * m.qd;
    let (ep, eo) = (r.pose.p - p, rot_log(r.pose.rot * rot.transpose()));
    let f = DVector::from_fn(rows, |i, _| match i {
        0..3 => g.stiffness_n_per_m * ep[i] + g.damping_n_s_per_m * (r.pose.v[i] - v[i]),
        _ => g.stiffness_nm_per_rad * eo[i - 3] + g.damping_nm_s_per_rad * (r.pose.w[i - 3] - v[i]),
    });
    let spring = j.transpose() * f;
    let tau0 = DVector::from_fn(N, |i, _| 2.0 * (arm.q0[i] - m.q[i]) - 0.5 * m.qd[i]);
    let proj = DMatrix::identity(N, N) - j.transpose() * (&j * j.transpose()).try_inverse().unwrap() * &j;
    let posture = if N > rows { proj * tau0 } else { DVector::zeros(N) };
    let expect_fb = JVec::<N>::from_fn(|i, _| spring[i] + posture[i]);
    close("tau_fb", &out.tau_fb, &expect_fb);
    let mass = crba(&arm.model, &mut d, &m.q);
    close("tau_ff", &out.tau_ff, &(mass * out.qdd_d + bias_and_wrench(&arm.model, &m.q, &m.qd, &r.wrench)));
    if N > rows {
        let in_task = &j * DVector::from_fn(N, |i, _| posture[i]);
        assert!(in_task.norm() < 1e-9 * (1.0 + posture.norm()), "the posture torque moves the tip: {in_task}");
        assert!(posture.norm() > 1e-3, "the posture term is exercised");
    }
}

#[test]
fn cartesian_impedance_is_a_spring_and_damper_mapped_by_j_transpose() {
    impedance_is_a_spring_on_the_tip(&arm3());
    impedance_is_a_spring_on_the_tip(&ur5());
    impedance_is_a_spring_on_the_tip(&panda());
}

fn clik_rnea_pd_is_inverse_dynamics_at_the_reference<const N: usize>(arm: &Arm<N>) {
    let (out, r, m) = run_law("clik_rnea_pd", arm);
    let cfg = config(&arm.model, &arm.q0);
    let mut d = Data::new(&arm.model);
    let mass = crba(&arm.model, &mut d, &out.q_d);
    let ff = mass * out.qdd_d + bias_and_wrench(&arm.model, &out.q_d, &out.qd_d, &r.wrench);
    close("tau_ff", &out.tau_ff, &ff);
    let pd = (out.q_d - m.q).component_mul(&cfg.kp_nm_per_rad) + (out.qd_d - m.qd).component_mul(&cfg.kd_nm_s_per_rad);
    close("tau_fb", &out.tau_fb, &pd);
    // The joint velocity realises the tip velocity with error feedback (no damping here).
    let j = *jacobian(&arm.model, &mut d, &out.q_d);
    let v = j * out.qd_d;
    let want = r.pose.v + (r.pose.p - d.tool.pos) * 50.0;
    assert!((DVec3::new(v[0], v[1], v[2]) - want).length() < 1e-9, "{v:?} vs {want:?}");
    if N >= 6 {
        let wo = r.pose.w + rot_log(r.pose.rot * d.tool.rot.transpose()) * 50.0;
        assert!((DVec3::new(v[3], v[4], v[5]) - wo).length() < 1e-9, "angular {v:?} vs {wo:?}");
    }
}

#[test]
fn clik_rnea_pd_is_rnea_at_the_reference_plus_joint_pd() {
    clik_rnea_pd_is_inverse_dynamics_at_the_reference(&arm3());
    clik_rnea_pd_is_inverse_dynamics_at_the_reference(&ur5());
    clik_rnea_pd_is_inverse_dynamics_at_the_reference(&panda());
}

/// Each law in closed loop with the arm's forward dynamics (1 kHz, 10 substeps, torque
/// held over a period): a 5 cm minimum-jerk line down in 2 s with a wrist turn of 0.2
/// rad for full-pose arms. Returns the largest tip position (m) and orientation (rad)
/// errors against the reference.
fn closed_loop<const N: usize>(name: &str, arm: &Arm<N>) -> (f64, f64) {
    let cfg = config(&arm.model, &arm.q0);
    let mut law = Law::configure(name, &cfg).unwrap();
    law.reset(&arm.q0);
    let mut d = Data::new(&arm.model);
    let tip = forward_kinematics(&arm.model, &mut d, &arm.q0);
    let (mut q, mut qd) = (arm.q0, JVec::<N>::zeros());
    let mut out = LawOutput::default();
    let (dt, turn) = (1e-3, if N >= 6 { 0.2 } else { 0.0 });
    let axis = DVec3::new(0.3, -0.4, 1.0).normalize();
    let (mut e_p, mut e_o) = (0.0f64, 0.0f64);
    for k in 0..3000 {
        let t = k as f64 * dt;
        let u = (t / 2.0).min(1.0);
        let (s, ds, dds) = if t < 2.0 {
            (
                10.0 * u.powi(3) - 15.0 * u.powi(4) + 6.0 * u.powi(5),
                (30.0 * u * u - 60.0 * u.powi(3) + 30.0 * u.powi(4)) / 2.0,
                (60.0 * u - 180.0 * u * u + 120.0 * u.powi(3)) / 4.0,
            )
        } else {
            (1.0, 0.0, 0.0)
        };
        let dir = DVec3::new(0.0, 0.0, -0.05);
        let rot: DMat3 = rot_from_axis_angle(axis, turn * s) * tip.rot;
        let pose = PoseSample {
            p: tip.pos + dir * s,
            v: dir * ds,
            a: dir * dds,
            rot,
            w: axis * turn * ds,
            dw: axis * turn * dds,
        };
        let r = Reference { pose, wrench: Wrench::ZERO, joint: None };
        let m = Measured { q, qd, force: DVec3::ZERO, safe_stop: false };
        law.update(&arm.model, &mut d, &r, &m, dt, &mut out);
        let now = forward_kinematics(&arm.model, &mut d, &q);
        if k > 0 {
            e_p = e_p.max((now.pos - pose.p).length());
            e_o = e_o.max(rot_log(pose.rot * now.rot.transpose()).length());
        }
        let tau = out.tau_ff + out.tau_fb;
        for _ in 0..10 {
            let qdd = forward_dynamics(&arm.model, &mut d, &q, &qd, &tau, &Wrench::ZERO).unwrap();
            qd += qdd * (dt / 10.0);
            q += qd * (dt / 10.0);
        }
    }
    (e_p, e_o)
}

fn every_law_follows_a_line_on<const N: usize>(arm: &Arm<N>, what: &str) {
    for name in controller::law::LAWS {
        let (e_p, e_o) = closed_loop(name, arm);
        assert!(e_p < 1e-3, "{what} {name}: tip error {:.3} mm", e_p * 1e3);
        if N >= 6 {
            assert!(e_o < 0.1f64.to_radians(), "{what} {name}: orientation error {:.3} deg", e_o.to_degrees());
        }
        println!("{what} {name}: tip error max {:.1} um, orientation {:.4} deg", e_p * 1e6, e_o.to_degrees());
    }
}

#[test]
fn every_law_follows_a_line_in_closed_loop() {
    every_law_follows_a_line_on(&arm3(), "arm");
    every_law_follows_a_line_on(&ur5(), "ur5");
    every_law_follows_a_line_on(&panda(), "panda");
}

#[test]
fn an_unknown_law_is_named() {
    let e = Law::<3>::configure("pid", &config(&arm3().model, &arm3().q0)).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("`pid`") && msg.contains("computed_torque"), "{msg}");
}

/// A scenario naming a law the registry does not have is refused by the controller's
/// setup, naming the file, the line and the field, and listing the laws.
#[test]
fn a_scenario_with_an_unknown_law_is_refused_where_it_names_it() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let text = std::fs::read_to_string(root.join("config/scenarios/ur5-pose-line.toml")).unwrap();
    assert!(text.contains("law = \"clik_rnea_pd\""));
    let line = text.lines().position(|l| l.starts_with("law = ")).unwrap() + 1;
    let path = root.join("config/scenarios/.laws-unknown-law-test.toml");
    std::fs::write(&path, text.replace("law = \"clik_rnea_pd\"", "law = \"pid\"")).unwrap();
    let sc = contract::scenario::Scenario::load(&path);
    std::fs::remove_file(&path).unwrap();
    let sc = sc.expect("the contract leaves the law's name to the controller");
    assert_eq!(sc.controller.law, "pid");
    let model: Model<6> = sc.robot.chain.clone().into_model().unwrap();
    let e = controller::setup::prepare(model, &sc, false).err().expect("an unknown law is refused");
    let msg = e.to_string();
    let at = format!(".laws-unknown-law-test.toml:{line}:");
    assert!(msg.contains(&at) && msg.contains("controller.law") && msg.contains("`pid`"), "{msg}");
    for law in controller::law::LAWS {
        assert!(msg.contains(law), "{msg} lists {law}");
    }
}

/// The contract's default law (a scenario without `law`) is the registry's first, and
/// every registered name configures its own law.
#[test]
fn the_default_law_is_registered_and_every_name_configures_its_law() {
    assert_eq!(controller::law::LAWS[0], contract::scenario::DEFAULT_LAW);
    for name in controller::law::LAWS {
        let law = Law::<3>::configure(name, &config(&arm3().model, &arm3().q0)).unwrap();
        assert_eq!(law.name(), *name);
    }
}
