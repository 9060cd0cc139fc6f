//! RNEA against CRBA plus bias, against J^T w, and against the seed's link data.

mod common;
use common::*;
use glam::DVec3;
use robot::dynamics::Wrench;
use robot::dynamics::crba::crba;
use robot::dynamics::gravity::gravity;
use robot::dynamics::rnea::{bias, coriolis_torque, rnea};
use robot::kinematics::jacobian;
use robot::spec::square_tube_inertia;
use robot::{Data, JVec, Model};

fn check_rnea_equals_crba_plus_bias<const N: usize>(m: &Model<N>, seed: u64) {
    let mut d = Data::new(m);
    let mut rng = Rng::new(seed);
    for _ in 0..100 {
        let q = rng.vec::<N>(2.5);
        let qd = rng.vec::<N>(2.0);
        let qdd = rng.vec::<N>(3.0);
        let w = Wrench {
            force: DVec3::new(rng.uniform(-20., 20.), rng.uniform(-20., 20.), rng.uniform(-20., 20.)),
            moment: DVec3::new(rng.uniform(-2., 2.), rng.uniform(-2., 2.), rng.uniform(-2., 2.)),
        };
        let tau = rnea(m, &mut d, &q, &qd, &qdd, &w);
        let mm = crba(m, &mut d, &q);
        let b = bias(m, &mut d, &q, &qd);
        let j = *jacobian(m, &mut d, &q);
        let wv = nalgebra::Vector6::from_row_slice(&w.to_array());
        let expect = mm * qdd + b + j.transpose() * wv;
        for i in 0..N {
            assert_close(tau[i], expect[i], 1e-10, &format!("tau[{i}]"));
        }
        // Splitting the bias: C qd + g.
        let c = coriolis_torque(m, &mut d, &q, &qd);
        let g = gravity(m, &mut d, &q);
        for i in 0..N {
            assert_close(b[i], c[i] + g[i], 1e-10, &format!("bias[{i}]"));
        }
    }
}

#[test]
fn arm_rnea_equals_crba_plus_bias_plus_jt_w() {
    check_rnea_equals_crba_plus_bias(&arm(), 11);
}

#[test]
fn snake_rnea_equals_crba_plus_bias_plus_jt_w() {
    check_rnea_equals_crba_plus_bias(&snake(), 12);
}

#[test]
fn arm_links_are_the_errata_tubes() {
    let (m, ia, it) = square_tube_inertia(0.09, 0.08, 1.0, 7600.0);
    assert_close(m, 12.92, 1e-12, "mass");
    assert_close(ia, 0.031223, 1e-5, "axial inertia");
    assert_close(it, 1.092278, 1e-6, "transverse inertia");
    let arm = arm();
    for (i, l) in arm.links.iter().enumerate() {
        assert_close(l.mass_kg, 12.92, 1e-12, "link mass");
        assert_close(l.com_m.length(), 0.5, 1e-12, &format!("link {i} COM at mid-length"));
        // Eigen-structure: the tube axis (along the COM direction) has the axial inertia.
        let axis = l.com_m.normalize();
        assert_close(axis.dot(l.inertia_kg_m2 * axis), ia, 1e-12, "axial");
        let perp = axis.any_orthonormal_vector();
        assert_close(perp.dot(l.inertia_kg_m2 * perp), it, 1e-12, "transverse");
    }
    assert_close(arm.total_mass_kg(), 3.0 * 12.92, 1e-12, "total");
}

#[test]
fn arm_static_torques_at_home_by_hand() {
    // Home pose: links 2 and 3 horizontal along +x from the shoulder at z = 1.2.
    // Shoulder (q2) holds m g (0.5 + 1.5) about the horizontal axis, the elbow m g 0.5.
    let arm = arm();
    let mut d = Data::new(&arm);
    let g = gravity(&arm, &mut d, &JVec::zeros());
    let mg = 12.92 * 9.81;
    assert!(g[0].abs() < 1e-12);
    assert_close(g[1].abs(), mg * 2.0, 1e-12, "shoulder");
    assert_close(g[2].abs(), mg * 0.5, 1e-12, "elbow");
    // Raising the arm (q2 > 0 lifts the end effector) needs positive torque against gravity.
    assert!(g[1] > 0.0 && g[2] > 0.0, "{g:?}");
}

#[test]
fn pushing_along_x_at_home_needs_the_expected_torques() {
    // At home the end effector is at (2, 0, 1.2); pushing 10 N along +x on the wall.
    // Joint axes 2, 3 are along -y; a force along x at the shoulder height makes no
    // moment about them, and joint 1 (vertical axis) gets none either.
    let arm = arm();
    let mut d = Data::new(&arm);
    let w = Wrench { force: DVec3::new(10.0, 0.0, 0.0), moment: DVec3::ZERO };
    let z = JVec::<3>::zeros();
    let t = rnea(&arm, &mut d, &z, &z, &z, &w) - gravity(&arm, &mut d, &z);
    assert!(t.norm() < 1e-12, "{t:?}");
    // Pushing down (-z) 10 N at 2 m reach: the shoulder must supply -20 N m (q2 > 0 lifts).
    let w = Wrench { force: DVec3::new(0.0, 0.0, -10.0), moment: DVec3::ZERO };
    let t = rnea(&arm, &mut d, &z, &z, &z, &w) - gravity(&arm, &mut d, &z);
    assert_close(t[1], -20.0, 1e-12, "shoulder");
    assert_close(t[2], -10.0, 1e-12, "elbow");
}

#[test]
fn urdf_arms_rnea_equals_crba_plus_bias_plus_jt_w() {
    check_rnea_equals_crba_plus_bias(&ur5(), 13);
    check_rnea_equals_crba_plus_bias(&panda(), 14);
    check_rnea_equals_crba_plus_bias(&panda_finger(), 15);
    check_rnea_equals_crba_plus_bias(&scara(), 16);
}
