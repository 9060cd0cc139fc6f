//! The simulated arm's measurement noise: Gaussian with the configured standard
//! deviations (rad, rad/s), zero mean, and the same numbers on every run (its source is
//! `robot::rng::XorShift` from a fixed state).

use contract::scenario::{Scenario, Wall};
use hardware_sim::plant::{Plant, PlantConfig};
use robot::JVec;
use robot::rng::XorShift;
use std::path::Path;

const NOISE_Q_RAD: f64 = 0.01;
const NOISE_QD_RAD_S: f64 = 0.2;

/// The seed's arm at rest, with noise and no transport delay.
fn noisy_plant() -> (Plant<3>, JVec<3>) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/default.toml");
    let sc = Scenario::load(&path).unwrap();
    let model = sc.robot.chain.clone().into_model::<3>().unwrap();
    let q0 = JVec::<3>::new(0.0, 0.7, -1.2);
    let mut hw = sc.hardware.clone();
    hw.noise_q_rad = NOISE_Q_RAD;
    hw.noise_qd_rad_s = NOISE_QD_RAD_S;
    hw.transport_delay_periods = 0;
    let cfg = PlantConfig { hw, wall: Wall::at_x(false, 10.0, 1e4, 10.0), brake_time_constant_s: 0.005 };
    (Plant::new(model, cfg, q0), q0)
}

#[test]
fn the_noise_has_the_configured_standard_deviation_and_zero_mean() {
    let (mut plant, q0) = noisy_plant();
    let n = 5000;
    let (mut eq, mut eqd) = (Vec::new(), Vec::new());
    for _ in 0..n {
        let (q, qd) = plant.measured();
        eq.extend((q - q0).iter().copied());
        eqd.extend(qd.iter().copied());
    }
    for (e, sd, what) in [(&eq, NOISE_Q_RAD, "q (rad)"), (&eqd, NOISE_QD_RAD_S, "qd (rad/s)")] {
        let mean = e.iter().sum::<f64>() / e.len() as f64;
        let std = (e.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / e.len() as f64).sqrt();
        assert!(mean.abs() < 0.05 * sd, "{what}: mean {mean}");
        assert!((std / sd - 1.0).abs() < 0.05, "{what}: standard deviation {std}, configured {sd}");
    }
}

#[test]
fn the_noise_is_the_same_on_every_run() {
    let (mut a, q0) = noisy_plant();
    let (mut b, _) = noisy_plant();
    // Drawn per joint, q's then qd's, from the fixed state.
    let mut r = XorShift::from_state(0x853c_49e6_748f_ea9b);
    for _ in 0..100 {
        let (qa, qda) = a.measured();
        assert_eq!((qa, qda), b.measured());
        for i in 0..3 {
            assert_eq!(qa[i], q0[i] + NOISE_Q_RAD * r.gauss(), "joint {i}");
            assert_eq!(qda[i], NOISE_QD_RAD_S * r.gauss(), "joint {i}");
        }
    }
}
