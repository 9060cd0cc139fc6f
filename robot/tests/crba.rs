//! The mass matrix against kinetic energy and column-wise RNEA.

mod common;
use common::*;
use robot::dynamics::Wrench;
use robot::dynamics::crba::{crba, kinetic_energy};
use robot::dynamics::rnea::{bias, rnea};
use robot::{Data, JVec, Model};

fn check<const N: usize>(m: &Model<N>, seed: u64) {
    let mut d = Data::new(m);
    let mut rng = Rng::new(seed);
    for _ in 0..100 {
        let q = rng.vec::<N>(3.0);
        let qd = rng.vec::<N>(2.0);
        let mm = crba(m, &mut d, &q);
        // Symmetric positive definite.
        assert!((mm - mm.transpose()).abs().max() < 1e-12);
        assert!(mm.cholesky().is_some(), "M not positive definite at {q:?}");
        let v = rng.vec::<N>(1.0);
        assert!(v.dot(&(mm * v)) > 0.0);
        // Kinetic energy from body velocities equals qd^T M qd / 2.
        let ke = kinetic_energy(m, &mut d, &q, &qd);
        assert_close(ke, 0.5 * qd.dot(&(mm * qd)), 1e-10, "kinetic energy");
        // Column i of M = RNEA(q, 0, e_i) - g.
        let g = bias(m, &mut d, &q, &JVec::zeros());
        for i in 0..N {
            let mut e = JVec::<N>::zeros();
            e[i] = 1.0;
            let col = rnea(m, &mut d, &q, &JVec::zeros(), &e, &Wrench::ZERO) - g;
            for r in 0..N {
                assert_close(mm[(r, i)], col[r], 1e-10, &format!("M[{r},{i}]"));
            }
        }
    }
}

#[test]
fn arm_mass_matrix() {
    check(&arm(), 21);
}

#[test]
fn snake_mass_matrix() {
    check(&snake(), 22);
}

#[test]
fn arm_mass_matrix_does_not_depend_on_q1() {
    let m = arm();
    let mut d = Data::new(&m);
    let a = crba(&m, &mut d, &JVec::<3>::new(0.0, 0.3, -0.4));
    let b = crba(&m, &mut d, &JVec::<3>::new(2.1, 0.3, -0.4));
    assert!((a - b).abs().max() < 1e-12);
}

#[test]
fn urdf_arms_mass_matrix() {
    check(&ur5(), 23);
    check(&panda(), 24);
    check(&panda_finger(), 25);
    check(&scara(), 26);
}
