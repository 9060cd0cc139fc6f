//! The monitor process as a lifecycle ([`MonitorNode`]: configure, activate, drain,
//! deactivate): subscribe, aggregate, record, show, report.

mod args;
mod partial;

pub use args::MonitorArgs;

use crate::aggregate::{Aggregator, LatencyKind, StreamKind};
use crate::check::checker_for_chain;
use crate::peers::Peers;
use crate::report::{self, MachineInfo, Report, RunMeta, Verdict};
use crate::sinks::{CsvSink, HlogSink, Sinks};
use crate::verdict::VerdictRules;
use crate::view::logs::Logs;
use crate::view::{LiveInfo, Screen, Tui, ViewMode, status_line};
use anyhow::{Context, Result, bail};
use contract::names::Prefix;
use contract::ports::{Ipc, MONITOR_BUFFER, Svc, drain_from};
use contract::scenario::Scenario;
use contract::wire::{CommandSample, OperatorSample, ProcessInfo, Reject, StateSample, TelemetrySample};
use iceoryx2::port::subscriber::Subscriber;
use partial::PartialReport;
use rtsys::clock::now_ns;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, SystemTime};

/// Exit code of `run` when `--exit-code-from-verdict` is given and the verdict fails.
pub const EXIT_VERDICT_FAILED: u8 = 3;

/// How long the monitor keeps draining after the controller's FINAL telemetry, so the
/// last states and commands make it into the report (ms).
pub const FINAL_LINGER_MS: u64 = 300;

/// Rows of `samples.csv` / `states.csv` reach the file at least this often (ns).
const CSV_FLUSH_NS: u64 = 250_000_000;

const SECOND_NS: u64 = 1_000_000_000;

/// Run the monitor until the controller's FINAL telemetry (plus a short linger), the
/// `--duration`, or SIGINT/SIGTERM; then write the report into the run folder.
///
/// Returns exit code 0, or [`EXIT_VERDICT_FAILED`] with `--exit-code-from-verdict` when
/// the verdict fails.
pub fn run(args: MonitorArgs) -> Result<ExitCode> {
    let mut node = MonitorNode::configure(args)?;
    node.activate()?;
    let stop_reason = loop {
        if let Some(reason) = node.drain() {
            break reason;
        }
        std::thread::sleep(node.poll);
    };
    node.deactivate(&stop_reason)
}

/// The subscriptions.
struct Subscribers {
    telemetry: Subscriber<Svc, TelemetrySample, ()>,
    states: Subscriber<Svc, StateSample, ()>,
    commands: Subscriber<Svc, CommandSample, ()>,
    operator: Subscriber<Svc, OperatorSample, ()>,
}

/// When the periodic duties are due (ns, CLOCK_MONOTONIC).
#[derive(Default)]
struct Timers {
    start_ns: u64,
    interval_start_ns: u64,
    next_draw_ns: u64,
    next_flush_ns: u64,
    last_ticks: u64,
    final_at_ns: Option<u64>,
    /// A frame was drawn after the FINAL telemetry (its figures are the report's).
    final_drawn: bool,
    signal_at_ns: Option<u64>,
    deadline_ns: Option<u64>,
}

/// The monitor process; see the module docs.
pub struct MonitorNode {
    args: MonitorArgs,
    scenario: Scenario,
    machine: MachineInfo,
    process: ProcessInfo,
    run_dir: PathBuf,
    view: ViewMode,
    poll: Duration,
    agg: Aggregator,
    peers: Peers,
    ipc: Option<(Ipc, Subscribers)>,
    sinks: Sinks,
    tui: Option<Tui>,
    /// What the live view shows (with the view only).
    screen: Option<Screen>,
    partial: PartialReport,
    /// Operator requests seen.
    operators: report::OperatorLog,
    timers: Timers,
    live: LiveInfo,
    start_wall: SystemTime,
}

impl MonitorNode {
    /// Check the options, load the scenario, make (or check) the run folder.
    pub fn configure(args: MonitorArgs) -> Result<MonitorNode> {
        check_options(&args)?;
        let scenario = Scenario::load(&args.scenario).context("cannot load the scenario")?;
        Prefix::new(&args.prefix)?;
        let check = checker_for_chain(scenario.robot.chain.clone(), args.ignore_joint_limits)
            .with_context(|| format!("cannot check samples for the robot of {}", args.scenario.display()))?;
        let mut agg = Aggregator::new(check)?;
        agg.count_force_after(scenario.wrench_ramp_s);
        let run_dir = match &args.run_dir {
            Some(d) => {
                std::fs::create_dir_all(d).with_context(|| format!("cannot create the run folder {}", d.display()))?;
                report::ensure_no_report(d)?;
                d.clone()
            }
            None => rtsys::rundir::new_run_dir(Path::new("runs"), "run")?,
        };
        let (cpu, cores, kernel) = rtsys::setup::machine_description();
        let live =
            LiveInfo { run_dir: run_dir.display().to_string(), prefix: args.prefix.clone(), ..Default::default() };
        Ok(MonitorNode {
            view: args.view.resolve(),
            poll: Duration::from_millis(args.poll_ms),
            machine: MachineInfo { cpu, cores, kernel },
            process: ProcessInfo::default(),
            agg,
            peers: Peers::default(),
            ipc: None,
            sinks: Sinks::default(),
            tui: None,
            screen: None,
            partial: PartialReport::default(),
            operators: report::OperatorLog::default(),
            timers: Timers::default(),
            live,
            start_wall: SystemTime::now(),
            run_dir,
            scenario,
            args,
        })
    }

    /// Lock memory (before subscribing, so that the shared memory mapped is resident at
    /// once), subscribe, open the files, write the first partial report, start the view.
    pub fn activate(&mut self) -> Result<()> {
        println!("monitor: run folder {}", self.run_dir.display());
        // Pinning and locked memory, never real-time priority.
        let g = rtsys::setup::apply(&rtsys::setup::RtRequest {
            core: self.args.cpu,
            lock_memory: !self.args.no_lock_memory,
            ..Default::default()
        });
        self.process = ProcessInfo {
            pid: std::process::id(),
            core: g.core.map_or(-1, |c| c as i32),
            memory_locked: u32::from(g.memory_locked),
            ..Default::default()
        };
        if !g.refused.is_empty() {
            eprintln!("monitor: {}", g.refused.join("; "));
        }
        rtsys::signals::install();
        let prefix = Prefix::new(&self.args.prefix)?;
        let ipc = Ipc::new(&prefix, "monitor").context("cannot start the monitor's iceoryx2 node")?;
        let subs = Subscribers {
            telemetry: ipc.telemetry_subscriber(MONITOR_BUFFER).context("cannot subscribe to telemetry")?,
            states: ipc.state_subscriber(MONITOR_BUFFER).context("cannot subscribe to states")?,
            commands: ipc.command_subscriber(MONITOR_BUFFER).context("cannot subscribe to commands")?,
            operator: ipc.operator_subscriber().context("cannot subscribe to operator requests")?,
        };
        self.ipc = Some((ipc, subs));
        self.start_wall = SystemTime::now();
        self.open_sinks()?;
        let now = now_ns();
        self.timers = Timers {
            start_ns: now,
            interval_start_ns: now,
            next_draw_ns: now,
            next_flush_ns: now + CSV_FLUSH_NS,
            deadline_ns: self.args.duration.map(|d| now.saturating_add((d * 1e9) as u64)),
            ..Default::default()
        };
        self.partial.prewarm(&Report::build(&self.agg, &self.meta(String::new(), 0)));
        // The final files: report.json and report.md at worst, the .hgrm files.
        if !partial::reserve(&self.run_dir, self.partial.worst + 64 * 1024) {
            eprintln!("monitor: cannot keep disk space for the final files; the report may not fit on a full disk");
        }
        self.write_partial(now);
        if self.view == ViewMode::Tui {
            let rep = Report::build(&self.agg, &self.meta(String::new(), 0));
            self.screen = Some(Screen::new(rep, Logs::of_run_dir(&self.run_dir)));
            let log = self.run_dir.join(crate::view::tui::LOG_NAME);
            self.tui = Some(Tui::start(&log).context("cannot start the live view")?);
        }
        Ok(())
    }

    fn open_sinks(&mut self) -> Result<()> {
        for k in LatencyKind::ALL {
            self.sinks.push(Box::new(HlogSink::create(&self.run_dir, k, self.start_wall)?));
        }
        self.open_mcap()?;
        if !self.args.no_samples {
            let (n, limit) = (self.agg.check().joints(), (self.args.max_csv_mb * 1e6) as u64);
            self.sinks.push(Box::new(CsvSink::create(&self.run_dir, "samples.csv", n, false, limit)?));
            self.sinks.push(Box::new(CsvSink::create(&self.run_dir, "states.csv", n, true, limit)?));
        }
        Ok(())
    }

    /// `run.mcap` (unless `--no-mcap`) and the live server (with `--foxglove`).
    fn open_mcap(&mut self) -> Result<()> {
        use crate::mcap::{ClockMap, McapSink, Setup, frames};
        let live = self.args.foxglove.as_deref().map(|a| (a, self.args.foxglove_hz));
        if self.args.no_mcap && live.is_none() {
            return Ok(());
        }
        let sc = &self.scenario;
        let frames = frames::Frames::new(&sc.robot).context("cannot place the robot's frames for run.mcap")?;
        let description = frames::robot_description(&sc.robot, &sc.robot_path);
        if let Err(e) = &description {
            eprintln!("monitor: run.mcap has no robot description: {e}");
        }
        let run = [
            ("scenario", sc.path.display().to_string()),
            ("scenario_name", sc.name.clone()),
            ("robot", sc.robot.chain.name.clone()),
            ("robot_file", sc.robot_path.display().to_string()),
            ("joints", sc.robot.chain.joints.len().to_string()),
            ("prefix", self.args.prefix.clone()),
            ("rate_hz", self.args.rate.unwrap_or(sc.rate_hz).to_string()),
        ];
        let run = run.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
        let setup = Setup { frames, description, clock: ClockMap::now(), run };
        let file = (!self.args.no_mcap).then(|| self.run_dir.join(crate::mcap::FILE_NAME));
        let sink = McapSink::start(file.as_deref(), live, setup).map_err(anyhow::Error::msg)?;
        if let Some((a, hz)) = live {
            println!("monitor: serving the run live for Foxglove on ws://{a} (at most {hz} Hz per stream)");
        }
        self.sinks.push(Box::new(sink));
        Ok(())
    }

    /// One pass: drain every subscription, then the periodic duties (flush, one-second
    /// interval, partial report, view). Returns why to stop, when it is time to.
    pub fn drain(&mut self) -> Option<String> {
        self.drain_all();
        let now = now_ns();
        if now >= self.timers.next_flush_ns {
            // At most a quarter second of rows only in memory.
            self.sinks.flush();
            self.timers.next_flush_ns = now + CSV_FLUSH_NS;
        }
        if now >= self.timers.interval_start_ns + SECOND_NS {
            self.end_interval(now);
        }
        self.draw(now);
        self.stop_reason(now)
    }

    fn drain_all(&mut self) {
        self.drain_subscriptions();
        self.drain_operator();
        for line in self.peers.take_notices() {
            self.say(&line);
        }
    }

    /// A line for the person watching: printed (while the live view owns the terminal,
    /// stdout is `monitor.log`, shown in the view's log pane and printed at its end).
    fn say(&mut self, line: &str) {
        println!("{line}");
    }

    fn drain_subscriptions(&mut self) {
        let Some((ipc, subs)) = &self.ipc else { return };
        let (agg, peers, sinks) = (&mut self.agg, &mut self.peers, &mut self.sinks);
        let now = now_ns();
        // Publish times from the future of this clock are refused, unless they come from
        // machines with other clocks.
        if !self.args.other_clocks {
            agg.set_clock(now);
        }
        drain_from(&subs.telemetry, |origin, s| {
            hand_over(agg, peers, ipc, StreamKind::Telemetry, origin, now);
            let r = peers.judge(ipc, StreamKind::Telemetry, origin, now, || agg.on_telemetry_from(origin, s));
            match r {
                Err(Reject::IgnoredSender { bad_in_a_row }) => {
                    agg.ignored(StreamKind::Telemetry, origin, &s.header, bad_in_a_row);
                }
                Ok(()) => sinks.each(|k| k.telemetry(s)),
                Err(_) => {}
            }
        });
        drain_from(&subs.states, |origin, s| {
            hand_over(agg, peers, ipc, StreamKind::State, origin, now);
            let r = peers.judge(ipc, StreamKind::State, origin, now, || agg.on_state_from(origin, s));
            match r {
                Err(Reject::IgnoredSender { bad_in_a_row }) => {
                    agg.ignored(StreamKind::State, origin, &s.header, bad_in_a_row);
                }
                Ok(()) => {
                    let t0 = agg.t0_ns().unwrap_or(s.header.publish_time_ns);
                    sinks.each(|k| k.state(s, t0));
                }
                Err(_) => {}
            }
        });
        drain_from(&subs.commands, |origin, s| {
            hand_over(agg, peers, ipc, StreamKind::Command, origin, now);
            match peers.judge(ipc, StreamKind::Command, origin, now, || agg.on_command_from(origin, s)) {
                Err(Reject::IgnoredSender { bad_in_a_row }) => {
                    agg.ignored(StreamKind::Command, origin, &s.header, bad_in_a_row);
                }
                Ok(()) => sinks.each(|k| k.command(s)),
                Err(_) => {}
            }
        });
    }

    /// Operator requests: each one logged with its sender (node, pid) and time.
    fn drain_operator(&mut self) {
        let Some((ipc, subs)) = &self.ipc else { return };
        let mut seen = Vec::new();
        drain_from(&subs.operator, |origin, o| seen.push((origin, *o)));
        let mut lines = Vec::new();
        for (origin, o) in seen {
            let who = ipc.describe_publisher::<OperatorSample>(&ipc.prefix.operator(), origin);
            let valid = o.header.check(contract::wire::kind::OPERATOR, &self.agg.check().expect()).is_ok();
            let t0 = self.agg.t0_ns().unwrap_or(o.header.publish_time_ns);
            let note = report::OperatorNote {
                time_s: o.header.publish_time_ns.saturating_sub(t0) as f64 * 1e-9,
                request: contract::wire::operator_request::name(o.request).into(),
                node: who.node_name.clone(),
                pid: who.pid,
                valid,
            };
            lines.push(format!(
                "monitor: operator request `{}` from {who}{}",
                note.request,
                if valid { "" } else { " (invalid)" }
            ));
            let sender = who.to_string();
            self.sinks.each(|k| k.operator(&o, &sender, valid));
            self.operators.push(note);
        }
        for l in lines {
            self.say(&l);
        }
    }

    /// The end of a one-second interval: interval histograms to the `.hlog` files, the
    /// partial report, the tick rate, the status line.
    fn end_interval(&mut self, now: u64) {
        if let Some(s) = &mut self.screen {
            s.history.on_interval(&self.agg);
        }
        let length = self.close_interval(now);
        self.write_partial(now);
        let t = &mut self.timers;
        let ticks = self.agg.ticks();
        self.live.tick_rate_hz = ticks.saturating_sub(t.last_ticks) as f64 / (length as f64 * 1e-9);
        t.last_ticks = ticks;
        self.live.elapsed_s = (now - t.start_ns) as f64 * 1e-9;
        if self.view == ViewMode::Line {
            println!("{}", status_line(&self.agg, &self.live));
        }
    }

    /// Write the interval histograms (offset and length from the run's start), flush,
    /// start a new interval. Returns its length (ns).
    fn close_interval(&mut self, now: u64) -> u64 {
        let t = &mut self.timers;
        let (offset, length) = (t.interval_start_ns - t.start_ns, now - t.interval_start_ns);
        t.interval_start_ns = now;
        let agg = &self.agg;
        self.sinks.each(|k| k.interval(agg, Duration::from_nanos(offset), Duration::from_nanos(length)));
        self.sinks.flush();
        self.agg.reset_interval();
        length
    }

    /// The run's very last frame, from everything drained (what the report is built
    /// from), shown for [`FINAL_LINGER_MS`] before the terminal is given back: samples
    /// that arrived during the linger after the FINAL frame are in it too.
    fn draw_last(&mut self, now: u64) {
        if self.tui.is_none() || !self.agg.final_seen() {
            return;
        }
        self.timers.final_drawn = false;
        self.draw(now);
        std::thread::sleep(Duration::from_millis(FINAL_LINGER_MS));
    }

    fn draw(&mut self, now: u64) {
        // The run's last frame, its figures final, as soon as the FINAL telemetry is in.
        let last = self.agg.final_seen() && !self.timers.final_drawn;
        if self.tui.is_none() || (now < self.timers.next_draw_ns && !last) {
            return;
        }
        self.timers.final_drawn = self.agg.final_seen();
        let elapsed = now - self.timers.start_ns;
        self.live.elapsed_s = elapsed as f64 * 1e-9;
        // The figures of the report as it stands, and the verdict so far.
        let rep = Report::build(&self.agg, &self.meta(partial::reason(elapsed), elapsed));
        let rules = self.rules();
        let so_far = crate::verdict::judge_so_far(&self.agg, &rules, rep.rate_hz);
        self.live.deadline_ns =
            if rep.rate_hz > 0.0 { (self.scenario.controller.deadline_periods * 1e9 / rep.rate_hz) as u64 } else { 0 };
        if let (Some(t), Some(s)) = (&mut self.tui, &mut self.screen) {
            s.rules = Some(rules);
            s.update(&self.agg, rep, so_far, &self.live);
            if let Err(e) = t.draw(s) {
                self.tui = None;
                eprintln!("monitor: live view failed ({e}); continuing without it");
            }
        }
        self.timers.next_draw_ns = now + SECOND_NS / crate::view::screen::PLOT_HZ as u64;
    }

    fn stop_reason(&mut self, now: u64) -> Option<String> {
        if rtsys::signals::stop_requested() {
            // Ctrl-C reaches the whole process group: the controller, also signalled,
            // sends its closing sample at once. Wait for it (up to a second) while
            // telemetry was flowing, so that the report says how the run ended.
            let since = *self.timers.signal_at_ns.get_or_insert(now);
            let flowing = self.agg.last_telemetry().is_some_and(|t| t.header.publish_time_ns + SECOND_NS / 10 >= since);
            if !self.agg.final_seen() && flowing && now < since + SECOND_NS {
                return None;
            }
            return Some("the monitor received SIGINT or SIGTERM".into());
        }
        if self.timers.deadline_ns.is_some_and(|d| now >= d) {
            return Some(format!("the monitor's --duration of {} s elapsed", self.args.duration.unwrap_or(0.0)));
        }
        if self.agg.final_seen() {
            let at = *self.timers.final_at_ns.get_or_insert(now);
            if now >= at + FINAL_LINGER_MS * 1_000_000 {
                return Some("the controller sent its FINAL telemetry".into());
            }
        }
        None
    }

    /// The report's context: the run's settings, the machine, why it stopped.
    fn meta(&self, stop_reason: String, elapsed_ns: u64) -> RunMeta {
        RunMeta {
            rate_hz: self.args.rate,
            scenario_rate_hz: self.scenario.rate_hz,
            scenario_name: self.scenario.name.clone(),
            scenario_path: self.args.scenario.display().to_string(),
            prefix: self.args.prefix.clone(),
            clock: self.args.clock.clone(),
            machine: self.machine.clone(),
            monitor_process: self.process,
            stop_reason: Some(stop_reason),
            monitor_elapsed_s: elapsed_ns as f64 * 1e-9,
            max_miss_fraction: self.rules().max_miss_fraction,
            rules: Some(self.rules()),
        }
    }

    /// The verdict's rules: the scenario's `[verdict]`, `--max-miss-fraction` over its
    /// `max_miss_fraction`, the commanded contact force.
    fn rules(&self) -> VerdictRules {
        let sc = &self.scenario;
        let f = sc.wrench;
        let force = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        VerdictRules {
            settings: sc.verdict,
            max_miss_fraction: self
                .args
                .max_miss_fraction
                .or(sc.verdict.max_miss_fraction)
                .unwrap_or(report::DEFAULT_MAX_MISS_FRACTION),
            commanded_force_n: if sc.wall.enabled { force } else { 0.0 },
            faults_expected: self.args.faults_expected,
        }
    }

    /// The report so far, for a crash of the monitor or of the machine.
    fn write_partial(&mut self, now: u64) {
        let elapsed = now - self.timers.start_ns;
        let why = partial::reason(elapsed);
        let mut rep = Report::build(&self.agg, &self.meta(why.clone(), elapsed));
        rep.incomplete = true;
        rep.incomplete_reason = Some(why);
        self.operators.fill(&mut rep);
        if let Some((ipc, _)) = &self.ipc {
            rep.safety.bad_senders = self.peers.reports(ipc);
        }
        self.partial.write(&self.run_dir, &rep);
    }

    /// The last drain, the files closed, the final report written (the partial one
    /// removed), one summary line.
    pub fn deactivate(mut self, stop_reason: &str) -> Result<ExitCode> {
        self.drain_all();
        let end = now_ns();
        self.close_interval(end);
        self.draw_last(end);
        self.tui = None;
        self.sinks.close();
        let reason = match self.sinks.failures.first() {
            Some(e) => format!("{stop_reason} (recording failed: {e})"),
            None => stop_reason.to_string(),
        };
        let mut rep = Report::build(&self.agg, &self.meta(reason, end - self.timers.start_ns));
        if let Some((ipc, _)) = &self.ipc {
            rep.safety.bad_senders = self.peers.reports(ipc);
        }
        rep.recording.problems = self.sinks.failures.clone();
        self.operators.fill(&mut rep);
        let _ = std::fs::remove_file(partial::reserve_path(&self.run_dir));
        rep.recording.complete = rep.recording.problems.is_empty();
        let written = report::write_report(&self.run_dir, &rep, &self.agg)
            .with_context(|| format!("cannot write the report into {}", self.run_dir.display()))?;
        let _ = std::fs::remove_file(report::partial_report_path(&self.run_dir));
        let expected = LatencyKind::ALL.len() + 2;
        if written.len() < expected {
            eprintln!(
                "monitor: {} of {expected} final files could not be written (report.json lists them)",
                expected - written.len()
            );
        }
        print_summary(stop_reason, &rep, &self.run_dir);
        if self.args.exit_code_from_verdict && rep.verdict == Verdict::Fail {
            return Ok(ExitCode::from(EXIT_VERDICT_FAILED));
        }
        Ok(ExitCode::SUCCESS)
    }
}

/// A sample of `origin` on `stream`, which another publisher owns: if that owner is gone
/// (a restarted controller or hardware side, however fast it started), `origin` may take
/// the stream over rather than be refused as a second publisher.
fn hand_over(agg: &mut Aggregator, peers: &mut Peers, ipc: &Ipc, stream: StreamKind, origin: u128, now: u64) {
    if let Some(owner) = agg.owner(stream)
        && owner != origin
        && peers.owner_gone(ipc, stream, owner, now)
    {
        agg.owner_gone(stream);
    }
}

fn print_summary(stop_reason: &str, rep: &Report, run_dir: &Path) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(
        out,
        "monitor: {} - {} deadline misses in {} ticks (allowed fraction {}), wake p99 {:.1} us, command delivery p50 {:.1} us; monitor missed {}, rejected {}{}",
        stop_reason,
        rep.deadline_misses,
        rep.ticks,
        rep.max_miss_fraction,
        rep.latency.wake.p99_ns as f64 / 1e3,
        rep.latency.command_delivery.p50_ns as f64 / 1e3,
        rep.safety.monitor_missed,
        rep.safety.rejected_samples,
        if rep.incomplete { " (incomplete)" } else { "" }
    );
    let _ = writeln!(out, "monitor: report {}", report::report_path(run_dir).display());
    let _ =
        writeln!(out, "monitor: verdict {}{}", rep.verdict.as_str().to_uppercase(), reasons_text(&rep.verdict_reasons));
}

/// `: reason; reason` (empty for none).
pub fn reasons_text(reasons: &[String]) -> String {
    if reasons.is_empty() { String::new() } else { format!(": {}", reasons.join("; ")) }
}

fn check_options(args: &MonitorArgs) -> Result<()> {
    if let Some(d) = args.duration
        && !(d.is_finite() && d > 0.0)
    {
        bail!("--duration must be a positive number of seconds, got {d}");
    }
    if let Some(r) = args.rate
        && !(r.is_finite() && r > 0.0)
    {
        bail!("--rate must be a positive number of Hz, got {r}");
    }
    if !(1..=100).contains(&args.poll_ms) {
        bail!("--poll-ms must be in 1..=100, got {}", args.poll_ms);
    }
    if !(args.max_csv_mb.is_finite() && args.max_csv_mb > 0.0) {
        bail!("--max-csv-mb must be a positive number of MB, got {}", args.max_csv_mb);
    }
    crate::mcap::live::check_rate(args.foxglove_hz).map_err(anyhow::Error::msg)?;
    Ok(())
}
