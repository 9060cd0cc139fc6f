//! The Aggregator on synthetic samples: continuity, verdict, statistics, rejects.

mod common;

use common::*;
use contract::wire::{FUTURE_MARGIN_NS, Reject, Status, TelemetryFlags, phase};
use monitor::aggregate::{DEADLINE_MISS_KEEP, StreamKind};
use monitor::{LatencyKind, Report, RunMeta, Verdict, verdict};
use robot::rng::XorShift;

fn code(name: &str) -> usize {
    Reject::CODE_NAMES.iter().position(|n| *n == name).unwrap()
}

#[test]
fn sequence_gaps_are_counted_as_monitor_missed() {
    let mut a = aggregator();
    for seq in [1, 2, 3, 6, 7, 10] {
        a.on_telemetry(&telemetry(seq)).unwrap();
    }
    let t = a.stream(StreamKind::Telemetry);
    assert_eq!((t.received, t.accepted, t.missed, t.senders), (6, 6, 4, 1));
    // States: the monitor attached late (first seen is 5) and missed 8.
    for seq in [5, 6, 7, 9] {
        a.on_state(&state(seq)).unwrap();
    }
    let s = a.stream(StreamKind::State);
    assert_eq!((s.missed, s.missed_before_attach), (1, 4));
    assert_eq!(a.monitor_missed(), 5);
    assert_eq!(a.missed_before_attach(), 4);
    // Ticks count what the controller ran (its sequence), not what the monitor received.
    assert_eq!(a.ticks(), 10);
}

#[test]
fn rejected_samples_arrived_and_are_never_counted_as_missed() {
    let mut a = aggregator();
    // One publisher, sequences 1..=20; five refused for their header.
    for seq in 1..=20 {
        let mut t = telemetry(seq);
        match seq {
            1 | 5 | 15 => t.header.magic = 0xdead_beef,
            9 => t.header.contract_version = 99,
            10 => t.header.model_hash ^= 1,
            _ => {}
        }
        let r = a.on_telemetry(&t);
        assert_eq!(r.is_err(), [1, 5, 9, 10, 15].contains(&seq), "{seq}: {r:?}");
    }
    let t = a.stream(StreamKind::Telemetry);
    assert_eq!((t.received, t.accepted, t.rejected), (20, 15, 5));
    assert_eq!((t.missed, t.missed_before_attach, t.out_of_order, t.senders), (0, 0, 0, 1));
    assert_eq!((a.monitor_missed(), a.rejected_samples()), (0, 5));
    // A sample that never arrived is missed; one refused unread beside it is not.
    let mut t = telemetry(22);
    t.header.magic = 0;
    a.on_telemetry(&t).unwrap_err();
    a.on_telemetry(&telemetry(24)).unwrap();
    assert_eq!((a.monitor_missed(), a.rejected_samples()), (2, 6), "21 and 23 never arrived");
    let r = Report::build(&a, &RunMeta::default());
    assert_eq!((r.safety.monitor_missed, r.safety.rejected_samples), (2, 6));
}

/// A sample of `sender` published `later_ns` after the synthetic schedule (a peer that
/// restarted that much later).
fn later(mut t: contract::wire::TelemetrySample, later_ns: u64) -> contract::wire::TelemetrySample {
    t.header.publish_time_ns += later_ns;
    t
}

#[test]
fn a_restarted_controller_is_a_new_sender_and_its_ticks_add_up() {
    let mut a = aggregator();
    for seq in 1..=5 {
        a.on_telemetry(&telemetry(seq)).unwrap();
    }
    // Restarted a second later: a new sender, the one publisher of the stream now.
    for seq in 1..=3 {
        a.on_telemetry(&later(telemetry_from(0x9999, seq), 1_000_000_000)).unwrap();
    }
    let t = a.stream(StreamKind::Telemetry);
    assert_eq!((t.senders, t.missed, t.missed_before_attach, t.out_of_order), (2, 0, 0, 0));
    assert_eq!(t.second_publisher, 0);
    assert_eq!(a.ticks(), 8);
    // A duplicate counts as out of order.
    a.on_telemetry(&later(telemetry_from(0x9999, 3), 1_000_000_000)).unwrap();
    assert_eq!(a.stream(StreamKind::Telemetry).out_of_order, 1);
}

#[test]
fn a_second_controller_while_the_first_is_alive_is_refused_without_disturbing_either_count() {
    let mut a = aggregator();
    for seq in 1..=5 {
        a.on_telemetry(&telemetry(seq)).unwrap();
    }
    // Interleaved with the first, alive: refused (a second controller), not aggregated.
    for seq in 1..=3 {
        let r = a.on_telemetry(&telemetry_from(0x9999, seq));
        assert!(matches!(r, Err(contract::wire::Reject::NotOwner { .. })), "{r:?}");
        a.on_telemetry(&telemetry(5 + seq)).unwrap();
    }
    let t = a.stream(StreamKind::Telemetry);
    assert_eq!((t.senders, t.missed, t.missed_before_attach), (2, 0, 0), "both senders' sequences accounted");
    assert_eq!((t.second_publisher, t.rejected), (3, 3));
    assert_eq!(a.ticks(), 8, "only the first controller's ticks");
    let r = monitor::verdict::judge(&a, &monitor::VerdictRules::deadline_only(0.005), 1000.0, None);
    assert!(
        r.reasons.iter().any(|s| s.contains("a second controller published 3 telemetry samples")),
        "{:?}",
        r.reasons
    );
}

#[test]
fn a_successor_of_a_gone_owner_takes_over_at_once_however_soon_it_speaks() {
    let mut a = aggregator();
    for seq in 1..=5 {
        a.on_telemetry(&telemetry(seq)).unwrap();
    }
    let first = a.owner(StreamKind::Telemetry).expect("an owner");
    // Restarted 1 ms after the last sample (well within the silence rule's take-over
    // time): the node found the first publisher gone.
    a.owner_gone(StreamKind::Telemetry);
    for seq in 1..=3 {
        a.on_telemetry(&later(telemetry_from(0x9999, seq), 1_000_000)).unwrap();
    }
    assert_ne!(a.owner(StreamKind::Telemetry), Some(first));
    let t = a.stream(StreamKind::Telemetry);
    assert_eq!((t.senders, t.owners, t.second_publisher, t.rejected), (2, 2, 0, 0));
    assert_eq!(a.ticks(), 8);
    let r = monitor::verdict::judge(&a, &monitor::VerdictRules::deadline_only(0.005), 1000.0, None);
    assert!(!r.reasons.iter().any(|s| s.contains("second")), "{:?}", r.reasons);
    // The new owner is alive: the old one (or any other) is a second publisher now.
    assert!(matches!(a.on_telemetry(&later(telemetry(6), 1_000_000)), Err(Reject::NotOwner { .. })));
}

#[test]
fn verdict_rule() {
    assert_eq!(verdict(0, 0, 0.001), Verdict::Fail, "no tick is no pass");
    assert_eq!(verdict(10, 0, 0.0), Verdict::Pass);
    assert_eq!(verdict(10, 1, 0.0), Verdict::Fail);
    assert_eq!(verdict(1000, 1, 0.001), Verdict::Pass);
    assert_eq!(verdict(1000, 2, 0.001), Verdict::Fail);
    assert_eq!(verdict(100, 100, 1.0), Verdict::Pass);
}

#[test]
fn deadline_misses_are_counted_with_tick_and_time_and_decide_the_verdict() {
    let mut a = aggregator();
    for seq in 1..=2000u64 {
        let mut t = telemetry(seq);
        if seq == 500 || seq == 1500 {
            t.flags |= TelemetryFlags::DEADLINE_MISS;
            t.publish_ns = t.release_ns + 1_200_000;
        }
        t.deadline_misses_total = u64::from(seq >= 500) + u64::from(seq >= 1500);
        a.on_telemetry(&t).unwrap();
    }
    assert_eq!(a.deadline_misses(), 2);
    let m = a.deadline_miss_ticks();
    assert_eq!(m.len(), 2);
    assert_eq!(m[0].tick, 499);
    assert_eq!(m[0].publish_after_release_ns, 1_200_000);
    assert!((m[0].time_s - 0.499).abs() < 1e-9, "{}", m[0].time_s);
    assert!((m[1].t_s - 1.499).abs() < 1e-9);
    let mut meta = RunMeta { max_miss_fraction: 0.001, scenario_rate_hz: 1000.0, ..Default::default() };
    assert_eq!(Report::build(&a, &meta).deadline_verdict, Verdict::Pass, "2 in 2000 = 0.1 %");
    meta.max_miss_fraction = 0.0;
    assert_eq!(Report::build(&a, &meta).deadline_verdict, Verdict::Fail);
}

#[test]
fn controller_totals_cover_misses_in_samples_the_monitor_missed() {
    let mut a = aggregator();
    let mut t = telemetry(1);
    a.on_telemetry(&t).unwrap();
    t = telemetry(100);
    t.deadline_misses_total = 3;
    t.overruns_total = 7;
    a.on_telemetry(&t).unwrap();
    assert_eq!(a.deadline_misses_seen(), 0);
    assert_eq!(a.deadline_misses(), 3);
    assert_eq!(a.overruns(), 7);
    assert_eq!(a.monitor_missed(), 98);
}

#[test]
fn only_the_first_deadline_misses_are_kept_but_all_counted() {
    let mut a = aggregator();
    let n = DEADLINE_MISS_KEEP as u64 + 200;
    for seq in 1..=n {
        let mut t = telemetry(seq);
        t.flags |= TelemetryFlags::DEADLINE_MISS;
        a.on_telemetry(&t).unwrap();
    }
    assert_eq!(a.deadline_misses(), n);
    assert_eq!(a.deadline_miss_ticks().len(), DEADLINE_MISS_KEEP);
    let r = Report::build(&a, &RunMeta::default());
    assert!(r.deadline_miss_ticks_truncated);
    assert_eq!(r.deadline_verdict, Verdict::Fail);
}

#[test]
fn tracking_error_over_running_ticks_only() {
    let mut a = aggregator();
    let errors = [0.001, 0.002, 0.003, 0.002];
    for (i, e) in errors.iter().enumerate() {
        let mut t = telemetry(i as u64 + 1);
        t.tracking_error_m = *e;
        a.on_telemetry(&t).unwrap();
    }
    let mut t = telemetry(5);
    t.phase = phase::APPROACH;
    t.tracking_error_m = 0.5;
    a.on_telemetry(&t).unwrap();
    let tr = a.tracking();
    assert_eq!(tr.n, 4);
    assert!((tr.max() - 0.003).abs() < 1e-15);
    let rms = ((1.0 + 4.0 + 9.0 + 4.0) / 4.0f64).sqrt() * 1e-3;
    assert!((tr.rms() - rms).abs() < 1e-15, "{} vs {rms}", tr.rms());
}

#[test]
fn contact_force_over_states_in_contact_only() {
    let mut a = aggregator();
    // Only while the controller runs the trajectory: before, contact does not count.
    let mut approach = telemetry(1);
    approach.phase = phase::APPROACH;
    a.on_telemetry(&approach).unwrap();
    a.on_state(&contact_state(1, [50.0, 0.0, 0.0])).unwrap();
    assert_eq!(a.contact_force().n, 0);
    let mut running = telemetry(2);
    running.phase = phase::RUNNING;
    a.on_telemetry(&running).unwrap();
    a.on_state(&contact_state(2, [3.0, 4.0, 0.0])).unwrap(); // 5 N
    a.on_state(&contact_state(3, [6.0, 0.0, 8.0])).unwrap(); // 10 N
    a.on_state(&contact_state(4, [0.0, 0.0, 12.5])).unwrap(); // 12.5 N
    let mut free = state(5);
    free.wrench[0] = 100.0;
    a.on_state(&free).unwrap();
    let f = a.contact_force();
    assert_eq!(f.n, 3);
    let mean = (5.0 + 10.0 + 12.5) / 3.0;
    let var = ((5.0f64 - mean).powi(2) + (10.0 - mean).powi(2) + (12.5 - mean).powi(2)) / 3.0;
    assert!((f.mean() - mean).abs() < 1e-12);
    assert!((f.std() - var.sqrt()).abs() < 1e-12);
    assert_eq!(a.flags().contact_states, 4);
}

#[test]
fn command_delivery_is_recorded_once_per_new_command() {
    let mut a = aggregator();
    let mut s = state(1);
    s.command_sequence = 1;
    s.command_publish_ns = 1_000;
    s.command_receive_ns = 9_000;
    a.on_state(&s).unwrap();
    s = state(2);
    s.command_sequence = 1; // same command again: not a new delivery
    s.command_publish_ns = 1_000;
    s.command_receive_ns = 9_000;
    a.on_state(&s).unwrap();
    s = state(3);
    s.command_sequence = 2;
    s.command_publish_ns = 2_000;
    s.command_receive_ns = 14_000;
    a.on_state(&s).unwrap();
    s = state(4);
    s.command_sequence = 3; // receipt before publish: an anomaly, not recorded
    s.command_publish_ns = 5_000;
    s.command_receive_ns = 4_000;
    a.on_state(&s).unwrap();
    let d = a.summary(LatencyKind::CommandDelivery);
    assert_eq!(d.count, 2);
    assert!(d.max_ns.abs_diff(12_000) <= 12, "{d:?}"); // 3 significant digits
    assert_eq!(a.flags().delivery_clock_anomalies, 1);
}

#[test]
fn latencies_from_telemetry() {
    let mut a = aggregator();
    for seq in 1..=100u64 {
        let mut t = telemetry(seq);
        t.wake_latency_ns = seq * 1_000;
        if seq == 1 {
            t.phase = phase::WAITING;
            t.round_trip_ns = 0; // no state answered yet
        }
        if (50..60).contains(&seq) {
            // The hardware lost while running: no state, no age (the sample's 0).
            t.flags = TelemetryFlags::HARDWARE_LOST | TelemetryFlags::TRACKING_UNKNOWN;
            (t.state_age_ns, t.round_trip_ns) = (0, 0);
        }
        a.on_telemetry(&t).unwrap();
    }
    let w = a.summary(LatencyKind::Wake);
    assert_eq!(w.count, 100);
    assert!(w.p50_ns >= 49_900 && w.p50_ns <= 50_100, "{w:?}");
    assert!(w.max_ns >= 99_900 && w.max_ns <= 100_100);
    assert_eq!(a.summary(LatencyKind::Compute).count, 100);
    assert_eq!(a.summary(LatencyKind::RoundTrip).count, 89);
    let age = a.summary(LatencyKind::StateAge);
    assert_eq!(age.count, 89, "only the ticks that had a state");
    assert!(age.p50_ns >= 29_900, "{age:?}");
}

#[test]
fn rejected_samples_are_counted_by_reason_and_not_used() {
    let mut a = aggregator();
    let mut t = telemetry(1);
    t.header.magic = 0xdead_beef;
    assert!(matches!(a.on_telemetry(&t), Err(Reject::BadMagic { .. })));
    let mut t = telemetry(2);
    t.header.model_hash ^= 1;
    assert!(matches!(a.on_telemetry(&t), Err(Reject::ModelHash { .. })));
    let mut t = telemetry(3);
    t.tracking_error_m = f64::NAN;
    assert!(matches!(a.on_telemetry(&t), Err(Reject::NonFinite { .. })));
    let mut s = state(1);
    s.q[1] = f64::INFINITY;
    assert!(matches!(a.on_state(&s), Err(Reject::NonFinite { .. })));
    let mut s = state(2);
    s.header.n_joints = 6;
    assert!(matches!(a.on_state(&s), Err(Reject::JointCount { .. })));
    let mut s = state(3);
    s.header.contract_version = 99;
    assert!(matches!(a.on_state(&s), Err(Reject::ContractVersion { .. })));
    let mut c = command(1);
    c.mode = 77;
    assert!(matches!(a.on_command(&c), Err(Reject::UnknownCode(77))));
    let mut c = command(2);
    c.tau_ff[0] = 1e6;
    assert!(matches!(a.on_command(&c), Err(Reject::OutOfRange { .. })));
    let mut c = command(3);
    c.header.kind = contract::wire::kind::STATE;
    assert!(matches!(a.on_command(&c), Err(Reject::WrongKind { .. })));
    a.on_command(&command(4)).unwrap();

    let by = a.rejected_by_code();
    assert_eq!(by[code("bad_magic")], 1);
    assert_eq!(by[code("model_hash")], 1);
    assert_eq!(by[code("non_finite")], 2);
    assert_eq!(by[code("joint_count")], 1);
    assert_eq!(by[code("contract_version")], 1);
    assert_eq!(by[code("unknown_code")], 1);
    assert_eq!(by[code("out_of_range")], 1);
    assert_eq!(by[code("wrong_kind")], 1);
    assert_eq!(a.rejected_samples(), 9);
    assert_eq!(a.stream(StreamKind::Telemetry).rejected, 3);
    assert_eq!(a.stream(StreamKind::Telemetry).accepted, 0);
    assert_eq!(a.stream(StreamKind::Command).accepted, 1);
    // Nothing of the rejected samples was aggregated.
    assert_eq!(a.summary(LatencyKind::Wake).count, 0);
    assert_eq!(a.tracking().n, 0);
    assert!(a.last_telemetry().is_none());
    assert_eq!(a.reject_notes().len(), 9);
    let r = Report::build(&a, &RunMeta::default());
    assert_eq!(r.safety.rejected_samples, 9);
    assert_eq!(r.safety.rejected_by_reason["non_finite"], 2);
}

#[test]
fn a_state_published_in_the_future_is_refused_and_counted_by_its_reason() {
    let mut a = aggregator();
    // The monitor's clock is the real one: the check reads it again before refusing.
    let now = rtsys::clock::now_ns();
    a.set_clock(now);
    let mut s = state(1);
    s.header.publish_time_ns = now;
    a.on_state(&s).unwrap();
    // 2 s ahead, with a command receipt it would record as a delivery latency.
    let mut f = state(2);
    f.header.publish_time_ns = now + 2_000_000_000;
    (f.command_sequence, f.command_publish_ns, f.command_receive_ns) = (7, 1_000, 9_000);
    let r = a.on_state(&f);
    assert!(matches!(r, Err(Reject::FromTheFuture { margin_ns: FUTURE_MARGIN_NS, .. })), "{r:?}");
    // Within the margin: accepted.
    let mut s = state(3);
    s.header.publish_time_ns = now + FUTURE_MARGIN_NS / 2;
    a.on_state(&s).unwrap();
    let st = a.stream(StreamKind::State);
    assert_eq!((st.received, st.accepted, st.rejected, st.missed), (3, 2, 1, 0));
    assert_eq!(a.rejected_by_code()[code("future_publish_time")], 1);
    assert_eq!(a.summary(LatencyKind::CommandDelivery).count, 0, "nothing of it was aggregated");
    let rep = Report::build(&a, &RunMeta::default());
    assert_eq!(rep.safety.rejected_by_reason["future_publish_time"], 1);
}

#[test]
fn hardware_counters_add_up_over_restarts() {
    let mut a = aggregator();
    let mut s = state(1);
    s.safe_stop_events = 2;
    s.rejected_commands = 5;
    a.on_state(&s).unwrap();
    let mut s = state_from(0x7777, 1);
    // Restarted a second later.
    s.header.publish_time_ns += 1_000_000_000;
    s.safe_stop_events = 1;
    s.rejected_commands = 1;
    a.on_state(&s).unwrap();
    assert_eq!(a.safe_stop_events(), 3);
    assert_eq!(a.hardware_rejected_commands(), 6);
}

#[test]
fn final_telemetry_completes_the_run() {
    let mut a = aggregator();
    a.on_telemetry(&telemetry(1)).unwrap();
    let r = Report::build(&a, &RunMeta { stop_reason: Some("SIGINT".into()), ..Default::default() });
    assert!(r.incomplete);
    assert!(r.incomplete_reason.unwrap().contains("SIGINT"));
    let mut t = telemetry(2);
    t.flags |= TelemetryFlags::FINAL;
    a.on_telemetry(&t).unwrap();
    let r = Report::build(&a, &RunMeta::default());
    assert!(!r.incomplete);
    assert!(r.incomplete_reason.is_none());
    assert_eq!(r.machine.controller.as_ref().unwrap().policy, "SCHED_FIFO");
    assert_eq!(r.machine.controller.as_ref().unwrap().core, Some(1));
}

#[test]
fn a_final_telemetry_that_says_a_signal_stopped_the_controller_is_an_incomplete_run() {
    let mut a = aggregator();
    a.on_telemetry(&telemetry(1)).unwrap();
    let mut t = telemetry(2);
    t.flags |= TelemetryFlags::FINAL;
    t.stop_cause = contract::wire::stop_cause::SIGNAL;
    t.planned_duration_s = 20.0;
    a.on_telemetry(&t).unwrap();
    let r = Report::build(&a, &RunMeta::default());
    assert!(r.incomplete, "stopped by a signal, complete");
    let why = r.incomplete_reason.unwrap_or_default();
    assert!(why.starts_with("interrupted: ") && why.contains("of 20 s"), "{why}");
    assert_eq!(r.stop_cause.as_deref(), Some("signal"));
    // An operator's stop is the end it asked for: complete.
    let mut b = aggregator();
    t.stop_cause = contract::wire::stop_cause::OPERATOR;
    b.on_telemetry(&t).unwrap();
    assert!(!Report::build(&b, &RunMeta::default()).incomplete);
}

#[test]
fn malformed_bytes_never_panic() {
    // Arbitrary bit patterns in every numeric field: counted, never a panic.
    let mut a = aggregator();
    let mut rng = XorShift::from_state(0x1234_5678_9abc_def1);
    let mut next = || rng.next_u64();
    for _ in 0..2000 {
        let mut t = telemetry(1);
        t.header.sequence = next();
        t.header.n_joints = (next() % 20) as u32;
        t.phase = (next() % 8) as u32;
        t.flags = TelemetryFlags::from_bits_retain(next() as u32);
        t.wake_latency_ns = next();
        t.round_trip_ns = next();
        t.q[0] = f64::from_bits(next());
        t.tracking_error_m = f64::from_bits(next());
        t.publish_ns = next();
        t.release_ns = next();
        let _ = a.on_telemetry(&t);
        let mut s = state(1);
        s.header.sequence = next();
        s.command_sequence = next();
        s.command_publish_ns = next();
        s.command_receive_ns = next();
        s.wrench[0] = f64::from_bits(next());
        s.status = Status::from_bits_retain(next() as u32);
        s.safe_stop_events = next();
        let _ = a.on_state(&s);
    }
    let _ = Report::build(&a, &RunMeta::default()).markdown();
}

#[test]
fn contact_force_counts_from_the_end_of_the_wrench_ramp() {
    let mut a = aggregator();
    a.count_force_after(0.5);
    // Running, 0.2 s into the trajectory: the force is still ramping in.
    let mut ramping = telemetry(1);
    (ramping.phase, ramping.t_traj_s) = (phase::RUNNING, 0.2);
    a.on_telemetry(&ramping).unwrap();
    a.on_state(&contact_state(1, [4.0, 0.0, 0.0])).unwrap();
    assert_eq!(a.contact_force().n, 0, "a state during the ramp is not counted");
    let mut after = telemetry(2);
    (after.phase, after.t_traj_s) = (phase::RUNNING, 0.5);
    a.on_telemetry(&after).unwrap();
    a.on_state(&contact_state(2, [10.0, 0.0, 0.0])).unwrap();
    let f = a.contact_force();
    assert_eq!((f.n, f.mean()), (1, 10.0));
}

#[test]
fn operator_requests_beyond_those_listed_are_counted() {
    use monitor::report::{OPERATOR_NOTES_KEEP, OperatorLog, OperatorNote};
    let mut log = OperatorLog::default();
    let n = OPERATOR_NOTES_KEEP + 50;
    for i in 0..n {
        log.push(OperatorNote { time_s: i as f64, request: "hold".into(), node: None, pid: Some(7), valid: true });
    }
    let mut r = Report::build(&aggregator(), &RunMeta::default());
    log.fill(&mut r);
    assert_eq!(r.operator_requests.len(), OPERATOR_NOTES_KEEP, "the first ones listed");
    assert_eq!(r.operator_requests.last().map(|o| o.time_s), Some((OPERATOR_NOTES_KEEP - 1) as f64));
    assert_eq!((r.operator_requests_total, r.operator_requests_dropped), (n as u64, 50));
    // In the file too.
    let v = serde_json::to_value(&r).unwrap();
    assert_eq!(
        (v["operator_requests_total"].as_u64(), v["operator_requests_dropped"].as_u64()),
        (Some(n as u64), Some(50))
    );
}
