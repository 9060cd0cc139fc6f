//! The hot path allocates nothing: the pure tick at all, and the whole IPC tick
//! (receive state, step, loan-write-send command and telemetry, notify) never from the
//! system allocator. This test binary's global allocator is the counting pool.

use contract::names::Prefix;
use contract::ports::{Ipc, drain_from, publish_in_place};
use contract::scenario::Scenario;
use contract::senders::SenderLedger;
use contract::wire::{CommandSample, Expect, Header, Ranges, StateSample, TelemetrySample, kind, mode};
use controller::setup::prepare;
use controller::step::Measured;
use glam::DVec3;
use robot::JVec;
use rtsys::pool::{self, PoolAllocator, ThreadCounts};
use std::path::Path;

#[global_allocator]
static ALLOC: PoolAllocator = PoolAllocator;

fn scenario() -> Scenario {
    Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/default.toml")).unwrap()
}

#[test]
fn pure_tick_allocates_nothing() {
    let sc = scenario();
    let model = sc.robot.chain.clone().into_model::<3>().unwrap();
    let mut p = prepare(model, &sc, false).unwrap();
    let mut m = Measured { q: p.q_start, qd: JVec::zeros(), force: DVec3::new(10.0, 0.0, 0.0), safe_stop: false };
    // Warm up (first calls may touch lazily initialised statics), then count.
    for k in 0..100 {
        let o = p.controller.step(k as f64 * 1e-3, Some(&m));
        m.q = o.q_d;
    }
    let before = ThreadCounts::now();
    let mut sum = 0.0;
    for k in 100..20_100 {
        let o = p.controller.step(k as f64 * 1e-3, Some(&m));
        m.q = o.q_d;
        m.qd = o.qd_d;
        sum += o.tau_ff[1];
    }
    let c = ThreadCounts::since(&before);
    assert!(sum.is_finite() && sum.abs() > 0.0);
    assert_eq!(c, ThreadCounts::default(), "the pure tick allocated: {c:?}");
    // It really ran the trajectory (not stuck in a hold).
    assert_eq!(p.controller.phase(), contract::wire::phase::RUNNING);
}

#[test]
fn ipc_tick_never_calls_the_system_allocator() {
    let sc = scenario();
    let model = sc.robot.chain.clone().into_model::<3>().unwrap();
    let expect = Expect::for_model(&model);
    let ranges = Ranges::from_model(&model, 0.2, 3.0);
    let mut p = prepare(model, &sc, false).unwrap();
    let prefix = Prefix::new(&format!("noalloc{}", std::process::id())).unwrap();
    let ipc = Ipc::new(&prefix, "noalloc").unwrap();
    let state_pub = ipc.state_publisher().unwrap();
    let state_sub = ipc.state_subscriber(8).unwrap();
    let cmd_pub = ipc.command_publisher().unwrap();
    let cmd_sub = ipc.command_subscriber(8).unwrap();
    let tel_pub = ipc.telemetry_publisher().unwrap();
    let notifier = ipc.notifier(&prefix.command_event()).unwrap();
    let listener = ipc.listener(&prefix.command_event()).unwrap();
    pool::arm();
    let mut state_senders = SenderLedger::default();
    let mut command_senders = SenderLedger::default();
    let q0 = p.q_start;
    let mut q = [q0[0], q0[1], q0[2]];
    let mut one_tick = |k: u64| {
        // The hardware's side: publish a state.
        publish_in_place(&state_pub, |s| {
            s.header = Header::new(kind::STATE, &expect, 1);
            s.header.sequence = k + 1;
            s.control_mode = mode::TORQUE;
            s.q[..3].copy_from_slice(&q);
            s.header.publish_time_ns = rtsys::clock::now_ns();
        })
        .unwrap();
        // The controller's tick.
        let mut newest: Option<StateSample> = None;
        drain_from(&state_sub, |origin, s| {
            if state_senders.judge(origin, k, || s.validate(&expect, &ranges)).is_ok() {
                newest = Some(*s);
            }
        });
        let s = newest.expect("a state");
        let m = Measured {
            q: JVec::<3>::from_fn(|i, _| s.q[i]),
            qd: JVec::zeros(),
            force: DVec3::new(10.0, 0.0, 0.0),
            safe_stop: false,
        };
        let o = p.controller.step(k as f64 * 1e-3, Some(&m));
        publish_in_place(&cmd_pub, |c| {
            c.header = Header::new(kind::COMMAND, &expect, 2);
            c.header.sequence = k + 1;
            c.mode = mode::TORQUE;
            for i in 0..3 {
                c.q_d[i] = o.q_d[i];
                c.tau_ff[i] = o.tau_ff[i];
            }
        })
        .unwrap();
        notifier.notify().unwrap();
        publish_in_place(&tel_pub, |t: &mut TelemetrySample| {
            t.header = Header::new(kind::TELEMETRY, &expect, 2);
            t.header.sequence = k + 1;
        })
        .unwrap();
        // The hardware's side again: take the command and the event.
        let mut got: Option<CommandSample> = None;
        drain_from(&cmd_sub, |origin, c| {
            if command_senders.judge(origin, k, || Ok(())).is_ok() {
                got = Some(*c);
            }
        });
        let _ = listener.try_wait(|_| {});
        let c = got.expect("a command");
        q = [c.q_d[0], c.q_d[1], c.q_d[2]];
    };
    for k in 0..200 {
        one_tick(k);
    }
    let before = ThreadCounts::now();
    for k in 200..5200 {
        one_tick(k);
    }
    let c = ThreadCounts::since(&before);
    assert_eq!(c.system, 0, "the IPC tick reached the system allocator: {c:?}");
    // iceoryx2 0.10 allocates one small block per loan (three loans per tick); the pool
    // serves them and gets them back within the tick.
    assert!(c.pool <= 3 * 5000, "{c:?}");
    assert_eq!(c.pool, c.deallocs, "every pool block came back: {c:?}");
    assert_eq!(state_senders.records().map(|r| r.accepted).sum::<u64>(), 5200, "every state judged and accepted");
}
