//! End-to-end: the real processes, short runs, behaviour asserted (never the machine's
//! latency; the watchdog's delay is bounded loosely, in the hardware's own clock).

mod common;
use common::*;
use contract::names::Prefix;
use contract::ports::{Ipc, publish_in_place};
use contract::scenario::Scenario;
use contract::wire::{CommandSample, Expect, Header, Status, TelemetryFlags, kind, mode, phase};
use std::time::Duration;

fn expect() -> Expect {
    let sc = Scenario::load(std::path::Path::new(&scenario())).unwrap();
    Expect::for_model(&sc.robot.chain.into_model::<3>().unwrap())
}

#[test]
fn samples_flow_both_ways_with_continuous_sequences_and_the_arm_tracks_and_presses() {
    // The subject is the flow, not the watchdog: a 200 ms watchdog keeps a VM stall
    // from turning into a safe stop (and a new approach) in the middle of the run.
    let (p, sc) = (prefix("flow"), tolerant_scenario());
    let mut w = Watch::new(&p);
    let _hw = hardware_in(&sc, Kind::Sim, &p, &[]);
    let mut ctl = controller_in(&sc, &p, "3", &[]);
    w.pump(Duration::from_millis(200));
    let st = ctl.wait_timeout(Duration::from_secs(30));
    // Longer than the watchdog, so a trip after the end would be seen.
    w.pump(Duration::from_millis(600));
    assert!(st.is_some_and(|s| s.success()), "controller exit {st:?}");
    // A normal end is a hold, not a fault: the FINAL command is accepted and the
    // watchdog does not trip afterwards.
    let last = w.state_log.last().unwrap().1;
    assert_eq!(last.rejected_commands, 0, "commands were rejected");
    assert_eq!(last.safe_stop_events, 0, "the end of the run tripped the watchdog");
    // Sequences: +1 per sample, no gaps, one sender each.
    for (name, seqs) in [
        ("state", w.state_log.iter().map(|(_, s)| (s.header.sender_id, s.header.sequence)).collect::<Vec<_>>()),
        ("telemetry", w.telemetry_log.iter().map(|(_, s)| (s.header.sender_id, s.header.sequence)).collect()),
    ] {
        assert!(seqs.len() > 300, "{name}: only {} samples", seqs.len());
        for pair in seqs.windows(2) {
            assert_eq!(pair[1].0, pair[0].0, "{name}: one sender");
            assert_eq!(pair[1].1, pair[0].1 + 1, "{name}: sequence gap");
        }
    }
    // Commands reached the hardware (states echo them) and states reached the controller
    // (telemetry carries the measured q).
    // Nearly every command the controller sent was applied (the last few may follow
    // the last state the test saw).
    let applied = w.state_log.last().unwrap().1.command_sequence;
    let sent = w.telemetry_log.last().unwrap().1.header.sequence;
    assert!(applied as f64 >= 0.9 * sent as f64 && applied > 0, "hardware applied {applied} of {sent} commands");
    let running: Vec<_> = w.telemetry_log.iter().filter(|(_, t)| t.phase == phase::RUNNING).collect();
    assert!(running.len() as f64 > 0.5 * sent as f64, "{} running ticks of {sent}", running.len());
    assert!(running.iter().all(|(_, t)| t.q[1] != 0.0));
    // Tracking: the end effector follows the line. A shared machine stalls for
    // milliseconds now and then (the arm keeps moving meanwhile), so the bound is on
    // the 99th percentile and the RMS, with room for a loaded debug build (the
    // release figures, 0.1 mm rms, are in the run reports); a controller that does
    // not track is off by centimetres.
    let mut errs: Vec<f64> = running.iter().map(|(_, t)| t.tracking_error_m).collect();
    errs.sort_by(f64::total_cmp);
    let p99 = errs[errs.len() * 99 / 100];
    let rms = (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt();
    assert!(p99 < 2e-3 && rms < 1e-3, "tracking error p99 {p99} m, rms {rms} m");
    // The contact force settles near 10 N (last second of the run).
    let tail: Vec<f64> = running.iter().rev().take(running.len() / 3).map(|(_, t)| t.force[0]).collect();
    let mean = tail.iter().sum::<f64>() / tail.len() as f64;
    assert!((mean - 10.0).abs() < 0.5, "contact force {mean} N");
    assert!(w.state_log.iter().rev().take(w.state_log.len() / 4).all(|(_, s)| s.status.contains(Status::CONTACT)));
}

#[test]
fn killing_the_controller_puts_the_hardware_in_safe_stop_and_a_restart_resumes() {
    let p = prefix("killctl");
    let mut w = Watch::new(&p);
    let _hw = hardware(&p, &[]);
    let mut ctl = controller(&p, "60", &[]);
    assert!(w.until_telemetry(Duration::from_secs(20), |t| t.phase == phase::RUNNING), "controller never ran");
    w.pump(Duration::from_millis(300));
    let before = w.state_log.len();
    ctl.signal(libc::SIGKILL);
    let _ = ctl.wait_timeout(Duration::from_secs(5));
    assert!(w.until_state(Duration::from_secs(5), |s| s.status.contains(Status::SAFE_STOP)), "no safe stop");
    // Within the watchdog (20 periods of 1 ms), in the hardware's own time: from the
    // last state that applied the last command to the first state in safe stop.
    // The last command may have been applied before `before` (the kill follows the
    // test's last look at once), so it is looked up in the whole log.
    let log = &w.state_log;
    // The kill's safe stop: the first state after `before` that enters one (a VM stall
    // may have caused an earlier one, already left).
    let stopped_at = |i: usize| log[i].1.status.contains(Status::SAFE_STOP);
    let first_stop = (before.max(1)..log.len())
        .find(|&i| stopped_at(i) && !stopped_at(i - 1))
        .expect("no state entered a safe stop");
    let last_cmd = log[..first_stop].iter().map(|(_, s)| s.command_sequence).max().unwrap();
    let last_applied = log.iter().position(|(_, s)| s.command_sequence == last_cmd).unwrap();
    let (t_stop, t_last) = (log[first_stop].1.hardware_time_ns, log[last_applied].1.hardware_time_ns);
    let dt_ms = t_stop.checked_sub(t_last).map(|d| d as f64 * 1e-6);
    // Not early (the watchdog less two periods) and not much later: hardware time follows
    // the clock, so a stall of this debug process at SCHED_OTHER shows here. The 2 ms
    // precision is checked by `rtbot chaos` and the soaks in release at SCHED_FIFO.
    assert!(
        dt_ms.is_some_and(|dt| (18.0..=20.0 + 15.0).contains(&dt)),
        "safe stop {dt_ms:?} ms of hardware time after the last command (watchdog 20 ms)"
    );
    assert!(log[first_stop].1.status.contains(Status::WATCHDOG));
    // The arm holds its position while stopped.
    w.pump(Duration::from_millis(500));
    let stopped: Vec<_> =
        w.state_log[first_stop..].iter().take_while(|(_, s)| s.status.contains(Status::SAFE_STOP)).collect();
    let (q0, q1) = (stopped.first().unwrap().1.q, stopped.last().unwrap().1.q);
    for i in 0..3 {
        assert!((q1[i] - q0[i]).abs() < 2e-3, "joint {i} moved {} rad in safe stop", q1[i] - q0[i]);
    }
    // A new controller resumes the loop (auto-resume in the scenario).
    let mut ctl2 = controller(&p, "60", &[]);
    assert!(w.until_state(Duration::from_secs(30), |s| !s.status.contains(Status::SAFE_STOP)), "no resume");
    assert!(w.until_telemetry(Duration::from_secs(20), |t| t.phase == phase::RUNNING), "not running again");
    ctl2.signal(libc::SIGTERM);
    assert!(ctl2.wait_timeout(Duration::from_secs(30)).is_some());
}

#[test]
fn killing_the_hardware_makes_the_controller_hold_and_report_and_a_restart_resumes() {
    let p = prefix("killhw");
    let mut w = Watch::new(&p);
    let mut hw = hardware(&p, &[]);
    let _ctl = controller(&p, "60", &[]);
    assert!(w.until_telemetry(Duration::from_secs(20), |t| t.phase == phase::RUNNING));
    hw.signal(libc::SIGKILL);
    let _ = hw.wait_timeout(Duration::from_secs(5));
    assert!(
        w.until_telemetry(Duration::from_secs(5), |t| t.flags.contains(TelemetryFlags::HARDWARE_LOST)
            && t.phase == phase::HOLDING),
        "the controller did not report the lost hardware"
    );
    let _hw2 = hardware(&p, &[]);
    assert!(w.until_telemetry(Duration::from_secs(20), |t| t.phase == phase::RUNNING), "no resume after the restart");
}

#[test]
fn a_peer_with_another_model_is_refused() {
    // Hardware that computes with another robot: the controller never moves.
    let p = prefix("hash");
    let mut w = Watch::new(&p);
    let _hw = hardware(&p, &["--test-wrong-model-hash"]);
    let _ctl = controller(&p, "60", &[]);
    assert!(w.until_telemetry(Duration::from_secs(30), |t| t.rejected_states_total > 50));
    assert!(w.telemetry_log.iter().all(|(_, t)| t.phase == phase::WAITING));
    // And a controller with another model: the hardware rejects every command.
    let p = prefix("hash2");
    let mut w = Watch::new(&p);
    let _hw = hardware(&p, &[]);
    let _ctl = controller(&p, "60", &["--test-wrong-model-hash"]);
    assert!(w.until_state(Duration::from_secs(30), |s| s.rejected_commands > 50));
    assert!(w.state_log.iter().all(|(_, s)| s.status.contains(Status::WAITING) && s.command_sequence == 0));
}

#[test]
fn a_state_from_another_contract_version_is_refused() {
    let p = prefix("ver");
    let mut w = Watch::new(&p);
    let _ctl = controller(&p, "60", &[]);
    // Its first telemetry shows the controller's state subscriber exists.
    assert!(w.until_telemetry(Duration::from_secs(30), |_| true), "the controller never published");
    let ex = expect();
    let ipc = Ipc::new(&Prefix::new(&p).unwrap(), "rogue-hw").unwrap();
    let publisher = ipc.state_publisher().unwrap();
    for k in 1..=200u64 {
        publish_in_place(&publisher, |s: &mut contract::wire::StateSample| {
            s.header = Header::new(kind::STATE, &ex, 5);
            s.header.sequence = k;
            s.header.contract_version = contract::wire::CONTRACT_VERSION + 1;
            s.control_mode = mode::TORQUE;
            s.header.publish_time_ns = rtsys::clock::now_ns();
        })
        .unwrap();
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(
        w.until_telemetry(Duration::from_secs(30), |t| t.rejected_states_total > 50),
        "states of another contract version not refused"
    );
    assert!(
        w.telemetry_log.iter().all(|(_, t)| t.phase == phase::WAITING),
        "the controller moved on a state of another contract version"
    );
}

#[test]
fn a_nan_command_is_rejected_and_counted() {
    let p = prefix("nan");
    let mut w = Watch::new(&p);
    let _hw = hardware(&p, &[]);
    assert!(w.until_state(Duration::from_secs(30), |_| true));
    let ex = expect();
    let ipc = Ipc::new(&Prefix::new(&p).unwrap(), "rogue").unwrap();
    let publisher = ipc.command_publisher().unwrap();
    let notifier = ipc.notifier(&Prefix::new(&p).unwrap().command_event()).unwrap();
    for k in 1..=5u64 {
        publish_in_place(&publisher, |c: &mut CommandSample| {
            c.header = Header::new(kind::COMMAND, &ex, 99);
            c.header.sequence = k;
            c.mode = mode::TORQUE;
            c.tau_ff[1] = f64::NAN;
        })
        .unwrap();
        notifier.notify().unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(w.until_state(Duration::from_secs(5), |s| s.rejected_commands >= 5), "NaN commands not counted");
    let last = w.state_log.last().unwrap().1;
    assert_eq!(last.command_sequence, 0, "a NaN command was applied");
    assert!(last.status.contains(Status::WAITING));
    assert!(last.tau_applied.iter().all(|t| *t == 0.0));
}

#[test]
fn runs_with_different_prefixes_do_not_interfere() {
    let (a, b) = (prefix("iso-a"), prefix("iso-b"));
    let mut wa = Watch::new(&a);
    let mut wb = Watch::new(&b);
    let _hw_a = hardware(&a, &[]);
    let _hw_b = hardware(&b, &[]);
    let _ctl_a = controller(&a, "60", &[]);
    assert!(wa.until_telemetry(Duration::from_secs(20), |t| t.phase == phase::RUNNING));
    wb.pump(Duration::from_millis(300));
    // B has a hardware side but no controller: it must not see A's commands or telemetry.
    assert!(wb.telemetry_log.is_empty(), "B saw A's telemetry");
    assert!(wb.state_log.iter().all(|(_, s)| s.command_sequence == 0 && s.status.contains(Status::WAITING)));
    let senders_a: std::collections::HashSet<u64> = wa.state_log.iter().map(|(_, s)| s.header.sender_id).collect();
    assert_eq!(senders_a.len(), 1);
    assert!(wb.state_log.iter().all(|(_, s)| !senders_a.contains(&s.header.sender_id)));
}

#[test]
fn an_operator_holds_resumes_and_stops_the_run() {
    // A VM stall must not turn the hold into a safe stop: 200 ms watchdog.
    let (p, sc) = (prefix("op"), tolerant_scenario());
    let mut w = Watch::new(&p);
    let _hw = hardware_in(&sc, Kind::Sim, &p, &[]);
    let mut ctl = controller_in(&sc, &p, "60", &[]);
    assert!(w.until_telemetry(Duration::from_secs(20), |t| t.phase == phase::RUNNING));
    let op = |req: &str| {
        let st = std::process::Command::new(exe())
            .args(["operator", req, "--prefix", &p, "--scenario", &sc])
            .current_dir(root())
            .status()
            .unwrap();
        assert!(st.success(), "operator {req}: {st}");
    };
    op("hold");
    assert!(w.until_telemetry(Duration::from_secs(5), |t| t.phase == phase::HOLDING), "no hold");
    w.pump(Duration::from_millis(300));
    assert!(w.telemetry_log.iter().rev().take(100).all(|(_, t)| t.phase == phase::HOLDING));
    op("resume");
    assert!(w.until_telemetry(Duration::from_secs(5), |t| t.phase == phase::RUNNING), "no resume");
    op("stop");
    let st = ctl.wait_timeout(Duration::from_secs(30));
    assert!(st.is_some_and(|s| s.success()), "the controller did not stop: {st:?}");
}
