//! The monitor process over real iceoryx2 services: a fake controller and hardware
//! publish under a private prefix; the monitor ends at the FINAL telemetry and writes
//! its report. Counts only, no timing assertions.

mod common;

use common::*;
use contract::names::Prefix;
use contract::ports::{Ipc, publish_in_place};
use contract::wire::TelemetryFlags;
use monitor::{MonitorArgs, ViewMode};
use std::time::Duration;

#[test]
fn monitor_reports_a_run_published_over_iceoryx2() {
    let dir = tempfile::tempdir().unwrap();
    let run_dir = dir.path().join("run");
    let prefix_name = format!("montest-{}", std::process::id());
    let args = MonitorArgs {
        scenario: concat!(env!("CARGO_MANIFEST_DIR"), "/../config/scenarios/default.toml").into(),
        prefix: prefix_name.clone(),
        run_dir: Some(run_dir.clone()),
        duration: Some(60.0), // a safety net; the FINAL telemetry ends the run
        view: ViewMode::None,
        // In a thread of this test binary: a lock would hold for the whole binary.
        no_lock_memory: true,
        ..Default::default()
    };
    let monitor = std::thread::spawn(move || monitor::run(args));

    let prefix = Prefix::new(&prefix_name).unwrap();
    let ipc = Ipc::new(&prefix, "fake-peers").unwrap();
    let tp = ipc.telemetry_publisher().unwrap();
    let sp = ipc.state_publisher().unwrap();
    let cp = ipc.command_publisher().unwrap();
    // The monitor writes its partial report once its subscribers exist; it is replaced
    // by rename, so whenever it is there it is whole.
    let partial_path = run_dir.join("report.partial.json");
    let t0 = std::time::Instant::now();
    while !partial_path.exists() && t0.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(10));
    }
    // While it runs, the report so far is on disk, valid, and says it is incomplete.
    let partial: monitor::report::Report =
        serde_json::from_str(&std::fs::read_to_string(&partial_path).unwrap()).unwrap();
    assert!(partial.incomplete);
    let why = partial.incomplete_reason.unwrap_or_default();
    assert!(why.contains("partial report"), "{why}");
    assert!(!run_dir.join("report.json").exists());
    // n ticks, then the controller's closing FINAL sample (which has no tick of its own).
    let n = 300u64;
    for seq in 1..=n + 1 {
        let mut t = telemetry(seq);
        if seq == n + 1 {
            t.flags = TelemetryFlags::FINAL;
            publish_in_place(&tp, |p| *p = t).unwrap();
            break;
        }
        let mut s = contact_state(seq, [10.0, 0.0, 0.0]);
        s.command_sequence = seq;
        s.command_publish_ns = 1_000;
        s.command_receive_ns = 3_000;
        let c = command(seq);
        publish_in_place(&cp, |p| *p = c).unwrap();
        publish_in_place(&sp, |p| *p = s).unwrap();
        if seq == 100 {
            let mut bad = state(1);
            bad.header.sender_id = 0x5555;
            bad.q[0] = f64::NAN;
            publish_in_place(&sp, |p| *p = bad).unwrap();
        }
        publish_in_place(&tp, |p| *p = t).unwrap();
        std::thread::sleep(Duration::from_micros(500));
    }
    let code = monitor.join().unwrap().unwrap();
    assert_eq!(code, std::process::ExitCode::SUCCESS);

    let v = monitor::report::read(&run_dir).unwrap();
    assert_eq!(v.ticks, n);
    assert!(!v.incomplete, "{:?}", v.incomplete_reason);
    let t = &v.streams.telemetry;
    let accounted = t.accepted + t.missed + t.missed_before_attach;
    assert_eq!(accounted, n + 1, "every telemetry sample is received or counted as missed: {t:?}");
    assert_eq!(v.safety.rejected_samples, 1);
    let st = &v.streams.state;
    assert_eq!(st.senders, 2, "the stray publisher is a sender of its own: {st:?}");
    let accounted = st.accepted + st.missed + st.missed_before_attach;
    assert_eq!(accounted, n, "the stray sample does not disturb the hardware's continuity: {st:?}");
    assert_eq!(v.safety.rejected_by_reason.get("non_finite"), Some(&1));
    // The bad sample's publisher is named; one bad sample does not get it ignored.
    let bad = &v.safety.bad_senders;
    assert_eq!(bad.len(), 1, "{bad:?}");
    assert_eq!(bad[0].node.as_deref(), Some(format!("rtbot-{prefix_name}-fake-peers").as_str()));
    assert_eq!((bad[0].rejected, bad[0].is_ignored), (1, false));
    assert!(bad[0].service.ends_with("/state"));
    // Asked not to lock its memory, it did not (tests/bad_peer.rs checks the lock).
    let me = v.machine.monitor.as_ref().expect("the monitor reports itself");
    assert!(!me.memory_locked, "{me:?}");
    // The partial report of the running monitor is gone once the final one is written.
    assert!(!run_dir.join("report.partial.json").exists());
    let rows = std::fs::read_to_string(run_dir.join("samples.csv")).unwrap().lines().count() as u64 - 1;
    // One row per tick: the closing FINAL sample is accepted but is not a tick.
    assert_eq!(rows, t.accepted - 1);
    assert_eq!(rows, n);
    for k in ["wake", "compute", "command_delivery", "round_trip", "state_age"] {
        assert!(run_dir.join(format!("{k}.hlog")).exists());
        assert!(run_dir.join(format!("{k}.hgrm")).exists());
    }
    // A second monitor on the same folder is refused.
    let again = MonitorArgs {
        scenario: concat!(env!("CARGO_MANIFEST_DIR"), "/../config/scenarios/default.toml").into(),
        prefix: prefix_name,
        run_dir: Some(run_dir),
        duration: Some(0.1),
        view: ViewMode::None,
        ..Default::default()
    };
    let err = monitor::run(again).unwrap_err();
    assert!(format!("{err:#}").contains("never overwrites"), "{err:#}");
}
