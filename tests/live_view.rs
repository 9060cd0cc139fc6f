//! `rtbot run` in a real terminal (tmux): the live view owns the screen, its labels are
//! where the layout puts them, the tick count grows, no line holds text of two frames,
//! a resize and a too-small terminal give a clean frame that says what is hidden, and
//! at the end (or on Ctrl-C) the terminal is back with the usual end-of-run lines.
//! Skips, saying so, without tmux (`.ci/run` installs it).

mod common;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// A tmux server of this test alone (its own socket), killed when dropped.
struct Tmux {
    socket: String,
}

impl Tmux {
    fn cmd(&self, args: &[&str]) -> std::process::Output {
        Command::new("tmux").arg("-L").arg(&self.socket).args(args).output().expect("run tmux")
    }
    /// A detached `w` x `h` session running `shell`.
    fn start(tag: &str, w: u16, h: u16, shell: &str) -> Tmux {
        let t = Tmux { socket: format!("rtbot-test-{}-{tag}", std::process::id()) };
        let (w, h) = (w.to_string(), h.to_string());
        let o = t.cmd(&["new-session", "-d", "-s", "v", "-x", &w, "-y", &h, shell]);
        assert!(o.status.success(), "tmux new-session: {}", String::from_utf8_lossy(&o.stderr));
        t
    }
    fn capture(&self) -> Vec<String> {
        let o = self.cmd(&["capture-pane", "-p", "-t", "v"]);
        String::from_utf8_lossy(&o.stdout).lines().map(str::to_string).collect()
    }
    /// The whole pane with its history, wrapped lines joined.
    fn capture_all(&self) -> Vec<String> {
        let o = self.cmd(&["capture-pane", "-p", "-J", "-S", "-1000", "-t", "v"]);
        String::from_utf8_lossy(&o.stdout).lines().map(str::to_string).collect()
    }
    fn keys(&self, keys: &str) {
        self.cmd(&["send-keys", "-t", "v", keys]);
    }
    fn resize(&self, w: u16, h: u16) {
        let o = self.cmd(&["resize-window", "-t", "v", "-x", &w.to_string(), "-y", &h.to_string()]);
        assert!(o.status.success(), "tmux resize-window: {}", String::from_utf8_lossy(&o.stderr));
    }
    /// Capture until `pred` holds (or `timeout`).
    fn until(&self, timeout: Duration, pred: impl Fn(&[String]) -> bool) -> Option<Vec<String>> {
        let t0 = Instant::now();
        while t0.elapsed() < timeout {
            let c = self.capture();
            if pred(&c) {
                return Some(c);
            }
            std::thread::sleep(Duration::from_millis(200));
        }
        None
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = self.cmd(&["kill-server"]);
    }
}

fn tmux_available() -> bool {
    Command::new("tmux").arg("-V").output().is_ok_and(|o| o.status.success())
}

fn out_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rtbot-live-view-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The shell line: the run, then its exit code, then a pause to read the screen.
fn shell(dir: &Path, duration: &str) -> String {
    format!(
        "cd {} && {} run --scenario {} --duration {duration} --no-rt --no-figures --out {}; echo RTBOT-EXIT=$?; sleep 120",
        common::root().display(),
        common::exe(),
        common::tolerant_scenario(),
        dir.display()
    )
}

fn on_view(c: &[String]) -> bool {
    c.first().is_some_and(|l| l.starts_with("rtbot monitor  prefix"))
        && c.get(1).is_some_and(|l| l.contains(" · ticks "))
}

fn ticks(c: &[String]) -> u64 {
    let l = &c[1];
    let at = l.find(" · ticks ").expect("ticks on row 1") + " · ticks ".len();
    l[at..].split(' ').next().unwrap().parse().expect("a tick count")
}

/// One frame of the 140 x 45 layout: each label on its row, boxes closed on both sides,
/// and each label once only (a scrolled or half-redrawn screen has two of them).
fn check_full_frame(c: &[String]) {
    let starts = [
        (0, "rtbot monitor  prefix"),
        (1, "phase "),
        (5, "controller "),
        (6, "hardware   "),
        (7, "monitor    pid"),
        (8, "┌latency (whole run)"),
        (9, "│latency          p50     p90     p99     p99.9   p99.99  max     max/dl"),
        (10, "│wake "),
        (11, "│compute "),
        (12, "│command_delivery "),
        (13, "│round_trip "),
        (14, "│state_age "),
        (15, "└"),
        (16, "┌tip error (mm)"),
        (25, "┌joints (newest tick)"),
        (31, "┌misses and safety"),
        (44, "└"),
    ];
    let screen = c.join("\n");
    for (y, s) in starts {
        assert!(c[y].starts_with(s), "row {y} should start with {s:?}:\n{screen}");
    }
    assert!(c[3].starts_with("so far ") || c[3].starts_with("verdict "), "row 3:\n{screen}");
    for (y, l) in c.iter().enumerate().take(15).skip(9) {
        assert_eq!(l.chars().count(), 140, "row {y} is one frame's box row:\n{screen}");
        assert!(l.ends_with('│'), "row {y} closed on the right:\n{screen}");
    }
    for label in
        ["rtbot monitor", "┌latency", "┌tip error", "┌joints", "┌misses and safety", "│wake ", "deadline misses:"]
    {
        assert_eq!(screen.matches(label).count(), 1, "{label:?} once only:\n{screen}");
    }
    assert!(c.iter().all(|l| l.chars().count() <= 140), "no line longer than the terminal:\n{screen}");
}

fn exit_code(c: &[String]) -> Option<i32> {
    c.iter().find_map(|l| l.strip_prefix("RTBOT-EXIT=").and_then(|v| v.trim().parse().ok()))
}

#[test]
fn the_live_view_in_a_real_terminal() {
    if !tmux_available() {
        eprintln!("skipping the real-terminal test: tmux is not installed (apt-get install tmux; .ci/run does)");
        return;
    }
    let dir = out_dir("full");
    let t = Tmux::start("full", 140, 45, &shell(&dir, "8"));
    let first = t.until(Duration::from_secs(60), on_view).expect("the live view appears");
    let mut frames = vec![first];
    for _ in 0..3 {
        std::thread::sleep(Duration::from_millis(1200));
        let c = t.capture();
        if on_view(&c) {
            frames.push(c);
        }
    }
    assert!(frames.len() >= 3, "at least three frames of the view captured");
    for f in &frames {
        check_full_frame(f);
    }
    let counts: Vec<u64> = frames.iter().map(|f| ticks(f)).collect();
    assert!(counts.windows(2).all(|w| w[0] <= w[1]) && counts.last() > counts.first(), "ticks grow: {counts:?}");
    // The end: the terminal back, the usual lines, no box left.
    t.until(Duration::from_secs(90), |c| exit_code(c).is_some()).expect("the run ends");
    let end = t.capture_all();
    let screen = end.join("\n");
    assert!(matches!(exit_code(&end), Some(0) | Some(3)), "{screen}");
    for l in [
        "rtbot run: scenario",
        "monitor: verdict",
        "hardware-sim: 3 joints",
        "controller: 3 joints",
        "rtbot run: verdict",
    ] {
        assert!(screen.contains(l), "{l:?} after the view:\n{screen}");
    }
    assert!(!screen.contains("┌latency") && !screen.contains("so far "), "the view is gone:\n{screen}");
    // The report gives the figures the view gave (the last frame's tip error title).
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    assert!(rep["tracking"]["ee_error_max_m"].as_f64().unwrap() > 0.0, "a moving robot tracks with some error");
    assert!(dir.join("monitor.log").is_file() && dir.join("controller.log").is_file());
    drop(t);
    let _ = std::fs::remove_dir_all(&dir);

    // A resize to a small terminal, back, then Ctrl-C.
    let dir = out_dir("small");
    let t = Tmux::start("small", 140, 45, &shell(&dir, "30"));
    t.until(Duration::from_secs(60), on_view).expect("the live view appears");
    t.resize(100, 26);
    let small = t
        .until(Duration::from_secs(5), |c| c.len() == 26 && c[25].starts_with("hidden (terminal 100x26"))
        .unwrap_or_else(|| panic!("a 100x26 frame says what is hidden:\n{}", t.capture().join("\n")));
    assert!(on_view(&small), "{}", small.join("\n"));
    assert!(small[8].starts_with("┌latency"), "{}", small.join("\n"));
    assert!(small.iter().all(|l| l.chars().count() <= 100), "{}", small.join("\n"));
    assert_eq!(small.join("\n").matches("rtbot monitor").count(), 1, "{}", small.join("\n"));
    t.resize(60, 12);
    t.until(Duration::from_secs(5), |c| c.join(" ").contains("terminal 60x12 is smaller than the"))
        .unwrap_or_else(|| panic!("a 60x12 terminal gets the summary:\n{}", t.capture().join("\n")));
    t.resize(140, 45);
    let back = t.until(Duration::from_secs(5), |c| c.len() == 45 && on_view(c)).expect("the full view again");
    check_full_frame(&back);
    t.keys("C-c");
    t.until(Duration::from_secs(60), |c| exit_code(c).is_some()).expect("Ctrl-C ends the run");
    let end = t.capture_all();
    let screen = end.join("\n");
    assert_eq!(exit_code(&end), Some(3), "{screen}");
    assert!(screen.contains("rtbot run: verdict FAIL") && screen.contains("interrupted"), "{screen}");
    assert!(!screen.contains("┌latency") && !screen.contains("so far "), "a clean screen:\n{screen}");
    drop(t);
    let _ = std::fs::remove_dir_all(&dir);
}
