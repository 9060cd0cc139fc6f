//! Robot math benchmarks: FK, Jacobian, RNEA, CRBA and forward dynamics for the arm
//! (3 joints) and the snake (10), and the cost of RNEA and CRBA against the number of
//! joints on generated chains of 3, 10, 30 and 100 joints.
//!
//! Run: `cargo bench --bench robot_math -- --warm-up-time 1 --measurement-time 2`
//!
//! Results on this machine, release, median (2 shared cores, other builds running, so
//! expect +/- 30 %; arm RNEA was 134-198 ns over three runs):
//!
//! | robot  | FK     | Jacobian | RNEA   | CRBA   | forward dynamics |
//! |--------|--------|----------|--------|--------|------------------|
//! | arm    | 84 ns  | 87 ns    | 198 ns | 150 ns | 278 ns           |
//! | snake  | 217 ns | 196 ns   | 441 ns | 587 ns | 1.26 us          |
//!
//! Cost vs number of joints (generated chains):
//!
//! | joints | RNEA    | RNEA / joint | CRBA    |
//! |--------|---------|--------------|---------|
//! | 3      | 136 ns  | 45 ns        | 147 ns  |
//! | 10     | 452 ns  | 45 ns        | 583 ns  |
//! | 30     | 1.31 us | 44 ns        | 2.46 us |
//! | 100    | 4.38 us | 44 ns        | 19.6 us |
//!
//! RNEA grows linearly (constant cost per joint); CRBA has a linear composite-body
//! pass plus the quadratic N(N+1)/2 entry loop, which dominates from ~30 joints on
//! (x8 from 30 to 100 joints against x3.3 for RNEA).
//!
//! URDF arms (`ur5` = `config/robots/ur5-like.urdf`, 6 joints; `panda` =
//! `panda-like.urdf` to `panda_hand_tcp`, 7 joints), medians on 2026-12-19, the machine
//! otherwise idle (runs beside other builds read up to x2):
//!
//! | robot | FK     | Jacobian | RNEA   | CRBA   | forward dynamics |
//! |-------|--------|----------|--------|--------|------------------|
//! | ur5   | 135 ns | 145 ns   | 279 ns | 353 ns | 643 ns           |
//! | panda | 161 ns | 162 ns   | 305 ns | 449 ns | 736 ns           |
//!
//! Pinocchio 4.1 on a 7-joint Panda-like arm, this machine: RNEA 0.80 us, CRBA
//! 0.39 us, ABA 1.65 us, frame Jacobian 0.36 us (issue 12's targets: RNEA at most
//! 0.35 us for 6 joints and 0.40 us for 7; `docs/robots.md`).
//!
//! For comparison, Pinocchio (C++, -O3 -march=native) measured on this machine:
//! arm RNEA 360-480 ns, snake RNEA about 1.24 us. Target: snake RNEA below 1 us
//! (met: 441 ns).

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use glam::DVec3;
use robot::dynamics::Wrench;
use robot::dynamics::crba::crba;
use robot::dynamics::forward::forward_dynamics;
use robot::dynamics::rnea::rnea;
use robot::kinematics::{forward_kinematics, jacobian};
use robot::spec::RobotSpec;
use robot::{Chain, Data, Joint, JointLimit, LinkInertia, Model, Pose};
use std::hint::black_box;

use robot::rng::XorShift as Rng;

fn load<const N: usize>(name: &str) -> Model<N> {
    let path = format!("{}/config/robots/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("robot file");
    RobotSpec::parse(&text, &path).expect("valid robot file").chain.into_model::<N>().expect("joint count")
}

fn load_tip<const N: usize>(name: &str, tip: &str) -> Model<N> {
    let path = format!("{}/config/robots/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("robot file");
    let spec = RobotSpec::parse_with_tip(&text, &path, Some(tip)).expect("valid robot file");
    spec.chain.into_model::<N>().expect("joint count")
}

/// A random serial chain of `N` revolute joints: DH-like placements (a 0.05-0.3 m,
/// d 0-0.2 m, twist 0 or +/-90 deg or random) and rod-like links (1-5 kg, COM halfway
/// along the link).
fn generated<const N: usize>(seed: u64) -> Model<N> {
    let mut rng = Rng::from_state(seed | 1);
    let mut joints = Vec::with_capacity(N);
    let mut links = Vec::with_capacity(N);
    for i in 0..N {
        let a = rng.uniform(0.05, 0.3);
        let d = rng.uniform(0.0, 0.2);
        let alpha = match i % 4 {
            0 => 0.0,
            1 => std::f64::consts::FRAC_PI_2,
            2 => -std::f64::consts::FRAC_PI_2,
            _ => rng.uniform(-3.0, 3.0),
        };
        let placement = if i == 0 { Pose::IDENTITY } else { Pose::dh(a, alpha, d, rng.uniform(-1.0, 1.0)) };
        joints.push(Joint::revolute(format!("j{i}"), placement, JointLimit::NONE));
        let m = rng.uniform(1.0, 5.0);
        let len = rng.uniform(0.1, 0.4);
        let axis = DVec3::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), 1.0);
        links.push(LinkInertia::axisymmetric(m, axis.normalize() * len / 2.0, axis, m * 1e-3, m * len * len / 12.0));
    }
    let tool = Pose::translation(DVec3::new(0.1, 0.0, 0.0));
    let chain = Chain { name: format!("generated-{N}"), joints, links, tool, gravity: DVec3::new(0.0, 0.0, -9.81) };
    chain.into_model::<N>().expect("N joints")
}

/// FK, Jacobian, RNEA, CRBA and forward dynamics of one robot.
fn bench_robot<const N: usize>(c: &mut Criterion, group_name: &str, model: &Model<N>) {
    let mut rng = Rng::from_state(0x5eed);
    let (q, qd, qdd) = (rng.vec::<N>(1.0), rng.vec::<N>(1.0), rng.vec::<N>(1.0));
    let w = Wrench { force: DVec3::new(10.0, 0.0, 0.0), moment: DVec3::ZERO };
    let mut data = Box::new(Data::new(model));
    let tau = rnea(model, &mut data, &q, &qd, &qdd, &w);
    let mut g = c.benchmark_group(group_name);
    g.bench_function("fk", |b| b.iter(|| forward_kinematics(model, &mut data, black_box(&q))));
    g.bench_function("jacobian", |b| b.iter(|| *jacobian(model, &mut data, black_box(&q))));
    g.bench_function("rnea", |b| {
        b.iter(|| rnea(model, &mut data, black_box(&q), black_box(&qd), black_box(&qdd), black_box(&w)))
    });
    g.bench_function("crba", |b| b.iter(|| crba(model, &mut data, black_box(&q))));
    g.bench_function("forward_dynamics", |b| {
        b.iter(|| forward_dynamics(model, &mut data, black_box(&q), black_box(&qd), black_box(&tau), black_box(&w)))
    });
    g.finish();
}

fn robots(c: &mut Criterion) {
    bench_robot(c, "arm", &load::<3>("arm.toml"));
    bench_robot(c, "snake", &load::<10>("snake.toml"));
    bench_robot(c, "ur5", &load::<6>("ur5-like.urdf"));
    bench_robot(c, "panda", &load_tip::<7>("panda-like.urdf", "panda_hand_tcp"));
}

/// RNEA and CRBA of one generated chain into the "cost vs number of joints" group.
fn scaling_point<const N: usize>(g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>) {
    let model = generated::<N>(N as u64 * 7919);
    let mut rng = Rng::from_state(N as u64);
    let (q, qd, qdd) = (rng.vec::<N>(1.0), rng.vec::<N>(1.0), rng.vec::<N>(1.0));
    // Data<100> holds a 100 x 100 mass matrix (80 kB): keep it on the heap.
    let mut data = Box::new(Data::new(&model));
    g.bench_with_input(BenchmarkId::new("rnea", N), &N, |b, _| {
        b.iter(|| rnea(&model, &mut data, black_box(&q), black_box(&qd), black_box(&qdd), &Wrench::ZERO))
    });
    g.bench_with_input(BenchmarkId::new("crba", N), &N, |b, _| {
        b.iter(|| {
            crba(&model, &mut data, black_box(&q));
            // Read the result in place rather than copy 80 kB out per iteration.
            black_box(data.mass[(N - 1, 0)])
        })
    });
}

fn scaling(c: &mut Criterion) {
    let mut g = c.benchmark_group("cost_vs_joints");
    scaling_point::<3>(&mut g);
    scaling_point::<10>(&mut g);
    scaling_point::<30>(&mut g);
    scaling_point::<100>(&mut g);
    g.finish();
}

criterion_group!(benches, robots, scaling);
criterion_main!(benches);
