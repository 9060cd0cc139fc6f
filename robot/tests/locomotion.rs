//! Planar snake with anisotropic viscous friction (Liljeback, ch. 2).

use glam::DVec2;
use robot::snake::gaits::Serpenoid;
use robot::snake::locomotion::{LocomotionError, SnakeParams, SnakeSim, simulate};

const DT: f64 = 2e-4;

/// Liljeback's example gait: alpha = 30 deg, omega = 120 deg/s, delta = 40 deg.
fn gait(gamma_deg: f64) -> Serpenoid {
    Serpenoid::time_form(9, 30f64.to_radians(), 120f64.to_radians(), 40f64.to_radians(), gamma_deg.to_radians())
        .unwrap()
}

#[test]
fn anisotropic_friction_propels_the_snake_forward() {
    let p = SnakeParams::liljeback();
    assert!(DT <= p.stable_step_s());
    let body = p.body_length_m();
    let tr = simulate(&p, gait(0.0), 20.0, DT, &[0.0, 10.0, 20.0]).unwrap();
    let d = tr.net_displacement_m;
    // Measured: about (4.20, -0.75) m, i.e. 3 body lengths, average forward speed 0.215 m/s.
    assert!(d.length() > 1.0 * body, "displacement {d:?}");
    assert!(d.x > 0.9 * d.length(), "moves towards +x (the head end): {d:?}");
    assert!(tr.average_forward_speed_m_s > 0.1, "{}", tr.average_forward_speed_m_s);
    // Consistent direction: x increases over every 2 s window.
    for w in tr.cm_path.windows(201).step_by(200) {
        assert!(w[200].cm_m.x > w[0].cm_m.x + 0.1, "{:?} -> {:?}", w[0], w[200]);
    }
    assert_eq!(tr.snapshots.len(), 3);
    assert!(tr.snapshots.iter().all(|s| s.link_centres_m.len() == 10));
    assert_eq!(tr.clamps.clamped_samples, 0);
    // Snapshot links are joined: centres 2l apart (to the chord of the joint angle).
    let s = &tr.snapshots[2];
    for i in 0..9 {
        let gap = (s.link_centres_m[i + 1] - s.link_centres_m[i]).length();
        assert!(gap <= 2.0 * p.half_length_m + 1e-12 && gap > 1.8 * p.half_length_m, "{gap}");
    }
}

#[test]
fn isotropic_friction_gives_no_net_progress() {
    let aniso = simulate(&SnakeParams::liljeback(), gait(0.0), 20.0, DT, &[]).unwrap();
    let mut p = SnakeParams::liljeback();
    p.c_n = p.c_t;
    let iso = simulate(&p, gait(0.0), 20.0, DT, &[]).unwrap();
    let ratio = iso.net_displacement_m.length() / aniso.net_displacement_m.length();
    // Measured: 4e-18 m, i.e. zero to rounding (total friction is -c N p_dot).
    assert!(ratio < 0.02, "ratio {ratio}");
    assert!(iso.net_displacement_m.length() < 1e-9, "{:?}", iso.net_displacement_m);
    assert!(iso.average_forward_speed_m_s.abs() < 1e-9);
}

#[test]
fn free_snake_conserves_momentum_and_energy() {
    let mut p = SnakeParams::liljeback();
    p.c_t = 0.0;
    p.c_n = 0.0;
    let mut sim = SnakeSim::new(p).unwrap();
    let phi: Vec<f64> = (0..9).map(|k| 0.4 * (k as f64).sin()).collect();
    let phi_dot: Vec<f64> = (0..9).map(|k| (0.7 * k as f64).cos()).collect();
    sim.set_shape(&phi, &phi_dot, 0.2).unwrap();
    let v0 = DVec2::new(0.1, -0.05);
    sim.set_cm_velocity(v0);
    let (e0, l0) = (sim.kinetic_energy_j(), sim.angular_momentum_kg_m2_s());
    let c0 = sim.cm_position_m();
    assert!(e0 > 0.1 && l0.abs() > 0.05);
    for _ in 0..5000 {
        sim.step(1e-3).unwrap();
    }
    let t = sim.time_s();
    assert!((sim.cm_velocity_m_s() - v0).length() < 1e-12);
    assert!((sim.cm_position_m() - (c0 + v0 * t)).length() < 1e-9);
    assert!((sim.kinetic_energy_j() - e0).abs() < 1e-6 * e0, "{} vs {e0}", sim.kinetic_energy_j());
    assert!((sim.angular_momentum_kg_m2_s() - l0).abs() < 1e-6 * l0.abs());
    // The shape did change (the test is not vacuous).
    assert!((sim.joint_angle_rad(0).unwrap() - phi[0]).abs() > 0.05);
    assert_eq!(sim.joint_angle_rad(9), None);
    assert_eq!(sim.link_position_m(10), None);
    assert!(sim.link_velocity_m_s(9).is_some());
}

#[test]
fn positive_gamma_turns_clockwise() {
    let p = SnakeParams::liljeback();
    let straight = simulate(&p, gait(0.0), 10.0, DT, &[]).unwrap().heading_change_rad;
    let plus = simulate(&p, gait(10.0), 10.0, DT, &[]).unwrap().heading_change_rad;
    let minus = simulate(&p, gait(-10.0), 10.0, DT, &[]).unwrap().heading_change_rad;
    // Measured over 20 s: about -7.1 rad (+10 deg), +6.6 rad (-10 deg), -0.27 rad (0 deg).
    assert!(plus < straight - 1.5, "{plus} vs {straight}");
    assert!(minus > straight + 1.5, "{minus} vs {straight}");
}

#[test]
fn clamps_references_beyond_the_joint_limit() {
    let mut p = SnakeParams::liljeback();
    p.joint_limit_rad = 20f64.to_radians();
    let tr = simulate(&p, gait(0.0), 2.0, DT, &[]).unwrap();
    // |30 deg sin| > 20 deg for 2 acos(2/3) / pi = 46.5 % of the time per joint.
    let f = tr.clamps.clamped_fraction();
    assert!(f > 0.9, "{f}");
    assert!(tr.clamps.clamped_values as f64 / (9.0 * tr.clamps.samples as f64) > 0.4);
}

#[test]
fn bad_parameters_are_errors() {
    let mut p = SnakeParams::liljeback();
    p.links = 1;
    assert!(matches!(SnakeSim::new(p), Err(LocomotionError::TooFewLinks(1))));
    let mut p = SnakeParams::liljeback();
    p.mass_kg = f64::NAN;
    assert!(matches!(SnakeSim::new(p), Err(LocomotionError::InvalidParameter { name: "mass_kg", .. })));
    let p = SnakeParams::liljeback();
    let wrong = Serpenoid::time_form(4, 0.5, 1.0, 0.5, 0.0).unwrap();
    assert!(matches!(simulate(&p, wrong, 1.0, DT, &[]), Err(LocomotionError::GaitDof { gait: 4, joints: 9 })));
    assert!(simulate(&p, gait(0.0), 1.0, 0.0, &[]).is_err());
    // A step far beyond the stable one reports divergence instead of returning NaN.
    assert!(matches!(simulate(&p, gait(0.0), 1.0, 5e-3, &[]), Err(LocomotionError::Diverged { .. })));
}
