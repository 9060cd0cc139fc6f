//! `rtbot run` in a real terminal (tmux): the live view owns the screen, its labels are
//! where the layout puts them, the tick count grows, no line holds text of two frames,
//! a resize and a too-small terminal give a clean frame that says what is hidden, and
//! at the end (or on Ctrl-C) the terminal is back with the usual end-of-run lines. A
//! monitor killed by SIGKILL while it owns the terminal leaves it to the launcher, which
//! puts it back. `rtbot monitor` started by hand shows the same view. Skips, saying so,
//! without tmux (`.ci/run` installs it).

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
    /// A tmux format of the pane (`#{alternate_on}`, `#{cursor_flag}`).
    fn pane(&self, format: &str) -> String {
        let o = self.cmd(&["display-message", "-p", "-t", "v", format]);
        String::from_utf8_lossy(&o.stdout).trim().to_string()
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
        self.until_every(Duration::from_millis(200), timeout, pred)
    }
    /// [`Tmux::until`], capturing every `every`.
    fn until_every(&self, every: Duration, timeout: Duration, pred: impl Fn(&[String]) -> bool) -> Option<Vec<String>> {
        let t0 = Instant::now();
        while t0.elapsed() < timeout {
            let c = self.capture();
            if pred(&c) {
                return Some(c);
            }
            std::thread::sleep(every);
        }
        None
    }
}

impl Tmux {
    /// Capture as often as tmux can until `done` holds (or `timeout`): the last capture
    /// for which `keep` held.
    fn last_while(
        &self,
        timeout: Duration,
        keep: impl Fn(&[String]) -> bool,
        done: impl Fn(&[String]) -> bool,
    ) -> Option<Vec<String>> {
        let (t0, mut kept) = (Instant::now(), None);
        while t0.elapsed() < timeout {
            let c = self.capture();
            if keep(&c) {
                kept = Some(c);
            } else if done(&c) {
                break;
            }
        }
        kept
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
    format!("{}; echo RTBOT-EXIT=$?; sleep 120", run_line(dir, duration))
}

/// The run of [`shell`] alone.
fn run_line(dir: &Path, duration: &str) -> String {
    format!(
        "cd {} && {} run --scenario {} --duration {duration} --no-rt --no-figures --out {}",
        common::root().display(),
        common::exe(),
        common::tolerant_scenario(),
        dir.display()
    )
}

/// The header's rows: those above the verdict line (three in 140 columns, more where
/// its lines wrap).
fn header(c: &[String]) -> &[String] {
    let n = c.iter().take(12).position(|l| l.starts_with("so far ") || l.starts_with("verdict ")).unwrap_or(0);
    &c[..n]
}

fn on_view(c: &[String]) -> bool {
    c.first().is_some_and(|l| l.starts_with("rtbot monitor  prefix")) && header_part(c, "ticks ").is_some()
}

/// The value of the header's part `key...` (parts are joined by ` · `).
fn header_part(c: &[String], key: &str) -> Option<String> {
    header(c).iter().flat_map(|l| l.split(" · ")).find_map(|p| p.trim().strip_prefix(key).map(str::to_string))
}

/// The word after `key` in `line`, up to the next space or comma.
fn word_after<'a>(line: &'a str, key: &str) -> &'a str {
    let at = line.find(key).unwrap_or_else(|| panic!("{key:?} in {line:?}")) + key.len();
    line[at..].split([' ', ',', '─']).next().unwrap()
}

fn ticks(c: &[String]) -> u64 {
    header_part(c, "ticks ").and_then(|v| v.parse().ok()).expect("a tick count")
}

/// The frame drawn after the controller's FINAL telemetry: its verdict line says
/// `verdict`, not `so far`.
fn final_frame(c: &[String]) -> bool {
    on_view(c) && c.get(3).is_some_and(|l| l.starts_with("verdict ")) && frame_problem(c).is_none()
}

/// What is wrong with `c` as one frame of the 140 x 45 layout (each label on its row,
/// boxes closed on both sides, each label once only: a scrolled or half-redrawn screen
/// has two of them), if anything.
fn frame_problem(c: &[String]) -> Option<String> {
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
    if c.len() < 45 {
        return Some(format!("{} rows, not 45", c.len()));
    }
    if let Some((y, s)) = starts.iter().find(|(y, s)| !c[*y].starts_with(s)) {
        return Some(format!("row {y} should start with {s:?}"));
    }
    if !(c[3].starts_with("so far ") || c[3].starts_with("verdict ")) {
        return Some("row 3 is not the verdict line".into());
    }
    if let Some(y) = (9..15).find(|&y| c[y].chars().count() != 140 || !c[y].ends_with('│')) {
        return Some(format!("row {y} is not one frame's box row, 140 wide and closed on the right"));
    }
    let screen = c.join("\n");
    for label in
        ["rtbot monitor", "┌latency", "┌tip error", "┌joints", "┌misses and safety", "│wake ", "deadline misses:"]
    {
        if screen.matches(label).count() != 1 {
            return Some(format!("{label:?} is not there once only"));
        }
    }
    c.iter().any(|l| l.chars().count() > 140).then(|| "a line longer than the terminal".into())
}

fn check_full_frame(c: &[String]) {
    if let Some(p) = frame_problem(c) {
        panic!("{p}:\n{}", c.join("\n"));
    }
}

/// The next whole frame of the view. A capture can fall between two writes of one
/// frame (a redraw reaches tmux in several reads), so a capture that is not a whole frame
/// is taken again, for at most 3 s; the last one is returned either way, to be checked.
fn whole_frame(t: &Tmux) -> Vec<String> {
    t.until(Duration::from_secs(3), |c| on_view(c) && frame_problem(c).is_none()).unwrap_or_else(|| t.capture())
}

fn exit_code(c: &[String]) -> Option<i32> {
    c.iter().find_map(|l| l.strip_prefix("RTBOT-EXIT=").and_then(|v| v.trim().parse().ok()))
}

/// The last frame's contact force (its plot's title, row 16), wake-up latency (row 10)
/// and safety counters (the misses pane) are the report's, at the view's precision.
fn same_as_the_report(last: &[String], rep: &monitor::Report) {
    let frame = last.join("\n");
    let f3 = |v: f64| format!("{v:.3}");
    assert!(rep.contact_force.mean_n > 1.0, "the arm presses on the wall: {:?}", rep.contact_force);
    assert_eq!(word_after(&last[16], " in contact: mean "), f3(rep.contact_force.mean_n), "force mean:\n{frame}");
    assert_eq!(word_after(&last[16], ", std "), f3(rep.contact_force.std_n), "force std:\n{frame}");
    let us = monitor::view::screen::us;
    let w = &rep.latency.wake;
    let want = [w.p50_ns, w.p90_ns, w.p99_ns, w.p999_ns, w.p9999_ns, w.max_ns].map(us);
    let shown: Vec<&str> = last[10].trim_start_matches("│wake").split_whitespace().take(6).collect();
    assert_eq!(shown, want, "wake p50 .. max:\n{frame}");
    let line = |key: &str| last.iter().find(|l| l.contains(key)).unwrap_or_else(|| panic!("{key:?}:\n{frame}"));
    let sf = &rep.safety;
    let counters = [
        ("hardware: safe stops ", sf.safe_stop_events),
        (" · commands rejected ", sf.rejected_commands),
        ("controller: states rejected ", sf.rejected_states),
        (" · stale ", sf.stale_states),
    ];
    for (key, want) in counters {
        assert_eq!(word_after(line(key), key), want.to_string(), "{key:?}:\n{frame}");
    }
}

#[test]
fn the_live_view_in_a_real_terminal() {
    let _alone = common::alone();
    if !tmux_available() {
        eprintln!("skipping the real-terminal test: tmux is not installed (apt-get install tmux; .ci/run does)");
        return;
    }
    let dir = out_dir("full");
    let t = Tmux::start("full", 140, 45, &shell(&dir, "8"));
    t.until(Duration::from_secs(60), on_view).expect("the live view appears");
    let mut frames = vec![whole_frame(&t)];
    for _ in 0..3 {
        std::thread::sleep(Duration::from_millis(1200));
        let c = whole_frame(&t);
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
    // The run's last frame, drawn once the controller's FINAL telemetry is in (shown for
    // the monitor's linger, 300 ms): its figures are final. Captured as often as tmux can.
    // The monitor draws it again from everything it drained before giving the terminal
    // back (for the linger again): the last final frame seen is the one compared.
    let last = t
        .last_while(Duration::from_secs(90), final_frame, |c| exit_code(c).is_some())
        .unwrap_or_else(|| panic!("the final frame of the view was not seen:\n{}", t.capture_all().join("\n")));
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
    // The report gives the figures the view's last frame gave: ticks and misses (row 1),
    // the tip error's max and RMS (its plot's title, row 16), at the view's precision.
    let rep: monitor::Report = monitor::report::read(&dir).expect("report.json");
    let shown = |row: usize, key: &str| word_after(&last[row], key).to_string();
    let frame = last.join("\n");
    assert_eq!(ticks(&last), rep.ticks, "ticks:\n{frame}");
    assert_eq!(header_part(&last, "misses "), Some(rep.deadline_misses.to_string()), "misses:\n{frame}");
    let mm = |m: f64| format!("{:.3}", m * 1e3);
    assert_eq!(shown(16, "tip error (mm): max "), mm(rep.tracking.ee_error_max_m), "tip error max:\n{frame}");
    assert_eq!(shown(16, ", RMS "), mm(rep.tracking.ee_error_rms_m), "tip error RMS:\n{frame}");
    assert!(rep.tracking.ee_error_max_m > 0.0, "a moving robot tracks with some error");
    same_as_the_report(&last, &rep);
    assert!(dir.join("monitor.log").is_file() && dir.join("controller.log").is_file());
    drop(t);
    let _ = std::fs::remove_dir_all(&dir);
    resize_and_interrupt();
}

/// The second part of the real-terminal test: a resize to a small terminal and back,
/// then Ctrl-C.
fn resize_and_interrupt() {
    let dir = out_dir("small");
    let t = Tmux::start("small", 140, 45, &shell(&dir, "30"));
    t.until(Duration::from_secs(60), on_view).expect("the live view appears");
    t.resize(100, 26);
    let small = t
        .until(Duration::from_secs(5), |c| c.len() == 26 && c[25].starts_with("hidden (terminal 100x26"))
        .unwrap_or_else(|| panic!("a 100x26 frame says what is hidden:\n{}", t.capture().join("\n")));
    assert!(on_view(&small), "{}", small.join("\n"));
    // The header wraps between its parts: none is cut.
    let head = header(&small).join("\n");
    assert_eq!(head.matches("Ctrl-C ends the run and writes the report").count(), 1, "{}", small.join("\n"));
    for key in ["folder ", "up ", "deadline ", "misses ", "overruns ", "hardware: "] {
        assert!(header_part(&small, key).is_some(), "{key:?} in the header:\n{}", small.join("\n"));
    }
    assert!(small.iter().any(|l| l.starts_with("┌latency")), "{}", small.join("\n"));
    assert!(small.iter().all(|l| l.chars().count() <= 100), "{}", small.join("\n"));
    assert_eq!(small.join("\n").matches("rtbot monitor").count(), 1, "{}", small.join("\n"));
    t.resize(60, 12);
    t.until(Duration::from_secs(5), |c| c.join(" ").contains("terminal 60x12 is smaller than the"))
        .unwrap_or_else(|| panic!("a 60x12 terminal gets the summary:\n{}", t.capture().join("\n")));
    t.resize(140, 45);
    t.until(Duration::from_secs(5), |c| c.len() == 45 && on_view(c)).expect("the full view again");
    check_full_frame(&whole_frame(&t));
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

/// A monitor killed by SIGKILL while its view owns the terminal cannot restore it: the
/// launcher does (the normal screen, the cursor shown, the terminal's settings as they
/// were before the run).
#[test]
fn a_killed_monitor_leaves_the_terminal_to_the_launcher() {
    let _alone = common::alone();
    if !tmux_available() {
        eprintln!("skipping the real-terminal test: tmux is not installed (apt-get install tmux; .ci/run does)");
        return;
    }
    let dir = out_dir("killed");
    let line = format!(
        "S=$(stty -g); {}; echo RTBOT-EXIT=$?; [ \"$(stty -g)\" = \"$S\" ] && echo TERMIOS-SAME || echo TERMIOS-CHANGED; sleep 120",
        run_line(&dir, "30")
    );
    let t = Tmux::start("killed", 140, 45, &line);
    let c = t.until(Duration::from_secs(60), |c| on_view(c) && c[7].starts_with("monitor    pid ")).expect("the view");
    assert_eq!(t.pane("#{alternate_on}"), "1", "the view is on the alternate screen");
    let pid = word_after(&c[7], "monitor    pid ").to_string();
    let killed = Command::new("kill").args(["-KILL", &pid]).status().expect("kill");
    assert!(killed.success(), "kill -KILL {pid}");
    let end = t
        .until(Duration::from_secs(90), |c| c.iter().any(|l| l.starts_with("TERMIOS-")))
        .unwrap_or_else(|| panic!("the run ends:\n{}", t.capture_all().join("\n")));
    let screen = t.capture_all().join("\n");
    assert_eq!(t.pane("#{alternate_on}"), "0", "back on the normal screen:\n{screen}");
    assert_eq!(t.pane("#{cursor_flag}"), "1", "the cursor shown:\n{screen}");
    assert!(end.iter().any(|l| l == "TERMIOS-SAME"), "the terminal's settings restored:\n{screen}");
    assert!(screen.contains("rtbot run: the monitor was killed; the launcher restored the terminal"), "{screen}");
    assert!(screen.contains("the monitor exited") && screen.contains("signal 9"), "{screen}");
    drop(t);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `rtbot monitor` started by hand in a terminal, on a hardware side and a controller
/// started apart, shows the same view: its labels where the layout puts them, the tick
/// count growing.
#[test]
fn the_same_view_for_a_monitor_started_by_hand() {
    let _alone = common::alone();
    if !tmux_available() {
        eprintln!("skipping the real-terminal test: tmux is not installed (apt-get install tmux; .ci/run does)");
        return;
    }
    let dir = out_dir("by-hand");
    let prefix = common::prefix("byhand");
    let sc = common::tolerant_scenario();
    let line = format!(
        "cd {} && {} monitor --scenario {sc} --prefix {prefix} --run-dir {} --view tui --no-lock-memory --duration 60; echo RTBOT-EXIT=$?; sleep 120",
        common::root().display(),
        common::exe(),
        dir.display()
    );
    let t = Tmux::start("by-hand", 140, 45, &line);
    t.until(Duration::from_secs(60), |c| c.first().is_some_and(|l| l.starts_with("rtbot monitor  prefix")))
        .unwrap_or_else(|| panic!("the view appears:\n{}", t.capture_all().join("\n")));
    let _hw = common::hardware_in(&sc, common::Kind::Sim, &prefix, &[]);
    let _ctl = common::controller_in(&sc, &prefix, "5", &[]);
    let first = t
        .until(Duration::from_secs(60), |c| on_view(c) && ticks(c) > 0 && frame_problem(c).is_none())
        .unwrap_or_else(|| panic!("a whole frame with ticks:\n{}", t.capture().join("\n")));
    std::thread::sleep(Duration::from_millis(1500));
    let later = whole_frame(&t);
    check_full_frame(&later);
    assert!(ticks(&later) > ticks(&first), "ticks grow: {} then {}", ticks(&first), ticks(&later));
    assert!(later[0].contains(&format!("prefix {prefix}")), "{}", later[0]);
    assert!(later[5].starts_with("controller pid "), "the controller's process line:\n{}", later.join("\n"));
    t.until(Duration::from_secs(60), |c| exit_code(c).is_some())
        .unwrap_or_else(|| panic!("the monitor ends:\n{}", t.capture_all().join("\n")));
    let screen = t.capture_all().join("\n");
    assert!(screen.contains("monitor: verdict"), "{screen}");
    assert!(!screen.contains("┌latency") && !screen.contains("so far "), "the view is gone:\n{screen}");
    drop(t);
    let _ = std::fs::remove_dir_all(&dir);
}
