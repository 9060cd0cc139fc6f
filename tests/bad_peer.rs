//! A peer that joins a running stack can neither command nor pose as the hardware, and
//! one that keeps sending bad samples is named and ignored; the run goes on.
//!
//! A "rogue" node (this test process) joins a running stack: its command, state and
//! telemetry publishers are refused (each service has its one publisher, named in the
//! error); it then sends bad operator requests (which any local node may send). The
//! controller rejects them, ignores the rogue after `IGNORE_AFTER` bad ones in a row and
//! names it (node and pid) in `controller.json`; the monitor logs every request with its
//! sender; the controller's own commands keep being applied and no safe stop happens.

mod common;
use common::*;
use contract::names::Prefix;
use contract::ports::{Ipc, PortError, publish_in_place};
use contract::scenario::Scenario;
use contract::senders::IGNORE_AFTER;
use contract::wire::{Expect, Header, OperatorSample, Status, kind, phase};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

fn expect() -> Expect {
    let sc = Scenario::load(Path::new(&tolerant_scenario())).unwrap();
    Expect::for_model(&sc.robot.chain.into_model::<3>().unwrap())
}

fn json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// The entry of `bad_senders` naming the rogue node.
fn rogue_entry<'a>(doc: &'a Value, where_: &str, service_end: &str, node: &str) -> &'a Value {
    let list = doc.pointer(where_).and_then(Value::as_array).unwrap_or_else(|| panic!("no {where_} in {doc}"));
    list.iter()
        .find(|b| b["node"] == node && b["service"].as_str().is_some_and(|s| s.ends_with(service_end)))
        .unwrap_or_else(|| panic!("{node} on {service_end} not named in {where_}: {list:?}"))
}

#[test]
fn a_peer_sending_bad_samples_is_named_and_ignored_and_the_run_goes_on() {
    // The rogue is the subject, not the watchdog: with 200 ms timeouts a VM stall does
    // not cause a safe stop that would be blamed on it.
    let (p, sc) = (prefix("rogue"), tolerant_scenario());
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("bad-peer-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut w = Watch::new(&p);
    let hw_dir = dir.join("hw");
    let mut hw = hardware_in(&sc, Kind::Sim, &p, &["--run-dir", hw_dir.to_str().unwrap()]);
    let mon_dir = dir.join("mon");
    let mut mon_cmd = Command::new(exe());
    mon_cmd.args(["monitor", "--scenario", &sc, "--prefix", &p, "--view", "line"]);
    mon_cmd.args(["--run-dir", mon_dir.to_str().unwrap()]).current_dir(root());
    let mut mon = Proc::spawn("monitor", mon_cmd, &Output::File(dir.join("monitor.out"))).unwrap();
    let ctl_dir = dir.join("ctl");
    let mut ctl = controller_in(&sc, &p, "12", &["--run-dir", ctl_dir.to_str().unwrap()]);
    assert!(w.until_telemetry(Duration::from_secs(30), |t| t.phase == phase::RUNNING), "not running");
    // The monitor writes its partial report once its subscribers exist.
    let partial = mon_dir.join("report.partial.json");
    let t0 = std::time::Instant::now();
    while !partial.exists() && t0.elapsed() < Duration::from_secs(30) {
        w.pump(Duration::from_millis(10));
    }
    assert!(partial.exists(), "the monitor never started");

    // The rogue cannot command or pose as the hardware: the services have their one
    // publisher each, and refuse a second, naming the owner.
    let ex = expect();
    let pre = Prefix::new(&p).unwrap();
    let rogue = Ipc::new(&pre, "rogue").unwrap();
    match rogue.command_publisher() {
        Err(e @ PortError::Owned { .. }) => assert!(e.to_string().contains(&format!("rtbot-{p}-controller")), "{e}"),
        other => panic!("a second command publisher: {:?}", other.map(|_| ())),
    }
    match rogue.state_publisher() {
        Err(e @ PortError::Owned { .. }) => assert!(e.to_string().contains(&format!("rtbot-{p}-hardware")), "{e}"),
        other => panic!("a second state publisher: {:?}", other.map(|_| ())),
    }
    assert!(matches!(rogue.telemetry_publisher(), Err(PortError::Owned { .. })));
    // What any local node may send, operator requests: bad ones, well past the threshold.
    let requests = rogue.operator_publisher().unwrap();
    let sent = 2 * IGNORE_AFTER as u64 + 8;
    let burst_from = w.state_log.len();
    for k in 1..=sent {
        publish_in_place(&requests, |o: &mut OperatorSample| {
            o.header = Header::new(kind::OPERATOR, &ex, 0x0bad);
            o.header.sequence = k;
            o.header.publish_time_ns = rtsys::clock::now_ns();
            o.request = 99;
        })
        .unwrap();
        w.pump(Duration::from_millis(15));
    }
    let applied_before = w.state_log.last().unwrap().1.command_sequence;
    w.pump(Duration::from_millis(500));
    let applied_after = w.state_log.last().unwrap().1.command_sequence;
    assert!(applied_after > applied_before, "the controller's commands stopped being applied");
    // And they kept being applied all through the burst: no gap of 100 ms (half this
    // scenario's watchdog; a VM stall is rarely that long) of hardware time between two
    // new commands.
    let mut last_change: Option<(u64, u64)> = None;
    let mut worst_gap_ns = 0;
    for (_, s) in &w.state_log[burst_from..] {
        match last_change {
            Some((seq, t)) if seq == s.command_sequence => worst_gap_ns = worst_gap_ns.max(s.hardware_time_ns - t),
            _ => last_change = Some((s.command_sequence, s.hardware_time_ns)),
        }
    }
    assert!(
        last_change.is_some() && worst_gap_ns < 100_000_000,
        "no new command for {worst_gap_ns} ns during the burst"
    );

    // The rogue stays connected while the others write their reports.
    assert!(ctl.wait_timeout(Duration::from_secs(60)).is_some_and(|s| s.success()), "controller did not end cleanly");
    assert!(mon.wait_timeout(Duration::from_secs(30)).is_some_and(|s| s.success()), "monitor did not end cleanly");
    hw.signal(libc::SIGINT);
    assert!(hw.wait_timeout(Duration::from_secs(10)).is_some_and(|s| s.success()), "hardware did not end cleanly");

    let node = format!("rtbot-{p}-rogue");
    let pid = std::process::id() as i64;
    // The controller ignored the rogue after IGNORE_AFTER bad requests and names it.
    let ctl_doc = json(&ctl_dir.join("controller.json"));
    let e = rogue_entry(&ctl_doc, "/bad_senders", "/operator", &node);
    assert_eq!((e["is_ignored"].as_bool(), e["pid"].as_i64()), (Some(true), Some(pid)), "{e}");
    let (rejected, ignored) = (e["rejected"].as_u64().unwrap(), e["ignored"].as_u64().unwrap());
    assert!(rejected >= IGNORE_AFTER as u64 && ignored > 0, "{e}");
    assert!((sent - 2..=sent).contains(&(rejected + ignored)), "{e}");
    assert!(e["first_reject"].as_str().unwrap().contains("unknown mode or request 99"), "{e}");
    // The monitor logged every request with its sender.
    let rep = monitor::report::read(&mon_dir).unwrap();
    let logged = &rep.operator_requests;
    assert!(logged.len() as u64 >= sent - 2, "{} of {sent} requests logged", logged.len());
    assert!(
        logged
            .iter()
            .all(|o| o.node.as_deref() == Some(node.as_str()) && o.pid == Some(pid as i32) && o.request == "unknown")
    );
    // The real peers sent nothing bad, so they are not listed; no second publisher got in.
    assert!(rep.safety.bad_senders.is_empty(), "{:?}", rep.safety.bad_senders);
    let st = &rep.streams;
    for (s, c) in [("command", &st.command), ("state", &st.state), ("telemetry", &st.telemetry)] {
        assert_eq!(c.second_publisher, 0, "{s}");
    }
    let hw_doc = json(&hw_dir.join("hardware.json"));
    assert_eq!(hw_doc["rejected_commands"].as_u64(), Some(0), "{hw_doc}");
    assert_eq!(hw_doc["safe_stop_events"].as_u64(), Some(0), "the rogue caused a safe stop");
    assert_eq!(rep.safety.safe_stop_events, 0);
    // A monitor of its own process locks its memory where that is safe.
    let can_lock = rtsys::setup::can_lock_all_future_memory();
    let locked = rep.machine.monitor.as_ref().map(|m| m.memory_locked);
    assert_eq!(locked, Some(can_lock), "{:?}", rep.machine);
    // The arm kept tracking (rms: one VM stall may still cost a few mm at its worst).
    assert!(rep.tracking.ee_error_rms_m < 1e-3, "{:?}", rep.tracking);
    let out = std::fs::read_to_string(dir.join("monitor.out")).unwrap();
    assert!(out.contains(&format!("operator request `unknown` from node `{node}` (pid {pid}")), "{out}");
    // No safe stop at any time: the rogue never got between the controller and the arm.
    assert!(w.state_log.iter().all(|(_, s)| !s.status.contains(Status::SAFE_STOP)));
    drop(rogue);
}
