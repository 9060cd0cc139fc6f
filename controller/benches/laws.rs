//! Tick compute per law per arm: `Controller::step` (supervisor + law) in the RUNNING
//! phase, the arm on its reference, each call timed with two CLOCK_MONOTONIC reads
//! (one clock read included); median and 99th percentile over 200 000 ticks after
//! 2 000 warm-up ticks. Scenarios: default.toml (3 joints), ur5-pose-line.toml (6),
//! panda-pose-line.toml (7), each with every law.
//!
//! Run: `cargo bench -p controller --bench laws`

use contract::scenario::Scenario;
use controller::law::LAWS;
use controller::setup::prepare;
use controller::step::Measured;
use glam::DVec3;
use robot::JVec;
use std::hint::black_box;
use std::path::Path;

fn scenario(name: &str) -> Scenario {
    Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios").join(name)).expect("scenario")
}

/// (p50, p99) of the tick (ns).
fn ticks<const N: usize>(sc: &Scenario, law: &str) -> (u64, u64) {
    let mut sc = sc.clone();
    sc.controller.law = law.to_string();
    let model = sc.robot.chain.clone().into_model::<N>().expect("joint count");
    let mut p = prepare(model, &sc, false).expect("preflight");
    let f = DVec3::new(sc.wrench[0], sc.wrench[1], sc.wrench[2]);
    let mut m = Measured { q: p.q_start, qd: JVec::zeros(), force: f, safe_stop: false };
    let mut times = Vec::with_capacity(200_000);
    for k in 0..202_000u64 {
        let t0 = rtsys::clock::now_ns();
        let out = p.controller.step(black_box(k as f64 * 1e-3), Some(black_box(&m)));
        let t1 = rtsys::clock::now_ns();
        (m.q, m.qd) = (out.q_d, out.qd_d);
        if k >= 2_000 {
            times.push(t1 - t0);
        }
    }
    times.sort_unstable();
    (times[times.len() / 2], times[times.len() * 99 / 100])
}

fn main() {
    let (arm, ur5, panda) =
        (scenario("default.toml"), scenario("ur5-pose-line.toml"), scenario("panda-pose-line.toml"));
    println!("{:<22} {:>8} {:>8} {:>8}", "tick p50 / p99 (ns)", "arm (3)", "ur5 (6)", "panda (7)");
    for law in LAWS {
        let (a, u, p) = (ticks::<3>(&arm, law), ticks::<6>(&ur5, law), ticks::<7>(&panda, law));
        println!("{law:<22} {:>4}/{:<4} {:>4}/{:<4} {:>4}/{:<4}", a.0, a.1, u.0, u.1, p.0, p.1);
    }
}
