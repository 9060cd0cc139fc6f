//! Snake gaits, clamping and snake inverse velocity kinematics (seed Question 3).

use robot::snake::gaits::*;
use robot::spec::RobotSpec;
use robot::{JVec, Model};
use std::f64::consts::{FRAC_PI_4, PI};

fn snake() -> Model<10> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/robots/snake.toml");
    let text = std::fs::read_to_string(path).unwrap();
    RobotSpec::parse(&text, "snake.toml").unwrap().chain.into_model::<10>().unwrap()
}

fn peak<G: Gait>(g: &G, i: usize, period_s: f64) -> f64 {
    (0..4000).map(|k| g.joint(i, k as f64 * period_s / 4000.0).0.abs()).fold(0.0, f64::max)
}

#[test]
fn straight_snake_reaches_one_metre() {
    let p = tool_point(&snake(), &JVec::<10>::zeros());
    assert!((p.x - 1.0).abs() < 1e-12 && p.y.abs() < 1e-12 && p.z.abs() < 1e-12, "{p:?}");
}

#[test]
fn serpenoid_amplitude_for_the_seed_parameters() {
    let g = Serpenoid::hirose(&HiroseParams::seed(0.1)).unwrap();
    assert!((g.amplitude_rad.to_degrees() - 27.812).abs() < 1e-3, "{}", g.amplitude_rad.to_degrees());
    // Sampled peak equals the amplitude; the period is L / (Kn v) = 10 s.
    assert!((peak(&g, 3, 10.0).to_degrees() - 27.812).abs() < 1e-2);
    // Without the sin(Kn pi / n) factor the amplitude would be 2 alpha0 = 90 deg.
    let p = HiroseParams::seed(0.1);
    assert!(((2.0 * p.alpha0_rad).to_degrees() - 90.0).abs() < 1e-12);
    assert!(g.amplitude_rad < FRAC_PI_4 && 2.0 * p.alpha0_rad > FRAC_PI_4);
    assert_eq!(joints_exceeding_limits(&snake(), &g), 0);
}

#[test]
fn hirose_and_time_forms_agree() {
    let hp = HiroseParams { alpha0_rad: 0.6, kn: 1.5, length_m: 1.2, joints: 10, k1_per_m: 0.4, speed_m_s: 0.3 };
    let h = Serpenoid::hirose(&hp).unwrap();
    let n = hp.joints as f64;
    let a = 2.0 * hp.alpha0_rad * (hp.kn * PI / n).sin();
    let beta = 2.0 * hp.kn * PI / n;
    let omega = 2.0 * hp.kn * PI * hp.speed_m_s / hp.length_m;
    let gamma = hp.length_m / n * hp.k1_per_m;
    let tf = Serpenoid::time_form(10, a, omega, beta, gamma).unwrap();
    let shift = (beta + PI) / omega;
    for k in 0..200 {
        let t = k as f64 * 0.037;
        let s = hp.speed_m_s * t;
        for i in 0..10 {
            // ERRATA 10 literally, with the 1-based joint index i + 1.
            let literal = -2.0
                * hp.alpha0_rad
                * (hp.kn * PI / n).sin()
                * (2.0 * hp.kn * PI * s / hp.length_m + 2.0 * hp.kn * PI * (i + 1) as f64 / n).sin()
                + hp.length_m / n * hp.k1_per_m;
            assert!((h.joint(i, t).0 - literal).abs() < 1e-12);
            // Time form, shifted by (beta + pi) / omega.
            assert!((tf.joint(i, t + shift).0 - literal).abs() < 1e-9);
            assert!((tf.joint(i, t + shift).1 - h.joint(i, t).1).abs() < 1e-9);
        }
    }
}

#[test]
fn rates_are_the_derivative_of_the_angles() {
    let h = 1e-6;
    let serp = Serpenoid::time_form(9, 0.5, 2.1, 0.7, 0.1).unwrap();
    let seed = SeedSinusoid::seed();
    for k in 0..50 {
        let t = 0.13 * k as f64;
        for i in 0..9 {
            let fd = (serp.joint(i, t + h).0 - serp.joint(i, t - h).0) / (2.0 * h);
            assert!((fd - serp.joint(i, t).1).abs() < 1e-7);
        }
        for i in 0..10 {
            let fd = (seed.joint(i, t + h).0 - seed.joint(i, t - h).0) / (2.0 * h);
            assert!((fd - seed.joint(i, t).1).abs() < 1e-7);
        }
    }
}

#[test]
#[allow(clippy::approx_constant)] // 0.7853 is the seed's literal
fn seed_sinusoid_matches_the_seed() {
    let g = SeedSinusoid::seed();
    let (mut q, mut qd) = (JVec::<10>::zeros(), JVec::<10>::zeros());
    for k in 0..100 {
        let t = 0.21 * k as f64;
        g.sample(t, &mut q, &mut qd).unwrap();
        for (kk, j) in [1usize, 3, 5, 7, 9].into_iter().enumerate() {
            let seed = 0.7853 * (0.25 * PI * t + PI * kk as f64).sin();
            assert!((q[j] - seed).abs() < 1e-12);
        }
        for j in [0usize, 2, 4, 6, 8] {
            assert!((-1e-12..=FRAC_PI_4 + 1e-12).contains(&q[j]), "lift {} at {t}", q[j]);
        }
    }
    // The lift wave reaches both 0 and pi/4 within one period (8 s).
    let (lo, hi) =
        (0..8000).map(|k| g.joint(0, k as f64 * 1e-3).0).fold((9.0f64, -9.0f64), |a, v| (a.0.min(v), a.1.max(v)));
    assert!(lo < 1e-6 && (hi - FRAC_PI_4).abs() < 1e-6);
    // 0.7853 rad < pi/4: the seed's gait stays inside the +/- 45 deg actuators.
    let model = snake();
    assert_eq!(joints_exceeding_limits(&model, &g), 0);
    let mut stats = ClampStats::default();
    for k in 0..1000 {
        sample_clamped(&model, &g, k as f64 * 0.008, &mut q, &mut qd, &mut stats).unwrap();
    }
    assert_eq!((stats.samples, stats.clamped_samples), (1000, 0));
}

#[test]
fn over_limit_amplitude_is_clamped_and_counted() {
    let model = snake();
    // The seed's serpenoid without sin(Kn pi / n): amplitude 2 alpha0 = 90 deg on 10 joints.
    let g = Serpenoid::time_form(10, 2.0 * FRAC_PI_4, 2.0 * PI / 10.0, 2.0 * PI / 10.0, 0.0).unwrap();
    assert_eq!(joints_exceeding_limits(&model, &g), 10);
    let (mut q, mut qd) = (JVec::<10>::zeros(), JVec::<10>::zeros());
    let mut stats = ClampStats::default();
    let samples = 10_000;
    for k in 0..samples {
        let t = k as f64 * 10.0 / samples as f64;
        let n = sample_clamped(&model, &g, t, &mut q, &mut qd, &mut stats).unwrap();
        assert!(q.iter().all(|v| v.abs() <= FRAC_PI_4));
        assert!(n <= 10);
        for i in 0..10 {
            if q[i].abs() == FRAC_PI_4 {
                assert_eq!(qd[i], 0.0);
            }
        }
    }
    // |sin| > 1/2 for 2/3 of a period, for each joint.
    let frac = stats.clamped_values as f64 / (10.0 * samples as f64);
    assert!((frac - 2.0 / 3.0).abs() < 0.005, "{frac}");
    assert_eq!(stats.clamped_samples, samples as u64);
    // clamp_to_limits alone, including a NaN.
    let mut q = JVec::<10>::from_element(0.1);
    q[2] = 2.0;
    q[5] = -3.0;
    q[7] = f64::NAN;
    assert_eq!(clamp_to_limits(&model, &mut q), 3);
    assert_eq!((q[2], q[5], q[7], q[0]), (FRAC_PI_4, -FRAC_PI_4, 0.0, 0.1));
}

#[test]
fn bad_gait_parameters_are_errors() {
    let mut p = HiroseParams::seed(0.1);
    p.joints = 0;
    assert_eq!(Serpenoid::hirose(&p), Err(GaitError::NoJoints));
    let mut p = HiroseParams::seed(0.1);
    p.length_m = 0.0;
    assert!(matches!(Serpenoid::hirose(&p), Err(GaitError::InvalidParameter { name: "length_m", .. })));
    assert!(Serpenoid::time_form(0, 0.1, 1.0, 0.1, 0.0).is_err());
    assert!(Serpenoid::time_form(3, f64::NAN, 1.0, 0.1, 0.0).is_err());
    assert!(SeedSinusoid::new(0, 0.7, 1.0, PI, 0.7, 1.0).is_err());
    let g = Serpenoid::time_form(3, 0.1, 1.0, 0.1, 0.0).unwrap();
    let (mut q, mut qd) = (JVec::<10>::zeros(), JVec::<10>::zeros());
    assert_eq!(g.sample(0.0, &mut q, &mut qd), Err(GaitError::DofMismatch { gait: 3, output: 10 }));
}

#[test]
fn straight_snake_is_singular_along_x() {
    let model = snake();
    let mut data = robot::Data::new(&model);
    let j = robot::kinematics::jacobian(&model, &mut data, &JVec::<10>::zeros());
    assert!(j.row(0).amax() < 1e-12, "no joint moves the head along x");
    let j = robot::kinematics::jacobian(&model, &mut data, &seed_snake_start::<10>());
    assert!(j.row(0).amax() > 0.1);
}

#[test]
fn snake_ivk_tracks_the_seed_velocity() {
    let model = snake();
    let q0 = seed_snake_start::<10>();
    let reference = SeedHeadVelocity { start_m: tool_point(&model, &q0), scale: 1.0 };
    let params = IvkParams { duration_s: 8.0, ..IvkParams::default() };
    let run = track_point(&model, &q0, &reference, &params).unwrap();
    assert_eq!(run.samples.len(), 8001);
    // Measured: max 0.32 mm, RMS 0.24 mm, no clamps, peak joint rate 4.17 rad/s.
    assert!(run.max_error_m < 1e-3, "max error {} m", run.max_error_m);
    assert!(run.rms_error_m < 5e-4);
    for s in &run.samples {
        for i in 0..10 {
            let l = &model.joints[i].limit;
            assert!(s.q[i] >= l.lower_rad && s.q[i] <= l.upper_rad);
        }
    }
    // The reference really moves: 0.5 m along x, +/- 0.5 m in z.
    let last = run.samples.last().unwrap();
    assert!((last.requested_m.x - run.samples[0].requested_m.x - 0.5).abs() < 1e-9);
    let zs = run.samples.iter().map(|s| s.reached_m.z - reference.start_m.z);
    let (zmin, zmax) = zs.fold((0.0f64, 0.0f64), |a, z| (a.0.min(z), a.1.max(z)));
    assert!(zmin < -0.49 && zmax > 0.49);
    assert!(run.samples[0].requested_m == run.samples[0].reached_m);
}

#[test]
fn snake_ivk_damps_from_a_singular_start() {
    let model = snake();
    let q0 = JVec::<10>::zeros();
    let reference = SeedHeadVelocity { start_m: tool_point(&model, &q0), scale: 1.0 };
    let params = IvkParams { duration_s: 1.0, null_space_gain_per_s: 0.0, ..IvkParams::default() };
    let run = track_point(&model, &q0, &reference, &params).unwrap();
    // From the straight snake the head cannot follow (it is at the edge of the workspace);
    // damping keeps the rates bounded and the limits hold.
    assert_eq!(run.samples[0].manipulability_m3, 0.0);
    assert!(run.max_joint_rate_rad_s.is_finite() && run.max_joint_rate_rad_s < 200.0, "{}", run.max_joint_rate_rad_s);
    assert!(run.max_error_m > 0.05);
    assert!(run.samples.iter().all(|s| s.q.iter().all(|v| v.abs() <= FRAC_PI_4)));
    // Bad input is an error, not a panic.
    assert!(track_point(&model, &q0, &reference, &IvkParams { dt_s: 0.0, ..params }).is_err());
    let outside = JVec::<10>::from_element(1.0);
    assert!(track_point(&model, &outside, &reference, &params).is_err());
}

#[test]
fn snake_ivk_clamps_to_narrow_limits_and_counts() {
    let mut model = snake();
    for j in model.joints.iter_mut() {
        j.limit.lower_rad = -0.6;
        j.limit.upper_rad = 0.6;
    }
    let q0 = seed_snake_start::<10>();
    let reference = SeedHeadVelocity { start_m: tool_point(&model, &q0), scale: 1.0 };
    let run = track_point(&model, &q0, &reference, &IvkParams { duration_s: 2.0, ..IvkParams::default() }).unwrap();
    assert!(run.clamps.clamped_samples > 0, "{:?}", run.clamps);
    assert_eq!(run.samples.iter().filter(|s| s.clamped > 0).count() as u64, run.clamps.clamped_samples);
    assert!(run.samples.iter().all(|s| s.q.iter().all(|v| v.abs() <= 0.6)));
}
