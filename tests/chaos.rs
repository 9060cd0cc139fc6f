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
    let _ = std::fs::remove_dir_all(&out);
    assert!(r.status.success(), "chaos exit {:?}:\n{text}\n{}", r.status, String::from_utf8_lossy(&r.stderr));
    assert_eq!(text.lines().filter(|l| l.starts_with("event")).count(), 4, "{text}");
    assert!(text.contains("summary: 4 events"), "{text}");
    let kill_monitor = text.lines().find(|l| l.contains("KillMonitor")).expect("a monitor kill");
    assert!(kill_monitor.contains("partial report") && kill_monitor.contains("s of states not on disk"), "{text}");
    assert!(text.contains("no /dev/shm or node file of the run's"), "{text}");
    assert!(text.contains("a new run on the prefix publishes"), "{text}");
    assert!(text.contains("end: the run's verdict") && text.contains("PASS"), "{text}");
}
