//! One robot, one controller, one hardware side (docs/contract.md, ownership): a second
//! controller or hardware side on a running prefix is refused at start and named (also
//! one that loses the race for the telemetry port); the run goes on and passes; a
//! controller or hardware side restarted at once after a SIGKILL takes over, never a
//! second publisher; observers are free (two monitors write the same report); no process
//! outlives the launcher, and the hardware side ends in its safe stop; an interrupted run
//! fails, its report incomplete; a bridge whose import is owned here exits 2.

mod common;
use common::*;
use monitor::report::Report;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn tmp(tag: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("own-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// `rtbot run` in the background on `prefix`, into `out` (`--no-rt` unless `extra`
/// says `--rt`).
fn launcher(sc: &str, prefix: &str, duration: &str, out: &Path, extra: &[&str]) -> Proc {
    let mut c = Command::new(exe());
    c.args(["run", "--scenario", sc, "--prefix", prefix, "--duration", duration, "--view", "none", "--no-figures"]);
    if !extra.contains(&"--rt") {
        c.arg("--no-rt");
    }
    let extra: Vec<&str> = extra.iter().copied().filter(|a| *a != "--rt").collect();
    c.arg("--out").arg(out).args(extra).current_dir(root());
    Proc::spawn("rtbot run", c, &Output::Null).expect("start rtbot run")
}

/// Run `sub` on `prefix` to its end (or `timeout`): exit code and stderr.
fn second(sub: &str, sc: &str, prefix: &str, timeout: Duration) -> (Option<i32>, String) {
    let mut c = Command::new(exe());
    c.args([sub, "--scenario", sc, "--prefix", prefix, "--no-rt"]).current_dir(root());
    if sub == "controller" {
        c.args(["--duration", "3"]);
    }
    let mut p = Proc::spawn(sub, c, &Output::Piped).expect("start");
    let st = p.wait_timeout(timeout);
    let mut err = String::new();
    if let Some(mut e) = p.take_stderr() {
        let _ = e.read_to_string(&mut err);
    }
    (st.and_then(|s| s.code()), err)
}

fn until(timeout: Duration, mut f: impl FnMut() -> bool) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < timeout {
        if f() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    false
}

#[test]
fn a_second_controller_and_a_second_hardware_side_are_refused_and_the_run_passes() {
    let (p, sc, out) = (prefix("dual"), tolerant_scenario(), tmp("dual"));
    let mut w = Watch::new(&p);
    // The run is real-time (SCHED_FIFO, pinned, as `rtbot run` is by default), so that
    // the other tests beside it do not disturb its tracking; its deadlines are not this
    // test's subject (a debug build beside other tests misses some): that rule is
    // lifted, every other one holds, the 1 mm tip error among them.
    let mut run = launcher(&sc, &p, "8", &out, &["--rt", "--max-miss-fraction", "1"]);
    assert!(w.until_telemetry(Duration::from_secs(30), |t| t.phase == contract::wire::phase::RUNNING), "never ran");
    let (code, err) = second("controller", &sc, &p, Duration::from_secs(30));
    assert_eq!(code, Some(2), "a second controller must exit 2: {err}");
    assert!(err.contains("already has its controller") && err.contains(&format!("rtbot-{p}-controller")), "{err}");
    assert!(err.contains("(pid ") && err.contains("publishing for"), "{err}");
    let (code, err) = second("hardware-sim", &sc, &p, Duration::from_secs(30));
    assert_eq!(code, Some(2), "a second hardware side must exit 2: {err}");
    assert!(err.contains("already has its hardware side") && err.contains(&format!("rtbot-{p}-hardware")), "{err}");
    let st = run.wait_timeout(Duration::from_secs(90));
    let r: Report = monitor::report::read(&out).expect("a report");
    assert!(r.tracking.ee_error_max_m < 1e-3, "tip error {} m", r.tracking.ee_error_max_m);
    assert_eq!(r.streams.command.second_publisher + r.streams.state.second_publisher, 0);
    assert_eq!(r.verdict, monitor::Verdict::Pass, "{:?}", r.verdict_reasons);
    assert_eq!(st.and_then(|s| s.code()), Some(0));
}

/// `rtbot monitor` on `prefix` into `dir`, its output in `dir` + `.log`.
fn monitor_in(sc: &str, prefix: &str, dir: &Path, extra: &[&str]) -> Proc {
    let mut c = Command::new(exe());
    c.args(["monitor", "--scenario", sc, "--prefix", prefix, "--view", "none", "--no-lock-memory", "--run-dir"]);
    c.arg(dir).args(extra).current_dir(root());
    if let Some(parent) = dir.parent() {
        std::fs::create_dir_all(parent).unwrap();
    }
    Proc::spawn("monitor", c, &Output::File(dir.with_extension("log"))).unwrap()
}

/// The gap between the last sample of one sender and the first of the next in `log`
/// (publish times, ms), for the output: whether the restart came within the monitor's
/// silence rule ([`monitor::aggregate::OWNER_TAKEOVER_NS`]).
fn restart_gap_ms(log: &[contract::wire::Header]) -> Option<f64> {
    let i = log.windows(2).position(|w| w[0].sender_id != w[1].sender_id)?;
    Some(log[i + 1].publish_time_ns.saturating_sub(log[i].publish_time_ns) as f64 * 1e-6)
}

#[test]
fn a_controller_and_a_hardware_side_restarted_at_once_take_over_and_nothing_is_refused() {
    let (p, sc, dir) = (prefix("fast"), tolerant_scenario(), tmp("fast"));
    let (mon_dir, ctl_dir) = (dir.join("monitor"), dir.join("controller"));
    let mut w = Watch::new(&p);
    let mut mon = monitor_in(&sc, &p, &mon_dir, &["--faults-expected", "--max-miss-fraction", "1"]);
    assert!(until(Duration::from_secs(30), || mon_dir.join("report.partial.json").exists()), "monitor not up");
    let mut hw = hardware_in(&sc, Kind::Sim, &p, &[]);
    let mut ctl = controller_in(&sc, &p, "60", &[]);
    let running = |t: &contract::wire::TelemetrySample| t.phase == contract::wire::phase::RUNNING;
    assert!(w.until_telemetry(Duration::from_secs(30), running), "never ran");
    // The controller SIGKILLed and a new one started at once (it runs to its end).
    ctl.kill();
    let ctl_dir_s = ctl_dir.display().to_string();
    let mut ctl = controller_in(&sc, &p, "12", &["--run-dir", &ctl_dir_s]);
    let first_ctl = w.telemetry_log.last().map(|(_, t)| t.header.sender_id);
    let new_ctl = |t: &contract::wire::TelemetrySample| Some(t.header.sender_id) != first_ctl && running(t);
    assert!(w.until_telemetry(Duration::from_secs(30), new_ctl), "the new controller never ran");
    // Then the hardware side.
    hw.kill();
    let _hw = hardware_in(&sc, Kind::Sim, &p, &[]);
    let first_hw = w.state_log.last().map(|(_, s)| s.header.sender_id);
    assert!(w.until_state(Duration::from_secs(30), |s| Some(s.header.sender_id) != first_hw), "no new hardware");
    let back = |t: &contract::wire::TelemetrySample| {
        running(t) && !t.flags.contains(contract::wire::TelemetryFlags::HARDWARE_LOST)
    };
    assert!(w.until_telemetry(Duration::from_secs(30), back), "not running again on the new hardware");
    assert!(ctl.wait_timeout(Duration::from_secs(60)).is_some_and(|s| s.success()), "the controller's end");
    assert!(mon.wait_timeout(Duration::from_secs(30)).is_some_and(|s| s.success()), "the monitor's end");
    w.pump(Duration::from_millis(50));
    let tel: Vec<_> = w.telemetry_log.iter().map(|(_, t)| t.header).collect();
    let states: Vec<_> = w.state_log.iter().map(|(_, s)| s.header).collect();
    let (gap_ctl, gap_hw) = (restart_gap_ms(&tel), restart_gap_ms(&states));
    println!("restart gaps: controller {gap_ctl:?} ms, hardware side {gap_hw:?} ms (publish times)");
    // Within the silence rule's 100 ms only the lookup can have handed the stream over,
    // and it says so; a slower restart (a loaded machine) is the silence rule's.
    let log = std::fs::read_to_string(mon_dir.with_extension("log")).unwrap_or_default();
    let rule_ms = monitor::aggregate::OWNER_TAKEOVER_NS as f64 * 1e-6;
    for (gap, stream) in [(gap_ctl, "telemetry"), (gap_hw, "state")] {
        if gap.is_some_and(|g| g < rule_ms) {
            let said = format!("the {stream} publisher of pid");
            assert!(log.contains(&said) && log.contains("is gone; the next one takes"), "{stream}: {log}");
        }
    }
    let r: Report = monitor::report::read(&mon_dir).expect("the monitor's report");
    println!("verdict {:?}: {:?}", r.verdict, r.verdict_reasons);
    let s = &r.streams;
    for (name, c) in [("telemetry", &s.telemetry), ("state", &s.state), ("command", &s.command)] {
        // A take-over, not a second publisher; nothing refused, nothing missed beyond the
        // dead time (each sender's sequence is whole).
        assert_eq!(c.second_publisher, 0, "{name}: {c:?}");
        assert_eq!((c.senders, c.owners), (2, 2), "{name}: {c:?}");
        assert_eq!((c.rejected, c.missed, c.missed_before_attach), (0, 0, 0), "{name}: {c:?}");
        assert_eq!(c.accepted, c.received, "{name}: {c:?}");
    }
    assert!(!r.verdict_reasons.iter().any(|v| v.contains("second")), "{:?}", r.verdict_reasons);
    assert!(r.safety.bad_senders.is_empty(), "{:?}", r.safety.bad_senders);
    // Neither peer ignored its new counterpart (each may refuse it as not the owner until
    // the old one's timeout, never for longer): the first hardware side took the new
    // controller's commands, the new controller the new hardware side's states.
    let hw1 = w.state_log.iter().rev().find(|(_, s)| Some(s.header.sender_id) == first_hw).unwrap().1;
    assert_eq!(hw1.ignored_commands, 0, "the first hardware side ignored commands of the new controller");
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ctl_dir.join("controller.json")).unwrap()).unwrap();
    for b in doc["bad_senders"].as_array().expect("bad_senders") {
        assert_eq!(b["ignored"], 0, "the new controller ignored a publisher: {b}");
    }
}

#[test]
fn a_controller_that_loses_the_telemetry_port_exits_2_naming_its_owner() {
    let (p, sc) = (prefix("teltaken"), tolerant_scenario());
    let rival = contract::ports::Ipc::new(&contract::names::Prefix::new(&p).unwrap(), "rival").unwrap();
    let _telemetry = rival.telemetry_publisher().unwrap();
    let (code, err) = second("controller", &sc, &p, Duration::from_secs(60));
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("already has its controller") && err.contains(&format!("rtbot-{p}-rival")), "{err}");
}

#[test]
fn a_bridge_whose_import_is_owned_here_exits_2_naming_the_owner() {
    let (p, sc, dir) = (prefix("brown"), tolerant_scenario(), tmp("brown"));
    let certs = dir.join("certs");
    let made = Command::new(exe()).args(["bridge", "certs", "--out"]).arg(&certs).arg("arm").output().unwrap();
    assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));
    // A controller here owns the command service the hardware's bridge would import into.
    let rival = contract::ports::Ipc::new(&contract::names::Prefix::new(&p).unwrap(), "rival").unwrap();
    let _commands = rival.command_publisher().unwrap();
    let listen = format!("quic/127.0.0.1:{}", 20_000 + std::process::id() % 20_000);
    let mut c = Command::new(exe());
    c.args(["bridge", "--role", "hardware", "--prefix", &p, "--listen", &listen, "--name", "arm"]);
    c.args(["--scenario", &sc, "--duration", "30", "--tls-dir"]).arg(&certs).current_dir(root());
    let mut b = Proc::spawn("bridge", c, &Output::Piped).expect("start the bridge");
    let st = b.wait_timeout(Duration::from_secs(60));
    let mut err = String::new();
    if let Some(mut e) = b.take_stderr() {
        let _ = e.read_to_string(&mut err);
    }
    assert_eq!(st.and_then(|s| s.code()), Some(2), "a bridge refused here must exit 2: {err}");
    assert!(err.contains("already has its controller") && err.contains(&format!("rtbot-{p}-rival")), "{err}");
}

#[test]
fn a_hardware_side_whose_controller_is_gone_for_good_ends_after_its_safe_stop() {
    let (p, dir) = (prefix("lost"), tmp("lost"));
    std::fs::create_dir_all(&dir).unwrap();
    // The tolerant scenario (200 ms watchdog) with [hardware] exit_after_controller_lost_s.
    let text = std::fs::read_to_string(tolerant_scenario()).unwrap();
    assert!(text.contains("\n[hardware]\n"), "the scenario has a [hardware] table");
    let sc = dir.join("lost.toml");
    std::fs::write(&sc, text.replace("\n[hardware]\n", "\n[hardware]\nexit_after_controller_lost_s = 0.5\n")).unwrap();
    let sc = sc.display().to_string();
    let mut w = Watch::new(&p);
    let mut hw = Proc::spawn("hardware", hardware_command(&sc, Kind::Sim, &p, &[]), &Output::Piped).unwrap();
    let mut ctl = controller_in(&sc, &p, "60", &[]);
    assert!(w.until_telemetry(Duration::from_secs(30), |t| t.phase == contract::wire::phase::RUNNING), "never ran");
    assert!(hw.try_status().is_none(), "the hardware side ended while its controller ran");
    ctl.kill();
    let safe_stop = |s: &contract::wire::StateSample| s.status.contains(contract::wire::Status::SAFE_STOP);
    assert!(w.until_state(Duration::from_secs(10), safe_stop), "no safe stop");
    let st = hw.wait_timeout(Duration::from_secs(30));
    let mut out = String::new();
    if let Some(mut o) = hw.take_stdout() {
        let _ = o.read_to_string(&mut out);
    }
    assert_eq!(st.and_then(|s| s.code()), Some(0), "the hardware side must end by itself, exit 0: {out}");
    assert!(out.contains("no controller for") && out.contains("exit_after_controller_lost_s"), "{out}");
    // It ended in its safe stop: its last state says so.
    w.pump(Duration::from_millis(50));
    assert!(w.state_log.last().is_some_and(|(_, s)| safe_stop(s)), "the last state is not in a safe stop");
}

#[test]
fn two_monitors_write_the_same_report() {
    let (p, sc) = (prefix("twomon"), tolerant_scenario());
    let (a, b) = (tmp("mon-a"), tmp("mon-b"));
    let mon = |dir: &Path| {
        let mut c = Command::new(exe());
        c.args(["monitor", "--scenario", &sc, "--prefix", &p, "--view", "none", "--no-lock-memory", "--run-dir"]);
        c.arg(dir).current_dir(root());
        Proc::spawn("monitor", c, &Output::Stderr).unwrap()
    };
    let (mut ma, mut mb) = (mon(&a), mon(&b));
    // Both subscribed before the loop starts: their partial reports are written.
    assert!(until(Duration::from_secs(30), || a.join("report.partial.json").exists()
        && b.join("report.partial.json").exists()));
    let _hw = hardware_in(&sc, Kind::Sim, &p, &[]);
    let mut ctl = controller_in(&sc, &p, "3", &[]);
    assert!(ctl.wait_timeout(Duration::from_secs(60)).is_some_and(|s| s.success()));
    assert!(ma.wait_timeout(Duration::from_secs(30)).is_some_and(|s| s.success()));
    assert!(mb.wait_timeout(Duration::from_secs(30)).is_some_and(|s| s.success()));
    let (ra, rb) = (monitor::report::read(&a).unwrap(), monitor::report::read(&b).unwrap());
    assert!(!ra.incomplete && !rb.incomplete);
    assert_eq!((ra.ticks, ra.deadline_misses), (rb.ticks, rb.deadline_misses));
    assert_eq!(ra.latency, rb.latency, "the same samples give the same percentiles");
    assert_eq!(ra.tracking, rb.tracking);
    assert_eq!((ra.streams.telemetry.missed, rb.streams.telemetry.missed), (0, 0));
}

/// The processes whose command line names `prefix`.
fn processes_of(prefix: &str) -> Vec<u32> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else { continue };
        if let Ok(cmd) = std::fs::read(e.path().join("cmdline"))
            && String::from_utf8_lossy(&cmd).split('\0').any(|a| a == prefix)
        {
            out.push(pid);
        }
    }
    out
}

#[test]
fn no_process_outlives_a_killed_launcher() {
    let (p, sc, out) = (prefix("orphan"), tolerant_scenario(), tmp("orphan"));
    let mut w = Watch::new(&p);
    // The case: the hardware side at its real-time policy (SCHED_FIFO where the
    // machine allows it), which must not keep running after the launcher.
    let mut run = launcher(&sc, &p, "20", &out, &["--rt", "--max-miss-fraction", "1"]);
    // Half a second into the run: RUNNING comes within 0.1 s of the start here, before
    // the monitor's first drain has taken any telemetry.
    let running = |t: &contract::wire::TelemetrySample| t.phase == contract::wire::phase::RUNNING;
    assert!(w.until_telemetry(Duration::from_secs(30), |t| running(t) && t.header.tick >= 500));
    assert!(processes_of(&p).len() >= 3, "the three children run");
    run.kill();
    let gone = until(Duration::from_secs(20), || processes_of(&p).is_empty());
    assert!(gone, "children left after the launcher died: {:?}", processes_of(&p));
    // The hardware side went through its safe stop first: its last state says so.
    w.pump(Duration::from_millis(50));
    let (_, last) = w.state_log.last().expect("no state seen");
    println!("the hardware side ran with {:?}", last.process);
    assert!(last.status.contains(contract::wire::Status::SAFE_STOP), "last state {:?}", last.status);
    // They ended as on Ctrl-C: the monitor wrote a report, incomplete, failed.
    let r = monitor::report::read(&out).expect("the monitor's report");
    assert!(r.incomplete, "{:?}", r.incomplete_reason);
    assert_eq!(r.verdict, monitor::Verdict::Fail);
    assert_eq!(r.stop_cause.as_deref(), Some("signal"), "{:?}", r.verdict_reasons);
}

#[test]
fn an_interrupted_run_fails_with_its_reason() {
    let (p, sc, out) = (prefix("sigint"), tolerant_scenario(), tmp("sigint"));
    let mut w = Watch::new(&p);
    let mut run = launcher(&sc, &p, "20", &out, &[]);
    // Half a second into the run (the monitor has drained by then), as above.
    let running = |t: &contract::wire::TelemetrySample| t.phase == contract::wire::phase::RUNNING;
    assert!(w.until_telemetry(Duration::from_secs(30), |t| running(t) && t.header.tick >= 500));
    run.signal(libc::SIGINT);
    let st = run.wait_timeout(Duration::from_secs(60));
    assert_eq!(st.and_then(|s| s.code()), Some(3), "a failed verdict exits 3");
    let r = monitor::report::read(&out).unwrap();
    assert_eq!(r.verdict, monitor::Verdict::Fail);
    assert!(r.incomplete, "an interrupted run's report must say incomplete");
    assert!(r.incomplete_reason.as_deref().is_some_and(|w| w.starts_with("interrupted")), "{:?}", r.incomplete_reason);
    assert!(r.verdict_reasons.iter().any(|s| s.contains("interrupted")), "{:?}", r.verdict_reasons);
    assert!(r.verdict_reasons.iter().any(|s| s.contains("stopped by a signal")), "{:?}", r.verdict_reasons);
    assert_eq!(r.processes.get("controller").map(String::as_str), Some("exit status 0"), "{:?}", r.processes);
}
