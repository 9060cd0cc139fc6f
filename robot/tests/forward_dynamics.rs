//! Forward dynamics inverts inverse dynamics; free motion conserves energy.

mod common;
use common::*;
use glam::DVec3;
use robot::dynamics::Wrench;
use robot::dynamics::crba::kinetic_energy;
use robot::dynamics::forward::forward_dynamics;
use robot::dynamics::gravity::potential_energy;
use robot::dynamics::rnea::rnea;
use robot::{Data, JVec, Model};

fn check<const N: usize>(m: &Model<N>, seed: u64) {
    let mut d = Data::new(m);
    let mut rng = Rng::new(seed);
    for _ in 0..100 {
        let q = rng.vec::<N>(3.0);
        let qd = rng.vec::<N>(2.0);
        let qdd = rng.vec::<N>(3.0);
        let w = Wrench { force: DVec3::new(rng.uniform(-5., 5.), 3.0, -1.0), moment: DVec3::new(0.1, 0.0, 0.2) };
        let tau = rnea(m, &mut d, &q, &qd, &qdd, &w);
        let back = forward_dynamics(m, &mut d, &q, &qd, &tau, &w).unwrap();
        for i in 0..N {
            assert!((back[i] - qdd[i]).abs() < 1e-8 * (1.0 + qdd[i].abs()), "qdd[{i}] {} vs {}", back[i], qdd[i]);
        }
    }
}

#[test]
fn arm_forward_dynamics_inverts_rnea() {
    check(&arm(), 51);
}

#[test]
fn snake_forward_dynamics_inverts_rnea() {
    check(&snake(), 52);
}

fn energy<const N: usize>(m: &Model<N>, d: &mut Data<N>, q: &JVec<N>, qd: &JVec<N>) -> f64 {
    kinetic_energy(m, d, q, qd) + potential_energy(m, d, q)
}

#[test]
fn arm_free_fall_conserves_energy() {
    // RK4 with zero torque: total energy stays constant to integration accuracy.
    let m = arm();
    let mut d = Data::new(&m);
    let mut q = JVec::<3>::new(0.3, 0.5, -0.2);
    let mut qd = JVec::<3>::new(0.5, 0.0, 0.3);
    let e0 = energy(&m, &mut d, &q, &qd);
    let dt = 1e-4;
    let zero = JVec::<3>::zeros();
    let mut f = |q: &JVec<3>, qd: &JVec<3>| forward_dynamics(&m, &mut d, q, qd, &zero, &Wrench::ZERO).unwrap();
    for _ in 0..10_000 {
        let k1v = qd;
        let k1a = f(&q, &qd);
        let k2v = qd + k1a * (dt / 2.0);
        let k2a = f(&(q + k1v * (dt / 2.0)), &k2v);
        let k3v = qd + k2a * (dt / 2.0);
        let k3a = f(&(q + k2v * (dt / 2.0)), &k3v);
        let k4v = qd + k3a * dt;
        let k4a = f(&(q + k3v * dt), &k4v);
        q += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (dt / 6.0);
        qd += (k1a + k2a * 2.0 + k3a * 2.0 + k4a) * (dt / 6.0);
    }
    let mut d2 = Data::new(&m);
    let e1 = energy(&m, &mut d2, &q, &qd);
    // The arm has swung far (about 1 s of free fall), yet energy is kept.
    assert!(q.norm() > 0.5);
    assert!((e1 - e0).abs() < 1e-6 * e0.abs().max(1.0), "energy drift {} J", e1 - e0);
}

#[test]
fn urdf_arms_forward_dynamics_inverts_rnea() {
    check(&ur5(), 53);
    check(&panda(), 54);
    check(&panda_finger(), 55);
    check(&scara(), 56);
}

/// RK4 free fall (zero torque) from `q`, `qd` for `steps` of `dt`; the energy drift (J)
/// and how far the joints moved.
fn free_fall<const N: usize>(m: &Model<N>, mut q: JVec<N>, mut qd: JVec<N>, dt: f64, steps: usize) -> (f64, f64, f64) {
    let mut d = Data::new(m);
    let e0 = energy(m, &mut d, &q, &qd);
    let q0 = q;
    let zero = JVec::<N>::zeros();
    let mut f = |q: &JVec<N>, qd: &JVec<N>| forward_dynamics(m, &mut d, q, qd, &zero, &Wrench::ZERO).unwrap();
    for _ in 0..steps {
        let k1v = qd;
        let k1a = f(&q, &qd);
        let k2v = qd + k1a * (dt / 2.0);
        let k2a = f(&(q + k1v * (dt / 2.0)), &k2v);
        let k3v = qd + k2a * (dt / 2.0);
        let k3a = f(&(q + k2v * (dt / 2.0)), &k3v);
        let k4v = qd + k3a * dt;
        let k4a = f(&(q + k3v * dt), &k4v);
        q += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (dt / 6.0);
        qd += (k1a + k2a * 2.0 + k3a * 2.0 + k4a) * (dt / 6.0);
    }
    let mut d2 = Data::new(m);
    (energy(m, &mut d2, &q, &qd) - e0, e0, (q - q0).norm())
}

#[test]
fn urdf_arms_free_fall_conserves_energy() {
    // 0.5 s of free fall: the arms swing far, energy stays to integration accuracy.
    let (de, e0, moved) =
        free_fall(&ur5(), JVec::<6>::from_fn(|i, _| 0.3 - 0.1 * i as f64), JVec::<6>::from_element(0.4), 1e-4, 5000);
    assert!(moved > 0.5 && de.abs() < 1e-6 * e0.abs().max(1.0), "ur5: moved {moved}, drift {de} J of {e0} J");
    let q = JVec::<7>::from_column_slice(&[0.1, -0.5, 0.2, -1.8, 0.3, 1.6, 0.4]);
    let (de, e0, moved) = free_fall(&panda(), q, JVec::<7>::from_element(0.3), 1e-4, 5000);
    assert!(moved > 0.5 && de.abs() < 1e-6 * e0.abs().max(1.0), "panda: moved {moved}, drift {de} J of {e0} J");
    // The SCARA's quill falls along -z (q grows): potential turns into kinetic energy.
    let (de, e0, moved) =
        free_fall(&scara(), JVec::<3>::new(0.2, 0.4, 0.05), JVec::<3>::new(1.0, -0.5, 0.0), 1e-4, 2000);
    assert!(moved > 0.1 && de.abs() < 1e-6 * e0.abs().max(1.0), "scara: moved {moved}, drift {de} J of {e0} J");
}
