use robot::gaits::*;
use robot::spec::RobotSpec;
use robot::{JVec, Model};

fn snake() -> Model<10> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/robots/snake.toml");
    let text = std::fs::read_to_string(path).unwrap();
    RobotSpec::parse(&text, "snake.toml").unwrap().chain.into_model::<10>().unwrap()
}

#[test]
fn explore() {
    let m = snake();
    let a = 0.5625; let b = 0.375;
    let q0: JVec<10> = JVec::from_fn(|i, _| if i % 2 == 0 { a } else if (i / 2) % 2 == 0 { b } else { -b });
    let p0 = tool_point(&m, &q0);
    for k in [20.0, 50.0, 200.0] { for k0 in [0.0, 2.0, 10.0] { for (w0, lm) in [(0.01, 0.1), (0.003, 0.05), (0.03, 0.1)] { for dt in [1e-3] {
        let r = SeedHeadVelocity { start_m: p0, scale: 1.0 };
        let p = IvkParams { duration_s: 8.0, dt_s: dt, feedback_gain_per_s: k, null_space_gain_per_s: k0, manipulability_threshold_m3: w0, lambda_max_m: lm };
        let run = track_point(&m, &q0, &r, &p).unwrap();
        let worst = run.samples.iter().max_by(|x, y| (x.requested_m - x.reached_m).length().partial_cmp(&(y.requested_m - y.reached_m).length()).unwrap()).unwrap();
        let wmin = run.samples.iter().map(|s| s.manipulability_m3).fold(f64::INFINITY, f64::min);
        println!("k {k} k0 {k0} w0 {w0} lm {lm} dt {dt}: max {:.5} rms {:.5} clamps {:?} rate {:.2} worst t {:.3} wmin {wmin:.5} w(0) {:.4}", run.max_error_m, run.rms_error_m, run.clamps.clamped_samples, run.max_joint_rate_rad_s, worst.t_s, run.samples[0].manipulability_m3);
    }}}}
}
