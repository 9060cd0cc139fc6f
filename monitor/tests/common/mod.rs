//! Synthetic samples for the monitor's tests.
#![allow(dead_code)]

use contract::wire::{
    CommandSample, Expect, Header, ProcessInfo, StateSample, Status, TelemetrySample, kind, mode, phase,
};
use monitor::{Aggregator, checker_for_chain};
use robot::spec::RobotSpec;

pub const CTRL: u64 = 0x1111;
pub const HW: u64 = 0x2223;

pub fn chain() -> robot::Chain {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/robots/arm.toml");
    let text = std::fs::read_to_string(path).unwrap();
    RobotSpec::parse(&text, path).unwrap().chain
}

pub fn expect() -> Expect {
    Expect::for_model(&chain().into_model::<3>().unwrap())
}

pub fn aggregator() -> Aggregator {
    Aggregator::new(checker_for_chain(chain(), false).unwrap()).unwrap()
}

fn header(k: u16, sender: u64, seq: u64) -> Header {
    let mut h = Header::new(k, &expect(), sender);
    h.sequence = seq;
    h.tick = seq - 1;
    h.publish_time_ns = 1_000_000_000 + seq * 1_000_000;
    h
}

/// A valid telemetry sample of tick `seq - 1`, phase RUNNING.
pub fn telemetry(seq: u64) -> TelemetrySample {
    telemetry_from(CTRL, seq)
}

pub fn telemetry_from(sender: u64, seq: u64) -> TelemetrySample {
    let h = header(kind::TELEMETRY, sender, seq);
    let mut t = TelemetrySample { header: h, phase: phase::RUNNING, rate_hz: 1000.0, ..Default::default() };
    t.t_s = (seq - 1) as f64 * 1e-3;
    t.release_ns = h.publish_time_ns - 50_000;
    t.wake_ns = t.release_ns + 10_000;
    t.publish_ns = h.publish_time_ns;
    t.wake_latency_ns = 10_000;
    t.compute_ns = 20_000;
    t.state_age_ns = 30_000;
    t.round_trip_ns = 40_000;
    t.command_delivery_ns = 5_000;
    t.q_d[..3].copy_from_slice(&[0.0, 0.7, -0.7]);
    t.q[..3].copy_from_slice(&[0.0, 0.7, -0.7]);
    t.tau[..3].copy_from_slice(&[1.0, 2.0, 3.0]);
    t.ee_ref = [1.7, 0.0, 1.9];
    t.ee = [1.7, 0.0, 1.9];
    t.force = [10.0, 0.0, 0.0];
    t.tracking_error_m = 0.0;
    t.process =
        ProcessInfo { pid: 42, core: 1, sched_policy: 1, sched_priority: 80, memory_locked: 1, dma_latency_held: 0 };
    t
}

/// A valid state sample.
pub fn state(seq: u64) -> StateSample {
    state_from(HW, seq)
}

pub fn state_from(sender: u64, seq: u64) -> StateSample {
    let h = header(kind::STATE, sender, seq);
    let mut s = StateSample { header: h, control_mode: mode::TORQUE, ..Default::default() };
    s.q[..3].copy_from_slice(&[0.0, 0.7, -0.7]);
    s.tau_applied[..3].copy_from_slice(&[1.0, 2.0, 3.0]);
    s.ee_position = [1.7, 0.0, 1.9];
    s.status = Status::empty();
    s.process =
        ProcessInfo { pid: 43, core: 0, sched_policy: 1, sched_priority: 70, memory_locked: 1, dma_latency_held: 1 };
    s
}

/// A state in contact with wrench `f`.
pub fn contact_state(seq: u64, f: [f64; 3]) -> StateSample {
    let mut s = state(seq);
    s.status |= Status::CONTACT;
    s.wrench[..3].copy_from_slice(&f);
    s
}

/// A valid command sample.
pub fn command(seq: u64) -> CommandSample {
    let h = header(kind::COMMAND, CTRL, seq);
    let mut c = CommandSample { header: h, mode: mode::TORQUE, ..Default::default() };
    c.release_time_ns = h.publish_time_ns - 50_000;
    c.deadline_ns = c.release_time_ns + 1_000_000;
    c.q_d[..3].copy_from_slice(&[0.0, 0.7, -0.7]);
    c.kp[..3].copy_from_slice(&[3000.0, 3000.0, 2000.0]);
    c.kd[..3].copy_from_slice(&[150.0, 150.0, 80.0]);
    c
}

/// The contract's service `name` of payload `T` opened on `node` the way a program that
/// ignores the one-owner rule would: the contract's settings, but room for two
/// publishers (the owner and an intruder).
pub fn open_for_two<T>(
    node: &iceoryx2::node::Node<contract::ports::Svc>,
    name: &str,
) -> iceoryx2::service::port_factory::publish_subscribe::PortFactory<contract::ports::Svc, T, ()>
where
    T: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + Copy + 'static,
{
    node.service_builder(&iceoryx2::prelude::ServiceName::new(name).unwrap())
        .publish_subscribe::<T>()
        .history_size(1)
        .subscriber_max_buffer_size(contract::ports::MONITOR_BUFFER)
        .subscriber_max_borrowed_samples(4)
        .max_publishers(2)
        .max_subscribers(contract::ports::MAX_SUBSCRIBERS)
        .max_nodes(16)
        .enable_safe_overflow(true)
        .open_or_create()
        .unwrap()
}
