//! The monitor process: subscribe, aggregate, record, show, report.

use crate::aggregate::{Aggregator, LatencyKind, StreamKind};
use crate::check::checker_for_chain;
use crate::hdr::IntervalLog;
use crate::peers::Peers;
use crate::record::CsvRecorder;
use crate::report::{self, DEFAULT_MAX_MISS_FRACTION, MachineInfo, Report, RunMeta, Verdict, create_new};
use crate::view::{LiveInfo, Tui, ViewMode, status_line};
use anyhow::{Context, Result, bail};
use contract::names::Prefix;
use contract::ports::{Ipc, MONITOR_BUFFER, drain_from};
use contract::scenario::Scenario;
use contract::wire::{ProcessInfo, Reject};
use rtsys::clock::now_ns;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, SystemTime};

/// Exit code of `run` when `--exit-code-from-verdict` is given and the verdict fails.
pub const EXIT_VERDICT_FAILED: u8 = 3;

/// How long the monitor keeps draining after the controller's FINAL telemetry, so the
/// last states and commands make it into the report (ms).
pub const FINAL_LINGER_MS: u64 = 300;

/// Options of the monitor (`rtbot monitor`, or the `monitor` binary).
#[derive(Clone, Debug, PartialEq, clap::Args)]
pub struct MonitorArgs {
    /// Scenario file (the robot model used to validate samples, the default rate).
    #[arg(long, default_value = "config/scenarios/default.toml")]
    pub scenario: PathBuf,
    /// Run prefix: the services `rtbot/<prefix>/...` to subscribe to.
    #[arg(long, default_value = "default")]
    pub prefix: String,
    /// Run folder for the report and recordings; default: a new `runs/<YYYYmmdd-HHMMSS>-run/`.
    /// A folder that already holds a report.json is refused.
    #[arg(long)]
    pub run_dir: Option<PathBuf>,
    /// Stop after this many seconds (default: at the controller's FINAL telemetry or a signal).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Tick rate for the report (Hz); default: the controller's telemetry, else the scenario.
    #[arg(long)]
    pub rate: Option<f64>,
    /// Clock mode of the run (`controller` or `hardware`); only recorded in the report.
    #[arg(long)]
    pub clock: Option<String>,
    /// Live view: `auto` (screen on a terminal, else a line per second), `tui`, `line`, `none`.
    #[arg(long, value_enum, default_value_t = ViewMode::Auto)]
    pub view: ViewMode,
    /// The verdict passes iff deadline_misses <= F * ticks (and ticks > 0). The default
    /// 0.005 tolerates the multi-ms stalls a shared VM has in every configuration (its
    /// own cyclictest floor misses a period 0.1-0.2 % of the time); 0 is the hard check.
    #[arg(long, default_value_t = DEFAULT_MAX_MISS_FRACTION, value_parser = parse_fraction)]
    pub max_miss_fraction: f64,
    /// Exit with code 3 when the verdict fails.
    #[arg(long)]
    pub exit_code_from_verdict: bool,
    /// Pin the monitor to this core (default: not pinned). It always runs at normal priority.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// The run was started with the joint position limits lifted (as the controller's and
    /// simulator's option of the same name): accept positions beyond them (samples are
    /// still checked for finiteness, speed and torque).
    #[arg(long)]
    pub ignore_joint_limits: bool,
    /// Do not record samples.csv and states.csv.
    #[arg(long)]
    pub no_samples: bool,
    /// Sleep between drains (ms, 1..=100).
    #[arg(long, default_value_t = 10)]
    pub poll_ms: u64,
    /// Do not lock the monitor's memory. By default it calls mlockall (current and
    /// future pages) before it subscribes, so that every page it maps is resident from
    /// the start: its drain loop takes no page faults on the peers' shared memory, and
    /// its resident size does not creep up in a soak as histogram buckets and sample
    /// slots are first touched (docs/reliability.md has what remains). Only with CAP_IPC_LOCK (root) or an
    /// unlimited RLIMIT_MEMLOCK (a finite limit could make a later mapping fail);
    /// otherwise, or on a refusal, it says so and runs unlocked.
    #[arg(long)]
    pub no_lock_memory: bool,
}

impl Default for MonitorArgs {
    fn default() -> Self {
        MonitorArgs {
            scenario: PathBuf::from("config/scenarios/default.toml"),
            prefix: "default".into(),
            run_dir: None,
            duration: None,
            rate: None,
            clock: None,
            view: ViewMode::Auto,
            max_miss_fraction: DEFAULT_MAX_MISS_FRACTION,
            exit_code_from_verdict: false,
            cpu: None,
            ignore_joint_limits: false,
            no_samples: false,
            poll_ms: 10,
            no_lock_memory: false,
        }
    }
}

fn parse_fraction(s: &str) -> Result<f64, String> {
    let f: f64 = s.parse().map_err(|e| format!("`{s}` is not a number: {e}"))?;
    if f.is_finite() && (0.0..=1.0).contains(&f) { Ok(f) } else { Err(format!("must be in [0, 1], got {f}")) }
}

/// UTC time as `YYYYmmdd-HHMMSS` (as the launcher names run folders).
fn timestamp() -> String {
    // SAFETY: time and gmtime_r with valid pointers; tm is plain data.
    unsafe {
        let t = libc::time(std::ptr::null_mut());
        let mut tm: libc::tm = std::mem::zeroed();
        if libc::gmtime_r(&t, &mut tm).is_null() {
            return format!("{t}");
        }
        format!(
            "{:04}{:02}{:02}-{:02}{:02}{:02}",
            tm.tm_year + 1900,
            tm.tm_mon + 1,
            tm.tm_mday,
            tm.tm_hour,
            tm.tm_min,
            tm.tm_sec
        )
    }
}

/// Rows of `samples.csv` / `states.csv` reach the file at least this often (ns).
const CSV_FLUSH_NS: u64 = 250_000_000;

/// The report's context: the run's settings, the machine, why it stopped.
fn run_meta(
    args: &MonitorArgs,
    scenario: &Scenario,
    machine: &MachineInfo,
    monitor_process: ProcessInfo,
    stop_reason: String,
    elapsed_ns: u64,
) -> RunMeta {
    RunMeta {
        rate_hz: args.rate,
        scenario_rate_hz: scenario.rate_hz,
        scenario_name: scenario.name.clone(),
        scenario_path: args.scenario.display().to_string(),
        prefix: args.prefix.clone(),
        clock: args.clock.clone(),
        machine: machine.clone(),
        monitor_process,
        stop_reason: Some(stop_reason),
        monitor_elapsed_s: elapsed_ns as f64 * 1e-9,
        max_miss_fraction: args.max_miss_fraction,
    }
}

fn stop_reason_text(stop_reason: &str, files: &Files) -> String {
    match &files.write_error {
        Some(e) => format!("{stop_reason} (recording failed: {e})"),
        None => stop_reason.to_string(),
    }
}

/// Create a new `<root>/<YYYYmmdd-HHMMSS>-run/` (with `-2`, `-3`, ... if taken).
pub fn new_run_dir(root: &Path) -> Result<PathBuf> {
    std::fs::create_dir_all(root).with_context(|| format!("cannot create {}", root.display()))?;
    let stamp = timestamp();
    for i in 1..1000 {
        let name = if i == 1 { format!("{stamp}-run") } else { format!("{stamp}-run-{i}") };
        let dir = root.join(name);
        match std::fs::create_dir(&dir) {
            Ok(()) => return Ok(dir),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e).with_context(|| format!("cannot create {}", dir.display())),
        }
    }
    bail!("cannot find a free run folder name under {}", root.display())
}

struct Files {
    hlogs: Vec<(LatencyKind, PathBuf, IntervalLog<BufWriter<File>>)>,
    samples: Option<(PathBuf, CsvRecorder<BufWriter<File>>)>,
    states: Option<(PathBuf, CsvRecorder<BufWriter<File>>)>,
    write_error: Option<String>,
}

impl Files {
    fn open(dir: &Path, n: usize, record: bool, start: SystemTime) -> Result<Files> {
        let mut hlogs = Vec::new();
        for k in LatencyKind::ALL {
            let p = dir.join(format!("{}.hlog", k.name()));
            let f = create_new(&p)?;
            let comment = format!("[{}: {} (rtbot monitor)]", k.name(), k.description());
            let mut log = IntervalLog::new(BufWriter::new(f), start, &comment);
            log.begin().with_context(|| format!("cannot write {}", p.display()))?;
            hlogs.push((k, p, log));
        }
        let csv = |name: &str, states: bool| -> Result<(PathBuf, CsvRecorder<BufWriter<File>>)> {
            let p = dir.join(name);
            let w = BufWriter::with_capacity(1 << 16, create_new(&p)?);
            let r = if states { CsvRecorder::states(w, n) } else { CsvRecorder::samples(w, n) };
            Ok((p.clone(), r.with_context(|| format!("cannot write {}", p.display()))?))
        };
        let (samples, states) =
            if record { (Some(csv("samples.csv", false)?), Some(csv("states.csv", true)?)) } else { (None, None) };
        Ok(Files { hlogs, samples, states, write_error: None })
    }

    fn failed(&mut self, what: String) {
        if self.write_error.is_none() {
            eprintln!("monitor: {what}; recording of samples stops (the report is still written)");
            self.write_error = Some(what);
        }
        self.samples = None;
        self.states = None;
    }

    /// Write the current interval histograms (offset/length from the run start) and flush.
    fn end_interval(&mut self, agg: &mut Aggregator, offset: Duration, length: Duration) {
        let mut err = None;
        for (k, p, log) in &mut self.hlogs {
            if let Err(e) = log.write_interval(agg.interval_histogram(*k), offset, length) {
                err = Some(format!("cannot write {}: {e}", p.display()));
            }
            if let Err(e) = log.flush() {
                err = Some(format!("cannot write {}: {e}", p.display()));
            }
        }
        agg.reset_interval();
        if let Some(e) = err {
            eprintln!("monitor: {e}");
        }
        self.flush_csv();
    }

    fn flush_csv(&mut self) {
        for slot in [&mut self.samples, &mut self.states] {
            if let Some((p, r)) = slot
                && let Err(e) = r.flush()
            {
                let msg = format!("cannot write {}: {e}", p.display());
                self.write_error.get_or_insert(msg.clone());
                eprintln!("monitor: {msg}; recording of samples stops");
                *slot = None;
            }
        }
    }
}

/// Run the monitor until the controller's FINAL telemetry (plus a short linger), the
/// `--duration`, or SIGINT/SIGTERM; then write the report into the run folder.
///
/// Returns exit code 0, or [`EXIT_VERDICT_FAILED`] with `--exit-code-from-verdict` when
/// the verdict fails.
pub fn run(args: MonitorArgs) -> Result<ExitCode> {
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
    let scenario = Scenario::load(&args.scenario).context("cannot load the scenario")?;
    let prefix = Prefix::new(&args.prefix)?;
    let check = checker_for_chain(scenario.robot.chain.clone(), args.ignore_joint_limits)
        .with_context(|| format!("cannot check samples for the robot of {}", args.scenario.display()))?;
    let n = check.joints();
    let mut agg = Aggregator::new(check)?;

    let run_dir = match &args.run_dir {
        Some(d) => {
            std::fs::create_dir_all(d).with_context(|| format!("cannot create the run folder {}", d.display()))?;
            report::ensure_no_report(d)?;
            d.clone()
        }
        None => new_run_dir(Path::new("runs"))?,
    };
    let view = args.view.resolve();
    println!("monitor: run folder {}", run_dir.display());

    // Pinning and locked memory, never real-time priority. Before the subscribers, so
    // that the shared memory they map is resident at once.
    let g = rtsys::setup::apply(&rtsys::setup::RtRequest {
        core: args.cpu,
        lock_memory: !args.no_lock_memory,
        ..Default::default()
    });
    let monitor_process = ProcessInfo {
        pid: std::process::id(),
        core: g.core.map_or(-1, |c| c as i32),
        memory_locked: u32::from(g.memory_locked),
        ..Default::default()
    };
    if !g.refused.is_empty() {
        eprintln!("monitor: {}", g.refused.join("; "));
    }
    rtsys::signals::install();

    let ipc = Ipc::new(&prefix, "monitor").context("cannot start the monitor's iceoryx2 node")?;
    let telemetry = ipc.telemetry_subscriber(MONITOR_BUFFER).context("cannot subscribe to telemetry")?;
    let states = ipc.state_subscriber(MONITOR_BUFFER).context("cannot subscribe to states")?;
    let commands = ipc.command_subscriber(MONITOR_BUFFER).context("cannot subscribe to commands")?;

    let start_wall = SystemTime::now();
    let start_ns = now_ns();
    let mut files = Files::open(&run_dir, n, !args.no_samples, start_wall)?;
    let mut tui = if view == ViewMode::Tui { Some(Tui::start().context("cannot start the live view")?) } else { None };

    let sec = 1_000_000_000u64;
    let mut interval_start = start_ns;
    let mut next_draw = start_ns;
    let mut next_flush = start_ns + CSV_FLUSH_NS;
    let (cpu, cores, kernel) = rtsys::setup::machine_description();
    let machine = MachineInfo { cpu, cores, kernel };
    let mut last_ticks = 0u64;
    let mut live =
        LiveInfo { run_dir: run_dir.display().to_string(), prefix: args.prefix.clone(), ..Default::default() };
    let mut final_at: Option<u64> = None;
    let stop_reason: String;
    let poll = Duration::from_millis(args.poll_ms);
    let deadline_ns = args.duration.map(|d| start_ns.saturating_add((d * 1e9) as u64));

    let mut peers = Peers::default();
    let drain_all = |agg: &mut Aggregator, files: &mut Files, peers: &mut Peers| {
        let mut err = None;
        let now = now_ns();
        drain_from(&telemetry, |origin, s| {
            let r = peers.judge(&ipc, StreamKind::Telemetry, origin, now, || agg.on_telemetry(s));
            if let Err(Reject::IgnoredSender { bad_in_a_row }) = r {
                agg.ignored(StreamKind::Telemetry, &s.header, bad_in_a_row);
            } else if r.is_ok()
                && let Some((p, r)) = &mut files.samples
                && let Err(e) = r.telemetry(s)
            {
                err = Some(format!("cannot write {}: {e}", p.display()));
            }
        });
        drain_from(&states, |origin, s| {
            let r = peers.judge(&ipc, StreamKind::State, origin, now, || agg.on_state(s));
            if let Err(Reject::IgnoredSender { bad_in_a_row }) = r {
                agg.ignored(StreamKind::State, &s.header, bad_in_a_row);
            } else if r.is_ok()
                && let Some((p, r)) = &mut files.states
                && let Err(e) = r.state(s, agg.t0_ns().unwrap_or(s.header.publish_time_ns))
            {
                err = Some(format!("cannot write {}: {e}", p.display()));
            }
        });
        drain_from(&commands, |origin, s| {
            if let Err(Reject::IgnoredSender { bad_in_a_row }) =
                peers.judge(&ipc, StreamKind::Command, origin, now, || agg.on_command(s))
            {
                agg.ignored(StreamKind::Command, &s.header, bad_in_a_row);
            }
        });
        if let Some(e) = err {
            files.failed(e);
        }
    };
    // The report so far, at start-up and then every second, for a crash of the monitor
    // or of the machine.
    let mut partial_failed = false;
    let mut partial_buf: Vec<u8> = Vec::new();
    {
        let meta = run_meta(&args, &scenario, &machine, monitor_process, String::new(), 0);
        if let Err(e) = report::prewarm_partial_report(Report::build(&agg, &meta), &mut partial_buf) {
            eprintln!("monitor: cannot size the partial report's buffer ({e}); recording goes on");
        }
    }
    let mut write_partial = |agg: &Aggregator, peers: &Peers, now: u64| {
        let t = (now - start_ns) as f64 * 1e-9;
        let why = format!(
            "partial report written by the running monitor {t:.1} s after it started (the verdict is of the ticks so far); report.json replaces it when the monitor finishes, so without a report.json the monitor (or the machine) stopped before the end; the recorded files hold the data up to about this point"
        );
        let meta = run_meta(&args, &scenario, &machine, monitor_process, why.clone(), now - start_ns);
        let mut rep = Report::build(agg, &meta);
        rep.incomplete = true;
        rep.incomplete_reason = Some(why);
        rep.safety.bad_senders = peers.reports(&ipc);
        if let Err(e) = report::write_partial_report(&run_dir, &rep, &mut partial_buf)
            && !partial_failed
        {
            partial_failed = true;
            eprintln!("monitor: cannot write the partial report ({e}); recording goes on");
        }
    };
    write_partial(&agg, &peers, now_ns());

    loop {
        drain_all(&mut agg, &mut files, &mut peers);
        let now = now_ns();
        if now >= next_flush {
            // At most a quarter second of rows only in memory.
            files.flush_csv();
            next_flush = now + CSV_FLUSH_NS;
        }
        if now >= interval_start + sec {
            let dt = (now - interval_start) as f64 * 1e-9;
            files.end_interval(&mut agg, Duration::from_nanos(interval_start - start_ns), Duration::from_secs_f64(dt));
            write_partial(&agg, &peers, now);
            interval_start = now;
            let ticks = agg.ticks();
            live.tick_rate_hz = ticks.saturating_sub(last_ticks) as f64 / dt;
            last_ticks = ticks;
            live.elapsed_s = (now - start_ns) as f64 * 1e-9;
            if view == ViewMode::Line {
                println!("{}", status_line(&agg, &live));
            }
        }
        if let Some(t) = &mut tui
            && now >= next_draw
        {
            live.elapsed_s = (now - start_ns) as f64 * 1e-9;
            if let Err(e) = t.draw(&agg, &live) {
                tui = None;
                eprintln!("monitor: live view failed ({e}); continuing without it");
            }
            next_draw = now + sec / 4;
        }
        if rtsys::signals::stop_requested() {
            stop_reason = "the monitor received SIGINT or SIGTERM".into();
            break;
        }
        if let Some(d) = deadline_ns
            && now >= d
        {
            stop_reason = format!("the monitor's --duration of {} s elapsed", args.duration.unwrap_or(0.0));
            break;
        }
        if agg.final_seen() {
            let at = *final_at.get_or_insert(now);
            if now >= at + FINAL_LINGER_MS * 1_000_000 {
                stop_reason = "the controller sent its FINAL telemetry".into();
                break;
            }
        }
        std::thread::sleep(poll);
    }
    drain_all(&mut agg, &mut files, &mut peers);
    let end = now_ns();
    files.end_interval(
        &mut agg,
        Duration::from_nanos(interval_start - start_ns),
        Duration::from_nanos(end - interval_start),
    );
    drop(tui);
    let mut close_err = None;
    for (_, p, log) in std::mem::take(&mut files.hlogs) {
        if let Err(e) = log.into_inner().into_inner().map_err(|e| e.into_error()).and_then(|f| f.sync_all()) {
            close_err = Some(format!("cannot write {}: {e}", p.display()));
        }
    }
    for (p, r) in [files.samples.take(), files.states.take()].into_iter().flatten() {
        if let Err(e) = r.into_inner().into_inner().map_err(|e| e.into_error()).and_then(|f| f.sync_all()) {
            close_err = Some(format!("cannot write {}: {e}", p.display()));
        }
    }
    if let Some(e) = close_err {
        eprintln!("monitor: {e}");
    }

    let meta =
        run_meta(&args, &scenario, &machine, monitor_process, stop_reason_text(&stop_reason, &files), end - start_ns);
    let mut rep = Report::build(&agg, &meta);
    rep.safety.bad_senders = peers.reports(&ipc);
    report::write_report(&run_dir, &rep, &agg)
        .with_context(|| format!("cannot write the report into {}", run_dir.display()))?;
    let _ = std::fs::remove_file(report::partial_report_path(&run_dir));
    let mut out = std::io::stdout().lock();
    let _ = writeln!(
        out,
        "monitor: {} - verdict {}: {} deadline misses in {} ticks (allowed fraction {}), wake p99 {:.1} us, command delivery p50 {:.1} us; monitor missed {}, rejected {}{}",
        stop_reason,
        rep.verdict.as_str().to_uppercase(),
        rep.deadline_misses,
        rep.ticks,
        rep.max_miss_fraction,
        rep.latency.wake.p99_ns as f64 / 1e3,
        rep.latency.command_delivery.p50_ns as f64 / 1e3,
        rep.safety.monitor_missed,
        rep.safety.rejected_samples,
        if rep.incomplete { " (incomplete)" } else { "" }
    );
    let _ = writeln!(out, "monitor: report {}", report::report_path(&run_dir).display());
    if args.exit_code_from_verdict && rep.verdict == Verdict::Fail {
        return Ok(ExitCode::from(EXIT_VERDICT_FAILED));
    }
    Ok(ExitCode::SUCCESS)
}
