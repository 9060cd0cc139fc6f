//! `rtbot run` (and `rtbot` with no command): launch the monitor, the hardware side and
//! the controller as child processes for one soft-real-time run, then report.
//!
//! Before anything starts, every option and scenario value the processes would refuse
//! is checked (`rtbot::launch::check`): a refusal exits 2 and writes nothing. The
//! children are this same binary (or the hardware kind's Python), started with a death
//! signal: none outlives the launcher. While the monitor's live view owns the terminal
//! the launcher prints nothing and the other processes write only to their logs in the
//! run folder. The verdict is the monitor's (from the samples) with what only the
//! launcher knows folded in: how each process ended. Exit code: 0 when the verdict
//! passes, 3 when it fails, 2 when the run is refused before it starts, 1 on errors.

use anyhow::{Context, Result};
use rtbot::launch::check::{self, Checked};
use rtbot::launch::{Plan, Role};
use rtsys::child::{ChildProc, Output, describe};
use std::path::Path;
use std::process::ExitCode;
use std::time::{Duration, Instant};

pub use rtbot::launch::check::RunArgs as Args;

/// Run the launcher.
pub fn run(args: Args) -> Result<ExitCode> {
    let checked = match check::check(&args) {
        Ok(c) => c,
        Err(r) => {
            eprintln!("rtbot run: {r}");
            return Ok(ExitCode::from(2));
        }
    };
    // Before any child starts: a Ctrl-C from now on ends the run in order.
    rtsys::signals::install();
    let run_dir = rtsys::rundir::create_run_dir(args.out.as_deref(), "run")?;
    let view = args.view.resolve();
    let tui = view == monitor::ViewMode::Tui;
    let c = &checked;
    println!(
        "rtbot run: scenario {} ({}), {} Hz, {} s, {} clock, {} hardware, prefix {}, folder {}",
        c.scenario.name,
        c.scenario_path.display(),
        c.rate_hz,
        c.duration_s,
        if args.remote_hardware.is_some() { "hardware" } else { args.clock.name() },
        if args.remote_hardware.is_some() { "remote" } else { c.kind.name },
        c.prefix,
        run_dir.display()
    );
    // The terminal as it was, to put back if the monitor owning it is killed.
    let terminal = rtbot::launch::terminal::Saved::now();
    let mut procs = start(&args, c, &run_dir, view)?;
    if !tui {
        for (name, log) in [("hardware", Role::Hardware), ("controller", Role::Controller)] {
            if let Some(l) = first_line(&run_dir.join(log.log_name()), Duration::from_secs(5)) {
                println!("{l}");
            } else {
                println!("rtbot run: no start-up line from the {name} yet");
            }
        }
    }
    let mut outcome = procs.wait_for_the_run();
    procs.finish(&mut outcome);
    if tui && terminal.restore_after(procs.monitor.try_status()) {
        println!("rtbot run: the monitor was killed; the launcher restored the terminal");
    }
    // The view is gone (the monitor restored the terminal): the hardware's and the
    // controller's lines, from their start-up line when the view showed it.
    print_logs(&run_dir, if tui { 0 } else { 1 });
    conclude(&args, &run_dir, &outcome)
}

/// The three children.
struct Procs {
    monitor: ChildProc,
    hardware: ChildProc,
    controller: ChildProc,
    started: Instant,
}

/// What the launcher saw of the processes.
#[derive(Default)]
struct Outcome {
    /// `name -> how it ended`, for the report.
    processes: Vec<(String, String)>,
    /// What went wrong, as verdict reasons.
    reasons: Vec<String>,
    /// The launcher got SIGINT or SIGTERM.
    interrupted: bool,
}

fn start(args: &Args, c: &Checked, run_dir: &Path, view: monitor::ViewMode) -> Result<Procs> {
    let exe = std::env::current_exe().context("finding this executable")?;
    let d = run_dir.display().to_string();
    let mut common = vec!["--rate".into(), c.rate_hz.to_string(), "--run-dir".into(), d];
    // A remote hardware side owns time.
    let clock = if args.remote_hardware.is_some() { "hardware" } else { args.clock.name() };
    common.extend(["--clock".into(), clock.into()]);
    if args.ignore_joint_limits {
        common.push("--ignore-joint-limits".into());
    }
    let plan = Plan::new(exe, &c.scenario_path, &c.prefix, c.kind).with_common(&common);
    let log = |r: Role| Output::File(run_dir.join(r.log_name()));
    let view_name = match view {
        monitor::ViewMode::Tui => "tui",
        monitor::ViewMode::Line => "line",
        _ => "none",
    };
    let mut mon = vec!["--view".into(), view_name.into(), "--exit-code-from-verdict".into()];
    mon.extend(["--max-csv-mb".into(), args.max_csv_mb.to_string()]);
    mon.extend(["--duration".into(), (c.duration_s + 30.0).to_string()]);
    if let Some(f) = args.max_miss_fraction {
        mon.extend(["--max-miss-fraction".into(), f.to_string()]);
    }
    if args.no_rt {
        mon.push("--no-lock-memory".into());
    }
    if args.no_mcap {
        mon.push("--no-mcap".into());
    }
    if let Some(a) = &args.foxglove {
        mon.extend(["--foxglove".into(), a.clone(), "--foxglove-hz".into(), args.foxglove_hz.to_string()]);
    }
    if args.remote_hardware.is_some() {
        mon.push("--other-clocks".into());
    }
    if let Some(free) = monitor_core(&c.cpus) {
        mon.extend(["--cpu".into(), free.to_string()]);
    }
    let mon_out = if view == monitor::ViewMode::None { log(Role::Monitor) } else { Output::Inherit };
    let monitor = plan.spawn(Role::Monitor, &mon, &mon_out).context("starting the monitor")?;
    let rt = |cpu: Option<&usize>| -> Vec<String> {
        let mut v = Vec::new();
        if let Some(c) = cpu {
            v.extend(["--cpu".into(), c.to_string()]);
        }
        if args.no_rt {
            v.push("--no-rt".into());
        }
        v
    };
    let hardware = match &args.remote_hardware {
        Some(endpoint) => spawn_bridge(&plan, endpoint, args, run_dir, &log(Role::Hardware))?,
        None => plan
            .spawn(Role::Hardware, &rt(c.cpus.get(1)), &log(Role::Hardware))
            .context("starting the hardware side")?,
    };
    let mut ctl = rt(c.cpus.first());
    if args.remote_hardware.is_some() {
        ctl.push("--remote-hardware".into());
    }
    ctl.extend(["--duration".into(), c.duration_s.to_string()]);
    if args.ignore_effort_limits {
        ctl.push("--ignore-effort-limits".into());
    }
    let controller = plan.spawn(Role::Controller, &ctl, &log(Role::Controller)).context("starting the controller")?;
    Ok(Procs { monitor, hardware, controller, started: Instant::now() })
}

impl Procs {
    fn at(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    /// Wait for the controller to end the run. A SIGINT or SIGTERM to the launcher, or
    /// the hardware side or the monitor ending early, ends it now (the controller gets
    /// SIGINT and sends its closing sample).
    fn wait_for_the_run(&mut self) -> Outcome {
        let mut o = Outcome::default();
        let mut asked_to_stop = false;
        while self.controller.try_status().is_none() {
            let mut stop = |why: Option<String>, o: &mut Outcome, c: &mut ChildProc| {
                o.reasons.extend(why);
                if !asked_to_stop {
                    asked_to_stop = true;
                    c.signal(libc::SIGINT);
                }
            };
            if rtsys::signals::stop_requested() && !o.interrupted {
                o.interrupted = true;
                let why = format!("the run was interrupted: the launcher got SIGINT or SIGTERM {:.1} s in", self.at());
                stop(Some(why), &mut o, &mut self.controller);
            }
            let at = self.at();
            for p in [&mut self.hardware, &mut self.monitor] {
                if let Some(s) = p.try_status()
                    && !o.processes.iter().any(|(n, _)| n == p.name())
                {
                    let why = format!(
                        "the {} exited {at:.1} s into the run ({}), before it ended",
                        p.name(),
                        describe(Some(s))
                    );
                    o.processes.push((p.name().to_string(), describe(Some(s))));
                    stop(Some(why), &mut o, &mut self.controller);
                }
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        // A Ctrl-C reaches the controller too, which may end before the loop saw it.
        if rtsys::signals::stop_requested() && !o.interrupted {
            o.interrupted = true;
            o.reasons
                .push(format!("the run was interrupted: the launcher got SIGINT or SIGTERM {:.1} s in", self.at()));
        }
        o
    }

    /// After the controller: let the monitor write its report, then stop the hardware
    /// (SIGTERM: it holds, enters its safe stop and publishes a last state with
    /// `SAFE_STOP`, then ends). Records how each process ended.
    fn finish(&mut self, o: &mut Outcome) {
        let ctl = self.controller.try_status();
        if !ctl.is_some_and(|s| s.success()) {
            o.reasons.push(format!("the controller did not end normally ({})", describe(ctl)));
        }
        o.processes.push(("controller".into(), describe(ctl)));
        let mon = match self.monitor.wait_timeout(Duration::from_secs(15)) {
            Some(s) => Some(s),
            None => {
                self.monitor.signal(libc::SIGINT);
                self.monitor.stop(Duration::from_secs(10)).0
            }
        };
        // 0, or 3 when its verdict fails: both mean it wrote its report.
        if !matches!(mon.and_then(|s| s.code()), Some(0) | Some(3)) {
            o.reasons.push(format!("the monitor did not end normally ({})", describe(mon)));
        }
        o.processes.retain(|(n, _)| n != "monitor");
        o.processes.push(("monitor".into(), describe(mon)));
        if !o.processes.iter().any(|(n, _)| n == self.hardware.name()) {
            // A bridge closes its Zenoh session and writes bridge.json: give it longer.
            let grace = if self.hardware.name() == "bridge" { 20 } else { 5 };
            let (st, killed) = self.hardware.stop(Duration::from_secs(grace));
            if killed || !st.is_some_and(|s| s.success()) {
                o.reasons.push(format!(
                    "the {} did not end normally when stopped ({})",
                    self.hardware.name(),
                    describe(st)
                ));
            }
            o.processes.push((self.hardware.name().to_string(), describe(st)));
        }
    }
}

/// Fold the launcher's findings into the report, draw the figures, say the verdict.
fn conclude(args: &Args, run_dir: &Path, o: &Outcome) -> Result<ExitCode> {
    let missing: Vec<String> = ["controller.json", "hardware.json"]
        .iter()
        .filter(|f| !run_dir.join(f).is_file())
        .map(|f| format!("{f} was not written (its process's log says why)"))
        .collect();
    let report = match monitor::report::amend(run_dir, &o.reasons, &o.processes, &missing) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("rtbot run: no report: {e}");
            for r in &o.reasons {
                eprintln!("rtbot run: {r}");
            }
            println!("rtbot run: verdict FAIL: the run has no report; see the logs in {}", run_dir.display());
            return Ok(ExitCode::from(1));
        }
    };
    if args.remote_hardware.is_some()
        && let Err(e) = crate::cmd::remote::network_share(run_dir)
    {
        eprintln!("rtbot run: the network's share of the round trip not added to the report: {e:#}");
    }
    if !args.no_figures {
        match crate::figures::run_figures(run_dir) {
            Ok(files) => println!("rtbot run: {} figures", files.len()),
            Err(e) => eprintln!("rtbot run: figures not drawn: {e:#}"),
        }
    }
    println!("rtbot run: report {}", monitor::report::report_path(run_dir).display());
    if !report.recording.complete {
        println!("rtbot run: the recording is incomplete: {}", report.recording.problems.join("; "));
    }
    println!(
        "rtbot run: verdict {}{}",
        report.verdict.as_str().to_uppercase(),
        monitor::node::reasons_text(&report.verdict_reasons)
    );
    Ok(if report.verdict == monitor::Verdict::Pass { ExitCode::SUCCESS } else { ExitCode::from(3) })
}

/// The bridge to a remote hardware side, in the place of the hardware side (its log is
/// the hardware's).
fn spawn_bridge(plan: &Plan, endpoint: &str, args: &Args, run_dir: &Path, out: &Output) -> Result<ChildProc> {
    let mut cmd = std::process::Command::new(&plan.exe);
    cmd.args(["bridge", "--role", "controller", "--connect", endpoint, "--prefix", &plan.prefix]);
    cmd.arg("--scenario").arg(&plan.scenario).arg("--tls-dir").arg(&args.tls_dir).arg("--run-dir").arg(run_dir);
    if let Some(n) = &args.name {
        cmd.args(["--name", n]);
    }
    if args.zenoh_one_worker {
        cmd.arg("--zenoh-one-worker");
    }
    if args.zenoh_runtimes {
        cmd.arg("--zenoh-runtimes");
    }
    ChildProc::spawn("bridge", cmd, out).context("starting the bridge to the remote hardware side")
}

/// The first line of the log at `path`, once it is written in full (with its newline).
fn complete_first_line(path: &Path) -> Option<String> {
    let text = std::fs::read(path).ok()?;
    let end = text.iter().position(|&b| b == b'\n')?;
    Some(String::from_utf8_lossy(&text[..end]).into_owned())
}

fn first_line(path: &Path, timeout: Duration) -> Option<String> {
    let t0 = Instant::now();
    while t0.elapsed() < timeout {
        if let Some(l) = complete_first_line(path) {
            return Some(l);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    None
}

/// The lines of the hardware side's and the controller's logs from line `skip` on (the
/// first was printed at the start without the live view).
fn print_logs(run_dir: &Path, skip: usize) {
    for r in [Role::Hardware, Role::Controller] {
        if let Ok(text) = std::fs::read_to_string(run_dir.join(r.log_name())) {
            for l in text.lines().skip(skip) {
                println!("{l}");
            }
        }
    }
}

/// The core the monitor is pinned to: the first of this machine's cores that the loop
/// (`--cpus`) does not use; none (not pinned) when the loop has them all. So that
/// `--cpus 1,1` on a 2-core machine keeps the monitor, its files and its live server
/// off the loop's core.
fn monitor_core(loop_cpus: &[usize]) -> Option<usize> {
    let n = std::thread::available_parallelism().map_or(1, |n| n.get());
    (0..n).find(|k| !loop_cpus.contains(k))
}

#[cfg(test)]
mod tests {
    use super::monitor_core;

    #[test]
    fn the_monitor_gets_the_first_core_the_loop_leaves_free_and_none_when_it_has_all() {
        let n = std::thread::available_parallelism().map_or(1, |n| n.get());
        let all: Vec<usize> = (0..n).collect();
        assert_eq!(monitor_core(&all), None, "the loop has every core");
        if n >= 2 {
            assert_eq!(monitor_core(&[n - 1, n - 1]), Some(0), "--cpus {0},{0}", n - 1);
            assert_eq!(monitor_core(&[0, 0]), Some(1));
        }
    }
}
