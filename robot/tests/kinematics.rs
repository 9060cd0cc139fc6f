//! Forward kinematics against the seed's published values; Jacobian and Jdot qd
//! against finite differences of FK at random configurations.

mod common;
use common::*;
use glam::DVec3;
use robot::kinematics::{forward_kinematics, jacobian, jdot_qd};
use robot::spatial::rot_log;
use robot::{Data, JVec, Model};

#[test]
fn arm_home_pose_is_the_seeds_matrix() {
    let m = arm();
    let mut d = Data::new(&m);
    let t = forward_kinematics(&m, &mut d, &JVec::zeros()).to_matrix4();
    let seed = [[0.0, 0.0, 1.0, 2.0], [0.0, -1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 1.2], [0.0, 0.0, 0.0, 1.0]];
    for r in 0..4 {
        for c in 0..4 {
            assert!((t[r][c] - seed[r][c]).abs() < 1e-12, "T[{r}][{c}] = {} (seed {})", t[r][c], seed[r][c]);
        }
    }
}

#[test]
fn arm_start_pose_is_at_the_seeds_point() {
    let m = arm();
    let mut d = Data::new(&m);
    let q = JVec::<3>::new(0.0, 45f64.to_radians(), -45f64.to_radians());
    let p = forward_kinematics(&m, &mut d, &q).pos;
    assert!((p - DVec3::new(1.70711, 0.0, 1.90711)).abs().max_element() < 1e-5, "{p:?}");
    // ERRATA 1: the seed's [0, 90, -90] is another point.
    let q = JVec::<3>::new(0.0, 90f64.to_radians(), -90f64.to_radians());
    let p = forward_kinematics(&m, &mut d, &q).pos;
    assert!((p - DVec3::new(1.0, 0.0, 2.2)).abs().max_element() < 1e-12, "{p:?}");
}

#[test]
fn arm_fk_matches_the_seeds_symbolic_position() {
    // The seed's final column: [c1(c23 + c2), s1(c23 + c2), s23 + s2 + 1.2].
    let m = arm();
    let mut d = Data::new(&m);
    let mut rng = Rng::new(1);
    for _ in 0..100 {
        let q = rng.vec::<3>(3.0);
        let p = forward_kinematics(&m, &mut d, &q).pos;
        let (c1, s1) = (q[0].cos(), q[0].sin());
        let r = (q[1] + q[2]).cos() + q[1].cos();
        let h = (q[1] + q[2]).sin() + q[1].sin() + 1.2;
        assert!((p - DVec3::new(c1 * r, s1 * r, h)).length() < 1e-12);
    }
}

#[test]
fn snake_all_zero_reaches_one_metre() {
    let m = snake();
    let mut d = Data::new(&m);
    let t = forward_kinematics(&m, &mut d, &JVec::zeros());
    assert!((t.pos - DVec3::new(1.0, 0.0, 0.0)).length() < 1e-12, "{:?}", t.pos);
    assert!(t.rot.abs_diff_eq(glam::DMat3::IDENTITY, 1e-12));
}

fn check_jacobian<const N: usize>(m: &Model<N>, seed: u64) {
    let mut d = Data::new(m);
    let mut rng = Rng::new(seed);
    let h = 1e-6;
    for _ in 0..50 {
        let q = rng.vec::<N>(2.0);
        let j = *jacobian(m, &mut d, &q);
        for i in 0..N {
            let mut qp = q;
            qp[i] += h;
            let mut qm = q;
            qm[i] -= h;
            let tp = forward_kinematics(m, &mut d, &qp);
            let tm = forward_kinematics(m, &mut d, &qm);
            let v = (tp.pos - tm.pos) / (2.0 * h);
            // Angular velocity: log(R(q+h) R(q-h)^T) / 2h, base frame.
            let w = rot_log(tp.rot * tm.rot.transpose()) / (2.0 * h);
            for r in 0..3 {
                assert!((j[(r, i)] - v[r]).abs() < 1e-7, "linear J[{r},{i}] {} vs fd {}", j[(r, i)], v[r]);
                assert!(
                    (j[(r + 3, i)] - w[r]).abs() < 1e-7,
                    "angular J[{},{i}] {} vs fd {}",
                    r + 3,
                    j[(r + 3, i)],
                    w[r]
                );
            }
        }
    }
}

#[test]
fn arm_jacobian_matches_finite_differences() {
    check_jacobian(&arm(), 2);
}

#[test]
fn snake_jacobian_matches_finite_differences() {
    check_jacobian(&snake(), 3);
}

#[test]
fn arm_angular_columns_are_the_errata_ones() {
    // ERRATA 2: z_1 = [0,0,1], z_2 = z_3 = [sin q1, -cos q1, 0].
    let m = arm();
    let mut d = Data::new(&m);
    let q = JVec::<3>::new(0.7, -0.3, 0.4);
    let j = *jacobian(&m, &mut d, &q);
    let expect = [[0.0, 0.0, 1.0], [0.7f64.sin(), -0.7f64.cos(), 0.0], [0.7f64.sin(), -0.7f64.cos(), 0.0]];
    for (c, e) in expect.iter().enumerate() {
        for r in 0..3 {
            assert!((j[(r + 3, c)] - e[r]).abs() < 1e-12);
        }
    }
}

fn check_jdot<const N: usize>(m: &Model<N>, seed: u64) {
    let mut d = Data::new(m);
    let mut rng = Rng::new(seed);
    let h = 1e-6;
    for _ in 0..50 {
        let q = rng.vec::<N>(2.0);
        let qd = rng.vec::<N>(1.5);
        let a = jdot_qd(m, &mut d, &q, &qd);
        let jp = *jacobian(m, &mut d, &(q + qd * h));
        let jm = *jacobian(m, &mut d, &(q - qd * h));
        let fd = (jp - jm) / (2.0 * h) * qd;
        for r in 0..6 {
            assert!((a[r] - fd[r]).abs() < 1e-6 * (1.0 + fd[r].abs()), "Jdot qd [{r}] {} vs fd {}", a[r], fd[r]);
        }
    }
}

#[test]
fn arm_jdot_qd_matches_finite_differences() {
    check_jdot(&arm(), 4);
}

#[test]
fn snake_jdot_qd_matches_finite_differences() {
    check_jdot(&snake(), 5);
}

#[test]
fn urdf_arms_jacobian_matches_finite_differences() {
    check_jacobian(&ur5(), 6);
    check_jacobian(&panda(), 7);
    check_jacobian(&panda_finger(), 8);
    check_jacobian(&scara(), 9);
}

#[test]
fn urdf_arms_jdot_qd_matches_finite_differences() {
    check_jdot(&ur5(), 10);
    check_jdot(&panda(), 11);
    check_jdot(&panda_finger(), 12);
    check_jdot(&scara(), 13);
}
