//! A short chaos run: kill the controller, kill the hardware, freeze the controller,
//! kill the monitor, checked by `rtbot chaos` itself from the samples and the files
//! (the killed monitor's rows, at most its last second missing, its partial report,
//! no iceoryx2 file of any of the run's processes left); it exits 0 only without
//! violations.
//! The safe stop may come up to 20 ms after the watchdog (in the hardware's time): the
//! test runs without real-time scheduling beside other tests on a shared machine, where
//! the hardware's own loop wakes late by a few ms (e2e.rs checks a controller kill alone;
//! the 2 ms precision is for release builds at SCHED_FIFO: chaos runs and soaks).

mod common;
use common::*;
use std::process::{Command, Stdio};

#[test]
fn a_short_chaos_run_has_no_violation() {
    let p = prefix("chaos");
    let out = std::env::temp_dir().join(format!("rtbot-chaos-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = out.display().to_string();
    let sc = scenario();
    let r = Command::new(exe())
        .args([
            "chaos",
            // `--events 4` ends it; the duration only caps it (a restart after a safe
            // stop approaches the line again, which can take over 10 s).
            "--duration",
            "600",
            "--events",
            "4",
            "--seed",
            "7",
            "--safe-stop-slack-ms",
            "20",
            "--prefix",
            &p,
            "--out",
            &o,
            "--scenario",
            &sc,
            // Timing is not this test's subject (a debug build at SCHED_OTHER beside
            // other tests misses deadlines now and then); the release chaos runs of
            // docs/reliability.md keep the 0.5 % rule.
            "--max-miss-fraction",
            "1",
        ])
        .current_dir(root())
        .stdin(Stdio::null())
        .output()
        .expect("run rtbot chaos");
    let text = String::from_utf8_lossy(&r.stdout);
    println!("{text}");
    let reports = monitor_reports(&out);
    let _ = std::fs::remove_dir_all(&out);
    assert!(r.status.success(), "chaos exit {:?}:\n{text}\n{}", r.status, String::from_utf8_lossy(&r.stderr));
    assert_eq!(text.lines().filter(|l| l.starts_with("event")).count(), 4, "{text}");
    assert!(text.contains("summary: 4 events"), "{text}");
    let kill_monitor = text.lines().find(|l| l.contains("KillMonitor")).expect("a monitor kill");
    assert!(kill_monitor.contains("partial report") && kill_monitor.contains("s of states not on disk"), "{text}");
    assert!(text.contains("no /dev/shm or node file of the run's"), "{text}");
    assert!(text.contains("a new run on the prefix publishes"), "{text}");
    assert!(text.contains("end: the run's verdict") && text.contains("PASS"), "{text}");
    assert!(text.contains("end: the last monitor's ownership: owners"), "{text}");
    // Every monitor's report (the killed one's partial one too): each restart of the
    // controller and of the hardware side was a take-over, never a second publisher,
    // and nothing of theirs was ignored.
    assert_eq!(reports.len(), 2, "the killed monitor's and the last one's");
    for (dir, r) in &reports {
        let s = &r.streams;
        for (name, c) in [("telemetry", &s.telemetry), ("state", &s.state), ("command", &s.command)] {
            assert_eq!(c.second_publisher, 0, "{dir} {name}: {c:?}");
        }
        for reason in ["not_owner", "ignored_sender"] {
            assert_eq!(r.safety.rejected_by_reason.get(reason), Some(&0), "{dir}: {:?}", r.safety.rejected_by_reason);
        }
        assert!(r.safety.bad_senders.is_empty(), "{dir}: {:?}", r.safety.bad_senders);
        assert!(!r.verdict_reasons.iter().any(|v| v.contains("second")), "{dir}: {:?}", r.verdict_reasons);
    }
    // The controller and the hardware side were killed before the monitor: its first
    // report saw both take over.
    let first = &reports[0].1.streams;
    assert!(first.telemetry.owners >= 2 && first.command.owners >= 2 && first.state.owners >= 2, "{first:?}");
}

/// The report of each monitor of the chaos run, in order: `report.json`, or the partial
/// one of a killed monitor.
fn monitor_reports(out: &std::path::Path) -> Vec<(String, monitor::Report)> {
    let mut dirs: Vec<_> = std::fs::read_dir(out).expect("the run folders").flatten().map(|e| e.path()).collect();
    dirs.retain(|d| d.file_name().is_some_and(|n| n.to_string_lossy().starts_with("monitor-")));
    dirs.sort();
    dirs.iter()
        .map(|d| {
            let file = [d.join("report.json"), d.join("report.partial.json")].into_iter().find(|f| f.exists());
            let text = std::fs::read_to_string(file.expect("a report")).expect("read the report");
            (d.display().to_string(), serde_json::from_str(&text).expect("a report"))
        })
        .collect()
}
