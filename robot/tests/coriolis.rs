//! The Christoffel Coriolis matrix against RNEA, finite differences of M, and the
//! skew-symmetry of Mdot - 2C.

mod common;
use common::*;
use robot::dynamics::coriolis::{coriolis_matrix, mass_matrix_derivatives};
use robot::dynamics::crba::crba;
use robot::dynamics::rnea::coriolis_torque;
use robot::{Data, JVec, Model};

fn check<const N: usize>(m: &Model<N>, seed: u64) {
    let mut d = Data::new(m);
    let mut rng = Rng::new(seed);
    let h = 1e-6;
    for _ in 0..30 {
        let q = rng.vec::<N>(3.0);
        let qd = rng.vec::<N>(2.0);
        // dM/dq_k against central differences of CRBA.
        let dm = mass_matrix_derivatives(m, &mut d, &q);
        for k in 0..N {
            let mut qp = q;
            qp[k] += h;
            let mut qm = q;
            qm[k] -= h;
            let fd = (crba(m, &mut d, &qp) - crba(m, &mut d, &qm)) / (2.0 * h);
            assert!((dm[k] - fd).abs().max() < 1e-6, "dM/dq{k}: max error {}", (dm[k] - fd).abs().max());
        }
        let c = coriolis_matrix(m, &mut d, &q, &qd);
        // C qd equals the velocity terms of RNEA.
        let cq = coriolis_torque(m, &mut d, &q, &qd);
        let cqd = c * qd;
        for i in 0..N {
            assert_close(cqd[i], cq[i], 1e-9, &format!("(C qd)[{i}]"));
        }
        // Mdot - 2C is skew-symmetric, Mdot by finite differences along qd.
        let mdot = (crba(m, &mut d, &(q + qd * h)) - crba(m, &mut d, &(q - qd * h))) / (2.0 * h);
        let n = mdot - c * 2.0;
        assert!((n + n.transpose()).abs().max() < 1e-6, "Mdot - 2C not skew: {}", (n + n.transpose()).abs().max());
        // C(q, 0) = 0.
        assert!(coriolis_matrix(m, &mut d, &q, &JVec::zeros()).abs().max() == 0.0);
    }
}

#[test]
fn arm_coriolis() {
    check(&arm(), 41);
}

#[test]
fn snake_coriolis() {
    check(&snake(), 42);
}

#[test]
fn urdf_arms_coriolis() {
    check(&ur5(), 43);
    check(&panda(), 44);
    check(&panda_finger(), 45);
    check(&scara(), 46);
}
