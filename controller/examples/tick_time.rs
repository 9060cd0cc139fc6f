use contract::scenario::Scenario;
use controller::setup::prepare;
use controller::step::Measured;
use glam::DVec3;
use robot::JVec;
use std::path::Path;
fn main() {
    let sc = Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/default.toml")).unwrap();
    let model = sc.robot.chain.clone().into_model::<3>().unwrap();
    let mut p = prepare(model, &sc, false).unwrap();
    let mut m = Measured { q: p.q_start, qd: JVec::zeros(), force: DVec3::new(10.0, 0.0, 0.0), safe_stop: false };
    for k in 0..1000 {
        let o = p.controller.step(k as f64 * 1e-3, Some(&m));
        m.q = o.q_d;
    }
    let t0 = std::time::Instant::now();
    let n = 1_000_000;
    let mut s = 0.0;
    for k in 1000..1000 + n {
        let o = p.controller.step(k as f64 * 1e-3, Some(&m));
        m.q = o.q_d;
        s += o.tau_ff[0];
    }
    println!("{:.1} ns per step ({s})", t0.elapsed().as_nanos() as f64 / n as f64);
    for spin in [0u64, 100_000, 900_000] {
        let mut v = Vec::new();
        let mut next = rtsys::clock::now_ns() + 1_000_000;
        for k in 0..2000 {
            rtsys::clock::wait_until_ns(next, spin);
            let a = rtsys::clock::now_ns();
            let o = p.controller.step(k as f64 * 1e-3, Some(&m));
            m.q = o.q_d;
            let b = rtsys::clock::now_ns();
            let o = p.controller.step(k as f64 * 1e-3 + 1e-6, Some(&m));
            m.q = o.q_d;
            let c = rtsys::clock::now_ns();
            v.push((b - a, c - b));
            next += 1_000_000;
        }
        v.sort();
        let mut w: Vec<u64> = v.iter().map(|x| x.1).collect();
        w.sort();
        println!("spin {spin}: first step p50 {} ns, second step p50 {} ns", v[v.len() / 2].0, w[w.len() / 2]);
    }
}
