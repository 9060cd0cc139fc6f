//! A peer that keeps sending bad samples is named and ignored, and the run goes on.
//!
//! A "rogue" node (this test process) joins a running stack and publishes NaN commands
//! and NaN states. The hardware side, the controller and the monitor reject them,
//! ignore the rogue after `IGNORE_AFTER` bad samples in a row, and name it (node and
//! pid) in `hardware.json`, `controller.json` and the monitor's `report.json`; the
//! controller's own commands keep being applied and no safe stop happens.

mod common;
use common::*;
use contract::names::Prefix;
use contract::ports::{Ipc, publish_in_place};
use contract::scenario::Scenario;
use contract::senders::IGNORE_AFTER;
use contract::wire::{CommandSample, Expect, Header, StateSample, Status, kind, mode, phase};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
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
    let mon_out = std::fs::File::create(dir.join("monitor.out")).unwrap();
    let mut mon = Proc(
        Command::new(exe())
            .args(["monitor", "--scenario", &sc, "--prefix", &p, "--view", "line"])
            .args(["--run-dir", mon_dir.to_str().unwrap()])
            .current_dir(root())
            .stdin(Stdio::null())
            .stdout(mon_out)
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap(),
    );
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

    // The rogue: bad commands and bad states, well past the threshold.
    let ex = expect();
    let pre = Prefix::new(&p).unwrap();
    let rogue = Ipc::new(&pre, "rogue").unwrap();
    let commands = rogue.command_publisher().unwrap();
    let states = rogue.state_publisher().unwrap();
    let sent = 2 * IGNORE_AFTER as u64 + 8;
    let burst_from = w.state_log.len();
    for k in 1..=sent {
        publish_in_place(&commands, |c: &mut CommandSample| {
            c.header = Header::new(kind::COMMAND, &ex, 0x0bad);
            c.header.sequence = k;
            c.mode = mode::TORQUE;
            c.tau_ff[1] = f64::NAN;
        })
        .unwrap();
        publish_in_place(&states, |s: &mut StateSample| {
            s.header = Header::new(kind::STATE, &ex, 0x0bad);
            s.header.sequence = k;
            s.q[0] = f64::NAN;
        })
        .unwrap();
        w.pump(Duration::from_millis(15));
    }
    let applied_before =
        w.state_log.iter().rev().find(|(_, s)| s.header.sender_id != 0x0bad).unwrap().1.command_sequence;
    w.pump(Duration::from_millis(500));
    let applied_after =
        w.state_log.iter().rev().find(|(_, s)| s.header.sender_id != 0x0bad).unwrap().1.command_sequence;
    assert!(applied_after > applied_before, "the controller's commands stopped being applied");
    // And they kept being applied all through the burst: no gap of 100 ms (half this
    // scenario's watchdog; a VM stall is rarely that long) of hardware time between two
    // new commands.
    let mut last_change: Option<(u64, u64)> = None;
    let mut worst_gap_ns = 0;
    for (_, s) in w.state_log[burst_from..].iter().filter(|(_, s)| s.header.sender_id != 0x0bad) {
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
    assert!(ctl.wait_exit(Duration::from_secs(60)).is_some_and(|s| s.success()), "controller did not end cleanly");
    assert!(mon.wait_exit(Duration::from_secs(30)).is_some_and(|s| s.success()), "monitor did not end cleanly");
    hw.signal(libc::SIGINT);
    assert!(hw.wait_exit(Duration::from_secs(10)).is_some_and(|s| s.success()), "hardware did not end cleanly");

    let node = format!("rtbot-{p}-rogue");
    let pid = std::process::id() as i64;
    let hw_doc = json(&hw_dir.join("hardware.json"));
    let e = rogue_entry(&hw_doc, "/bad_senders", "/command", &node);
    assert_eq!(e["pid"].as_i64(), Some(pid));
    assert_eq!(e["is_ignored"], true, "{e}");
    // Exactly IGNORE_AFTER rejects, unless this test stalled past the 1 s window and the
    // rogue was judged (and ignored) again. The sum may miss a sample or two that the
    // hardware's 16-deep buffer dropped during a stall of its own.
    let (rejected, ignored) = (e["rejected"].as_u64().unwrap(), e["ignored"].as_u64().unwrap());
    assert!(rejected >= IGNORE_AFTER as u64 && ignored > 0, "{e}");
    assert!((sent - 2..=sent).contains(&(rejected + ignored)), "{e}");
    assert_eq!(e["accepted"].as_u64(), Some(0));
    assert!(e["first_reject"].as_str().unwrap().contains("not finite"), "{e}");
    assert!(hw_doc["rejected_by_reason"]["ignored_sender"].as_u64() >= Some(ignored));
    assert_eq!(hw_doc["safe_stop_events"].as_u64(), Some(0), "the rogue caused a safe stop");

    let ctl_doc = json(&ctl_dir.join("controller.json"));
    let e = rogue_entry(&ctl_doc, "/bad_senders", "/state", &node);
    assert_eq!((e["is_ignored"].as_bool(), e["pid"].as_i64()), (Some(true), Some(pid)), "{e}");
    assert!(e["rejected"].as_u64() >= Some(IGNORE_AFTER as u64), "{e}");

    let rep = json(&mon_dir.join("report.json"));
    for service in ["/command", "/state"] {
        let e = rogue_entry(&rep, "/safety/bad_senders", service, &node);
        assert_eq!((e["is_ignored"].as_bool(), e["pid"].as_i64()), (Some(true), Some(pid)), "{e}");
    }
    // The real peers sent nothing bad, so they are not listed.
    let listed = rep["safety"]["bad_senders"].as_array().unwrap();
    assert!(listed.iter().all(|b| b["node"] == node.as_str()), "{listed:?}");
    assert_eq!(rep["safety"]["safe_stop_events"].as_u64(), Some(0));
    // A monitor of its own process locks its memory where that is safe.
    let can_lock = rtsys::setup::can_lock_all_future_memory();
    assert_eq!(rep["machine"]["monitor"]["memory_locked"].as_bool(), Some(can_lock), "{}", rep["machine"]);
    // The arm kept tracking (rms: one VM stall may still cost a few mm at its worst).
    assert!(rep["tracking"]["ee_error_rms_m"].as_f64().unwrap() < 1e-3, "{}", rep["tracking"]);
    let out = std::fs::read_to_string(dir.join("monitor.out")).unwrap();
    assert!(out.contains(&format!("bad command sample from node `{node}` (pid {pid}")), "{out}");
    assert!(out.contains("bad command samples in a row; ignoring it"), "{out}");
    // No safe stop at any time: the rogue never got between the controller and the arm.
    assert!(w.state_log.iter().all(|(_, s)| !s.status.contains(Status::SAFE_STOP)));
    drop(rogue);
}
