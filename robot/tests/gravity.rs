//! Gravity torques against the gradient of the potential energy and against RNEA.

mod common;
use common::*;
use robot::dynamics::gravity::{gravity, potential_energy};
use robot::dynamics::rnea::bias;
use robot::{Data, JVec, Model};

fn check<const N: usize>(m: &Model<N>, seed: u64) {
    let mut d = Data::new(m);
    let mut rng = Rng::new(seed);
    let h = 1e-6;
    for _ in 0..100 {
        let q = rng.vec::<N>(3.0);
        let g = gravity(m, &mut d, &q);
        let b = bias(m, &mut d, &q, &JVec::zeros());
        for i in 0..N {
            let mut qp = q;
            qp[i] += h;
            let mut qm = q;
            qm[i] -= h;
            let fd = (potential_energy(m, &mut d, &qp) - potential_energy(m, &mut d, &qm)) / (2.0 * h);
            assert!((g[i] - fd).abs() < 1e-6 * (1.0 + fd.abs()), "g[{i}] = {} vs dP/dq = {fd}", g[i]);
            assert_close(g[i], b[i], 1e-11, "RNEA(q, 0, 0)");
        }
    }
}

#[test]
fn arm_gravity_is_the_potential_gradient() {
    check(&arm(), 31);
}

#[test]
fn snake_gravity_is_the_potential_gradient() {
    check(&snake(), 32);
}

#[test]
fn arm_link_one_gravity_torque_is_zero() {
    let m = arm();
    let mut d = Data::new(&m);
    let mut rng = Rng::new(33);
    for _ in 0..200 {
        let q = rng.vec::<3>(3.0);
        assert!(gravity(&m, &mut d, &q)[0].abs() < 1e-10);
    }
}

#[test]
fn urdf_arms_gravity_is_the_potential_gradient() {
    check(&ur5(), 33);
    check(&panda(), 34);
    check(&panda_finger(), 35);
    check(&scara(), 36);
}
