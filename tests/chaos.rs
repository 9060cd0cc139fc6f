//! A short chaos run: one event of each kind of fault the controller and the hardware
//! side can suffer (kill the controller, kill the hardware, freeze the controller),
//! checked by `rtbot chaos` itself from the samples; it exits 0 only without violations.
//! The safe stop may come up to 20 ms after the watchdog (in the hardware's time): the
//! test runs without real-time scheduling beside other tests on a shared machine, where
//! the hardware's own loop wakes late by a few ms (e2e.rs checks the 2 ms bound alone).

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
            "--duration",
            "20",
            "--events",
            "3",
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
        ])
        .current_dir(root())
        .stdin(Stdio::null())
        .output()
        .expect("run rtbot chaos");
    let text = String::from_utf8_lossy(&r.stdout);
    println!("{text}");
    let _ = std::fs::remove_dir_all(&out);
    assert!(r.status.success(), "chaos exit {:?}:\n{text}\n{}", r.status, String::from_utf8_lossy(&r.stderr));
    assert_eq!(text.lines().filter(|l| l.starts_with("event")).count(), 3, "{text}");
    assert!(text.contains("summary: 3 events"), "{text}");
    assert!(text.contains("a new run on the prefix publishes"), "{text}");
}
