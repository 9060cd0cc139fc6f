//! Tick benchmarks: the whole controller tick (`Controller::step`, `measure_ee` off as
//! in the real-time loop) for the arm (default scenario) and the 10-joint snake
//! (`config/scenarios/snake-bench.toml`), one CLIK step for each, the simulator step,
//! and the cost of one sample through iceoryx2 in one process: loan, zero and write a
//! `CommandSample` in place, send, and drain it on the subscriber (`publish_in_place`
//! + `drain`), with the processes' pool allocator.
//!
//! Run: `cargo bench --bench tick -- --warm-up-time 1 --measurement-time 3`
//!
//! `rtbot bench` measures the same tick per call (median and tail over 1e6 ticks);
//! criterion gives the mean cost of a call in a tight loop.

use contract::names::Prefix;
use contract::ports::{Ipc, drain, publish_in_place};
use contract::scenario::Scenario;
use contract::wire::{Expect, Header, kind, mode};
use controller::step::{Controller, Measured};
use criterion::{Criterion, criterion_group, criterion_main};
use glam::{DMat3, DVec3};
use hardware::JointCommand;
use hardware_sim::plant::{Plant, PlantConfig};
use robot::{Data, JVec};
use std::hint::black_box;
use std::path::Path;

#[global_allocator]
static ALLOC: rtsys::pool::PoolAllocator = rtsys::pool::PoolAllocator;

fn scenario(name: &str) -> Scenario {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenarios").join(name);
    Scenario::load(&p).expect("scenario")
}

/// The controller as the process builds it, `measure_ee` off, and its start.
fn controller<const N: usize>(sc: &Scenario) -> (Controller<N>, JVec<N>) {
    let model = sc.robot.chain.clone().into_model::<N>().expect("joint count");
    let prepared = controller::setup::prepare(model.clone(), sc, false).expect("preflight");
    let cfg = controller::setup::step_config::<N>(sc, true);
    (Controller::new(model, cfg, sc.trajectory, prepared.q_start), prepared.q_start)
}

/// Whole tick in the RUNNING phase with perfect tracking (measured = last reference).
fn bench_tick<const N: usize>(c: &mut Criterion, group: &str, sc: &Scenario) {
    let (mut ctl, q0) = controller::<N>(sc);
    let dt = 1e-3;
    let mut m = Measured { q: q0, qd: JVec::<N>::zeros(), force: DVec3::new(10.0, 0.0, 0.0), safe_stop: false };
    // Through the approach (at least 0.5 s) into RUNNING.
    let mut k = 0u64;
    for _ in 0..1000 {
        let out = ctl.step(k as f64 * dt, Some(&m));
        m.q = out.q_d;
        m.qd = out.qd_d;
        k += 1;
    }
    assert_eq!(ctl.phase(), contract::wire::phase::RUNNING);
    let mut g = c.benchmark_group(group);
    g.bench_function("tick", |b| {
        b.iter(|| {
            let out = ctl.step(black_box(k as f64 * dt), Some(black_box(&m)));
            m.q = out.q_d;
            m.qd = out.qd_d;
            k += 1;
            out.tau_ff
        })
    });
    // One CLIK step on the trajectory.
    let model = ctl.model().clone();
    let clik = controller::setup::step_config::<N>(sc, true).clik;
    let mut data = Box::new(Data::new(&model));
    let mut q = q0;
    let mut t = 0.0;
    g.bench_function("clik_step", |b| {
        b.iter(|| {
            t += dt;
            let target = sc.trajectory.sample(t);
            clik.step(&model, &mut data, &mut q, black_box(&target), &DMat3::IDENTITY, dt).qdd
        })
    });
    g.finish();
}

/// One simulator period (all substeps) of the arm in contact with the wall.
fn bench_sim(c: &mut Criterion, sc: &Scenario) {
    let (mut ctl, q0) = controller::<3>(sc);
    let cfg = PlantConfig { hw: sc.hardware.clone(), wall: sc.wall, brake_time_constant_s: 0.005 };
    let mut plant = Plant::new(ctl.model().clone(), cfg, q0);
    let dt = 1e-3;
    let mut closed_loop = |plant: &mut Plant<3>, k: u64| {
        let (q, qd) = plant.measured();
        let m = Measured { q, qd, force: DVec3::new(plant.contact_force_n(), 0.0, 0.0), safe_stop: false };
        let out = ctl.step(k as f64 * dt, Some(&m));
        let mut cmd = if out.hold {
            JointCommand::hold()
        } else {
            JointCommand::torque(out.q_d, out.qd_d, out.tau_ff, out.tau_fb)
        };
        cmd.resume = out.resume;
        let _ = plant.accept(&cmd, dt);
    };
    for k in 0..2000 {
        closed_loop(&mut plant, k);
        plant.step(dt);
    }
    c.bench_function("arm/sim_step", |b| b.iter(|| plant.step(black_box(dt))));
}

/// Loan, write, send one CommandSample and drain it (one process, publisher and
/// subscriber of the contract's command service).
fn bench_sample(c: &mut Criterion) {
    let prefix = Prefix::new(&format!("crit{}", std::process::id())).unwrap();
    let ipc = Ipc::new(&prefix, "bench").expect("iceoryx2 node");
    let publisher = ipc.command_publisher().expect("publisher");
    let subscriber = ipc.command_subscriber(16).expect("subscriber");
    rtsys::pool::arm();
    let expect = Expect { model_hash: 1, n_joints: 3 };
    let mut seq = 0u64;
    c.bench_function("sample/loan_write_send_drain", |b| {
        b.iter(|| {
            seq += 1;
            let _ = publish_in_place(&publisher, |s| {
                s.header = Header::new(kind::COMMAND, &expect, 7);
                s.header.sequence = seq;
                s.mode = mode::TORQUE;
                for i in 0..3 {
                    s.q_d[i] = i as f64;
                    s.tau_ff[i] = 1.0;
                }
                s.header.publish_time_ns = rtsys::clock::now_ns();
            });
            let mut last = 0;
            drain(&subscriber, |s| last = s.header.sequence);
            assert_eq!(last, seq);
            last
        })
    });
}

fn ticks(c: &mut Criterion) {
    let arm = scenario("default.toml");
    let snake = scenario("snake-bench.toml");
    bench_tick::<3>(c, "arm", &arm);
    bench_tick::<10>(c, "snake", &snake);
    bench_sim(c, &arm);
    bench_sample(c);
}

criterion_group!(benches, ticks);
criterion_main!(benches);
