//! `rtbot chaos`: the default scenario's three processes under seeded faults.
//!
//! Starts the hardware simulator, the monitor and the controller (this same binary, as
//! `rtbot run` does, without real-time settings unless `--rt`), then at seeded random
//! instants: SIGKILLs and restarts the controller, the hardware side or the monitor, or
//! SIGSTOPs the controller or the hardware side for several watchdog timeouts and
//! SIGCONTs it. After each event it checks, from the samples it subscribes to itself:
//! - controller gone or frozen: the hardware is in safe stop within the watchdog (in
//!   the hardware's own time, from the last applied command), then the loop runs again;
//! - hardware gone or frozen: the controller holds (`HARDWARE_LOST`, phase `HOLDING`),
//!   then runs again once the hardware is back;
//! - monitor killed: the rows it had written are still there (and parse), at most the
//!   last second of states is missing from its `states.csv`, its `report.partial.json`
//!   is valid and says incomplete, and the new monitor records;
//! - every monitor's report (the killed one's partial one, the last one's): each restart
//!   was a take-over, no sample was refused as a second publisher's or ignored;
//!
//! and at the end that no iceoryx2 service of the run's prefix, and no shared-memory or
//! node file made by any of the run's processes (killed ones included), is left behind, and that
//! a new run on the same prefix starts at once. One line per event, a summary; exit 1
//! on any violation.

use anyhow::{Context, Result, bail};
use contract::names::Prefix;
use contract::ports::{Ipc, drain};
use contract::scenario::Scenario;
use contract::wire::{StateSample, Status, TelemetryFlags, TelemetrySample, phase};
use rtbot::launch::check;
use rtbot::launch::{Plan, Role};
use rtsys::child::{ChildProc, Output};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// Options of `rtbot chaos`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// Length of the fault phase (s).
    #[arg(long, default_value_t = 60.0, allow_negative_numbers = true)]
    pub duration: f64,
    /// Seed of the event schedule.
    #[arg(long, default_value_t = 1, value_parser = parse_seed, allow_negative_numbers = true)]
    pub seed: u64,
    /// At most this many events (default: as many as fit in --duration).
    #[arg(long, allow_negative_numbers = true)]
    pub events: Option<usize>,
    /// Scenario file.
    #[arg(long, default_value = "config/scenarios/default.toml")]
    pub scenario: PathBuf,
    /// Service prefix (default: unique per run).
    #[arg(long)]
    pub prefix: Option<String>,
    /// Folder for the monitors' run folders (default `runs/<timestamp>-chaos/`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Slack (ms) allowed beyond the watchdog for the safe stop, in the hardware's time
    /// (default: three periods). Without real-time scheduling on a loaded machine the
    /// hardware's loop itself can be late by a few milliseconds.
    #[arg(long, allow_negative_numbers = true)]
    pub safe_stop_slack_ms: Option<f64>,
    /// Ask for SCHED_FIFO etc. in the controller and the hardware (default: --no-rt).
    #[arg(long)]
    pub rt: bool,
    /// The run's allowed fraction of deadline misses (the monitors' `--max-miss-fraction`).
    #[arg(long, value_parser = rtbot::launch::check::parse_fraction, allow_negative_numbers = true)]
    pub max_miss_fraction: Option<f64>,
}

/// The fault kinds, in the order the schedule first goes through them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Fault {
    KillController,
    KillHardware,
    StopController,
    KillMonitor,
    StopHardware,
}

const FAULTS: [Fault; 5] =
    [Fault::KillController, Fault::KillHardware, Fault::StopController, Fault::KillMonitor, Fault::StopHardware];

/// [`robot::rng::splitmix64`] from the seed: small, seeded, good enough for a schedule.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        robot::rng::splitmix64(&mut self.0)
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// How to start each process: the run's [`Plan`], and every pid started (their
/// iceoryx2 ids carry these pids).
struct Launcher {
    plan: Plan,
    rt: bool,
    out: PathBuf,
    monitors: usize,
    /// The monitors' `--max-miss-fraction`.
    max_miss_fraction: Option<f64>,
    pids: std::cell::RefCell<Vec<u32>>,
}

impl Launcher {
    fn spawn(&self, role: Role, extra: &[String]) -> Result<ChildProc> {
        let p = self.plan.spawn(role, extra, &Output::Null).with_context(|| format!("cannot start the {role:?}"))?;
        self.pids.borrow_mut().push(p.pid());
        Ok(p)
    }
    fn no_rt(&self, flag: &str) -> Vec<String> {
        if self.rt { vec![] } else { vec![flag.into()] }
    }
    fn hardware(&self) -> Result<ChildProc> {
        self.spawn(Role::Hardware, &self.no_rt("--no-rt"))
    }
    fn controller(&self) -> Result<ChildProc> {
        let mut a = vec!["--duration".to_string(), "100000".into()];
        a.extend(self.no_rt("--no-rt"));
        self.spawn(Role::Controller, &a)
    }
    fn monitor(&mut self) -> Result<(ChildProc, PathBuf)> {
        self.monitors += 1;
        let dir = self.out.join(format!("monitor-{}", self.monitors));
        let mut a = vec!["--view".into(), "none".into(), "--faults-expected".into(), "--run-dir".into()];
        a.push(dir.display().to_string());
        a.extend(self.no_rt("--no-lock-memory"));
        if let Some(f) = self.max_miss_fraction {
            a.extend(["--max-miss-fraction".into(), f.to_string()]);
        }
        Ok((self.spawn(Role::Monitor, &a)?, dir))
    }
}

/// Drains one subscriber into a callback.
type Drain<T> = Box<dyn FnMut(&mut dyn FnMut(&T)) -> usize>;

/// The chaos run's own view of the samples (bounded: it keeps only what the checks need).
struct Watch {
    // The subscribers, behind closures (this crate does not name iceoryx2's types).
    states: Drain<StateSample>,
    telemetry: Drain<TelemetrySample>,
    _ipc: Ipc,
    last_state: Option<StateSample>,
    last_tel: Option<TelemetrySample>,
    /// Hardware time of the newest state that showed a newly applied command.
    last_cmd_hw_ns: u64,
    last_cmd_seq: u64,
}

impl Watch {
    fn new(prefix: &Prefix) -> Result<Watch> {
        let ipc = Ipc::new(prefix, "chaos-watch")?;
        let st = ipc.state_subscriber(contract::ports::MONITOR_BUFFER)?;
        let tel = ipc.telemetry_subscriber(contract::ports::MONITOR_BUFFER)?;
        let states: Drain<StateSample> = Box::new(move |f| drain(&st, |s| f(s)));
        let telemetry: Drain<TelemetrySample> = Box::new(move |f| drain(&tel, |t| f(t)));
        Ok(Watch { _ipc: ipc, states, telemetry, last_state: None, last_tel: None, last_cmd_hw_ns: 0, last_cmd_seq: 0 })
    }

    /// Drain both streams; `on_state`/`on_tel` see every sample.
    fn pump(&mut self, mut on_state: impl FnMut(&StateSample), mut on_tel: impl FnMut(&TelemetrySample)) {
        let (mut ls, mut lt) = (None, None);
        let (mut seq, mut hw) = (self.last_cmd_seq, self.last_cmd_hw_ns);
        (self.states)(&mut |s| {
            if s.command_sequence != seq && !s.status.contains(Status::SAFE_STOP) {
                seq = s.command_sequence;
                hw = s.hardware_time_ns;
            }
            on_state(s);
            ls = Some(*s);
        });
        (self.telemetry)(&mut |t| {
            on_tel(t);
            lt = Some(*t);
        });
        (self.last_cmd_seq, self.last_cmd_hw_ns) = (seq, hw);
        if ls.is_some() {
            self.last_state = ls;
        }
        if lt.is_some() {
            self.last_tel = lt;
        }
    }

    /// Pump until a state satisfies `pred`; returns it.
    fn until_state(&mut self, timeout: Duration, pred: impl Fn(&StateSample) -> bool) -> Option<StateSample> {
        let t0 = Instant::now();
        while t0.elapsed() < timeout {
            let mut hit = None;
            self.pump(
                |s| {
                    if hit.is_none() && pred(s) {
                        hit = Some(*s);
                    }
                },
                |_| {},
            );
            if hit.is_some() {
                return hit;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        None
    }

    /// Pump until a telemetry sample satisfies `pred`; returns the time it took.
    fn until_tel(&mut self, timeout: Duration, pred: impl Fn(&TelemetrySample) -> bool) -> Option<Duration> {
        let t0 = Instant::now();
        while t0.elapsed() < timeout {
            let mut hit = false;
            self.pump(|_| {}, |t| hit |= pred(t));
            if hit {
                return Some(t0.elapsed());
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        None
    }

    /// Pump for `d`.
    fn idle(&mut self, d: Duration) {
        let t0 = Instant::now();
        while t0.elapsed() < d {
            self.pump(|_| {}, |_| {});
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

fn running(t: &TelemetrySample) -> bool {
    t.phase == phase::RUNNING && !t.flags.contains(TelemetryFlags::HARDWARE_LOST)
}

/// Data rows of a CSV file on disk, and whether every complete row has the header's
/// number of fields.
fn csv_rows(path: &Path) -> (usize, bool) {
    let Ok(text) = std::fs::read_to_string(path) else { return (0, true) };
    let mut lines = text.split_inclusive('\n');
    let Some(header) = lines.next() else { return (0, true) };
    let cols = header.trim_end().split(',').count();
    let mut rows = 0;
    let mut ok = true;
    for l in lines {
        if !l.ends_with('\n') {
            break; // the row being written when the process died
        }
        rows += 1;
        ok &= l.trim_end().split(',').count() == cols;
    }
    (rows, ok)
}

/// The last complete row of a CSV file, split into fields.
fn csv_last_row(path: &Path) -> Option<Vec<String>> {
    let text = std::fs::read_to_string(path).ok()?;
    let complete = &text[..text.rfind('\n')?];
    let last = complete.rsplit('\n').next()?;
    (complete.contains('\n')).then(|| last.split(',').map(str::to_string).collect())
}

/// Files under /dev/shm, /tmp/iceoryx2 and /tmp/iceoryx2/nodes whose iceoryx2 ids were
/// made by one of `pids` at or after `since_s` (CLOCK_MONOTONIC seconds, so that a
/// stale file of an earlier process with a reused pid is not blamed): what the run's
/// processes left behind.
fn iceoryx2_leftovers(pids: &[u32], since_s: u64) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for dir in ["/dev/shm", "/tmp/iceoryx2", "/tmp/iceoryx2/nodes"] {
        let Ok(rd) = std::fs::read_dir(dir) else { continue };
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            // iox2_<hash>_<id>[_<id>].<kind>, iox2_<id>.<kind>, or a node folder <id>. A
            // 40-digit hex hash never parses as a decimal u128 (39 digits at most).
            let stem = name.split('.').next().unwrap_or("");
            let ours = |id: u128| {
                pids.contains(&contract::ports::pid_of_iceoryx2_id(id))
                    && contract::ports::seconds_of_iceoryx2_id(id) as u64 >= since_s
            };
            if stem.trim_start_matches("iox2_").split('_').filter_map(|t| t.parse::<u128>().ok()).any(ours) {
                out.push(e.path());
            }
        }
    }
    out
}

/// Service files of `prefix` under /tmp/iceoryx2 (their static config names the service).
fn service_files(prefix: &str) -> Vec<PathBuf> {
    let needle = format!("rtbot/{prefix}/");
    let Ok(rd) = std::fs::read_dir("/tmp/iceoryx2/services") else { return Vec::new() };
    rd.flatten()
        .map(|e| e.path())
        .filter(|p| std::fs::read(p).is_ok_and(|b| String::from_utf8_lossy(&b).contains(&needle)))
        .collect()
}

/// The time budgets of the checks.
struct Budgets {
    watchdog_ms: f64,
    slack_ms: f64,
    state_timeout_ms: f64,
    /// For a process to be seen gone (safe stop, hold).
    gone: Duration,
    /// For the loop to be back.
    back: Duration,
    /// How long a SIGSTOP lasts.
    freeze: Duration,
}

impl Budgets {
    fn new(args: &Args, sc: &Scenario) -> Budgets {
        let period_ns = 1e9 / sc.rate_hz;
        let watchdog_ms = sc.hardware.watchdog_periods as f64 * period_ns * 1e-6;
        let state_timeout_ms = sc.controller.state_timeout_periods as f64 * period_ns * 1e-6;
        Budgets {
            watchdog_ms,
            // Three periods: the watchdog is checked every half period, the safe stop
            // shows in the next state, and hardware time advances in whole periods.
            slack_ms: args.safe_stop_slack_ms.unwrap_or(3.0 * period_ns * 1e-6),
            state_timeout_ms,
            gone: Duration::from_secs(5),
            back: Duration::from_secs(30),
            freeze: Duration::from_millis((watchdog_ms.max(state_timeout_ms) * 5.0).max(100.0) as u64),
        }
    }
}

/// One event's line and what went wrong in it.
struct Event {
    line: String,
    problems: Vec<String>,
}

impl Event {
    fn say(&mut self, what: impl AsRef<str>) {
        self.line.push_str(what.as_ref());
    }
    fn fail(&mut self, what: String) {
        self.line.push_str(&format!(" VIOLATION: {what};"));
        self.problems.push(what);
    }
}

/// A chaos run in progress: the processes, the watcher, what went wrong so far.
struct Chaos {
    l: Launcher,
    prefix: String,
    b: Budgets,
    w: Watch,
    mon: ChildProc,
    mon_dir: PathBuf,
    hw: ChildProc,
    ctl: ChildProc,
    violations: Vec<String>,
}

/// Everything chaos or its processes would refuse, before anything starts or any
/// folder is made (exit code 2), with their messages.
fn check(args: &Args) -> Result<(Scenario, PathBuf), check::Refused> {
    check::duration(args.duration)?;
    let (sc, path) = check::scenario(&args.scenario)?;
    if let Some(p) = &args.prefix {
        Prefix::new(p).map_err(|e| check::Refused(e.to_string()))?;
    }
    if let Some(s) = args.safe_stop_slack_ms
        && !(s.is_finite() && s >= 0.0)
    {
        return Err(check::Refused(format!("--safe-stop-slack-ms must be a number of ms >= 0, got {s}")));
    }
    check::preflight(&sc, controller::setup::Lifted::default())?;
    check::out_folder(args.out.as_deref())?;
    if let Some(p) = &args.prefix {
        check::prefix_free(p)?;
    }
    Ok((sc, path))
}

/// `--seed`: a whole number from 0 to 2^64 - 1.
fn parse_seed(s: &str) -> Result<u64, String> {
    s.parse().map_err(|_| format!("must be a whole number from 0 to {}, got {s}", u64::MAX))
}

/// Run `rtbot chaos`.
pub fn run(args: Args) -> Result<ExitCode> {
    let (sc, scenario_path) = match check(&args) {
        Ok(c) => c,
        Err(r) => {
            eprintln!("rtbot chaos: {r}");
            return Ok(ExitCode::from(2));
        }
    };
    contract::ports::quiet_iceoryx2_log();
    let started_s = rtsys::clock::now_ns() / 1_000_000_000;
    let mut c = Chaos::start(&args, &sc, &scenario_path)?;
    let mut rng = Rng(args.seed);
    let t0 = Instant::now();
    let max_events = args.events.unwrap_or(usize::MAX);
    let (mut n, mut counts) = (0, [0usize; FAULTS.len()]);
    while n < max_events && t0.elapsed().as_secs_f64() < args.duration {
        // A random instant: 0.5-3 s of normal running after the previous recovery.
        c.w.idle(Duration::from_secs_f64(rng.uniform(0.5, 3.0)));
        if t0.elapsed().as_secs_f64() >= args.duration {
            break;
        }
        let fault = if n < FAULTS.len() { FAULTS[n] } else { FAULTS[rng.below(FAULTS.len())] };
        n += 1;
        counts[FAULTS.iter().position(|f| *f == fault).unwrap()] += 1;
        let line = format!("event {n:3} at {:6.2} s: {fault:?}", t0.elapsed().as_secs_f64());
        let mut ev = Event { line, problems: Vec::new() };
        c.event(fault, &mut ev)?;
        println!("{}", ev.line);
        c.violations.extend(ev.problems.into_iter().map(|p| format!("event {n} {fault:?}: {p}")));
    }
    let violations = c.end(&args, started_s)?;
    let summary: Vec<String> = FAULTS.iter().zip(counts).map(|(f, c)| format!("{f:?} {c}")).collect();
    println!(
        "summary: {n} events in {:.1} s ({}), {} violations",
        t0.elapsed().as_secs_f64(),
        summary.join(", "),
        violations.len()
    );
    for v in &violations {
        println!("  {v}");
    }
    Ok(if violations.is_empty() { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

impl Chaos {
    /// Start the three processes and wait until the loop runs.
    fn start(args: &Args, sc: &Scenario, scenario_path: &Path) -> Result<Chaos> {
        let b = Budgets::new(args, sc);
        let prefix = args.prefix.clone().unwrap_or_else(|| format!("chaos{}-{}", std::process::id(), args.seed));
        let checked = Prefix::new(&prefix)?;
        let out = match &args.out {
            Some(d) => d.clone(),
            None => {
                let stamp = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH)?.as_secs();
                PathBuf::from("runs").join(format!("{stamp}-chaos-{}", args.seed))
            }
        };
        std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
        let kind = hardware_sim::registry::find("sim").context("the simulator is in the registry")?;
        let plan = Plan::new(std::env::current_exe()?, scenario_path, &prefix, kind);
        let pids = std::cell::RefCell::new(vec![std::process::id()]);
        let (rt, max_miss_fraction) = (args.rt, args.max_miss_fraction);
        let mut l = Launcher { plan, rt, out: out.clone(), monitors: 0, max_miss_fraction, pids };
        println!(
            "chaos: seed {} prefix {prefix}, {} s, watchdog {:.1} ms (+{:.1} ms slack), state timeout {:.1} ms, run folders in {}",
            args.seed,
            args.duration,
            b.watchdog_ms,
            b.slack_ms,
            b.state_timeout_ms,
            out.display()
        );
        let mut w = Watch::new(&checked)?;
        let (mon, mon_dir) = l.monitor()?;
        let (hw, ctl) = (l.hardware()?, l.controller()?);
        let up = Duration::from_secs(30);
        match w.until_tel(up, running) {
            Some(d) => println!("start: running after {:.2} s", d.as_secs_f64()),
            None => bail!("the loop never reached RUNNING within {} s", up.as_secs()),
        }
        Ok(Chaos { l, prefix, b, w, mon, mon_dir, hw, ctl, violations: Vec::new() })
    }

    /// One fault, its checks, and the loop running again.
    fn event(&mut self, fault: Fault, ev: &mut Event) -> Result<()> {
        match fault {
            Fault::KillController => self.controller_fault(false, ev)?,
            Fault::StopController => self.controller_fault(true, ev)?,
            Fault::KillHardware => self.hardware_fault(false, ev)?,
            Fault::StopHardware => self.hardware_fault(true, ev)?,
            Fault::KillMonitor => self.monitor_fault(ev)?,
        }
        match self.w.until_tel(self.b.back, running) {
            Some(d) => ev.say(format!(" RUNNING again after {:.2} s", d.as_secs_f64())),
            None => ev.fail(format!("not RUNNING again within {} s", self.b.back.as_secs())),
        }
        Ok(())
    }

    /// The controller SIGKILLed (and restarted) or SIGSTOPped (and continued): the
    /// hardware is in safe stop within the watchdog, then leaves it.
    fn controller_fault(&mut self, stop: bool, ev: &mut Event) -> Result<()> {
        let b = &self.b;
        self.w.pump(|_| {}, |_| {});
        self.ctl.signal(if stop { libc::SIGSTOP } else { libc::SIGKILL });
        match self.w.until_state(b.gone, |s| s.status.contains(Status::SAFE_STOP)) {
            Some(s) => {
                let dt = s.hardware_time_ns.saturating_sub(self.w.last_cmd_hw_ns) as f64 * 1e-6;
                ev.say(format!(" safe stop {dt:.1} ms after the last command;"));
                if dt > b.watchdog_ms + b.slack_ms {
                    ev.fail(format!("safe stop after {dt:.1} ms, watchdog {:.1} ms", b.watchdog_ms));
                }
                if !s.status.contains(Status::WATCHDOG) {
                    ev.fail("safe stop without the WATCHDOG flag".into());
                }
            }
            None => ev.fail(format!("no safe stop within {} s", b.gone.as_secs())),
        }
        if stop {
            self.w.idle(b.freeze);
            self.ctl.signal(libc::SIGCONT);
            ev.say(format!(" frozen {} ms, continued;", b.freeze.as_millis()));
        } else {
            self.ctl.kill();
            self.ctl = self.l.controller()?;
            ev.say(" restarted;");
        }
        match self.w.until_state(b.back, |s| !s.status.contains(Status::SAFE_STOP)) {
            Some(_) => ev.say(" resumed;"),
            None => ev.fail("the hardware never left the safe stop".into()),
        }
        Ok(())
    }

    /// The hardware side SIGKILLed (and restarted) or SIGSTOPped (and continued): the
    /// controller holds.
    fn hardware_fault(&mut self, stop: bool, ev: &mut Event) -> Result<()> {
        let b = &self.b;
        self.hw.signal(if stop { libc::SIGSTOP } else { libc::SIGKILL });
        let lost = |t: &TelemetrySample| t.flags.contains(TelemetryFlags::HARDWARE_LOST) && t.phase == phase::HOLDING;
        match self.w.until_tel(b.gone, lost) {
            Some(d) => ev.say(format!(" controller holds after {:.0} ms;", d.as_secs_f64() * 1e3)),
            None => ev.fail(format!("the controller did not hold within {} s", b.gone.as_secs())),
        }
        if stop {
            self.w.idle(b.freeze);
            self.hw.signal(libc::SIGCONT);
            ev.say(format!(" frozen {} ms, continued;", b.freeze.as_millis()));
        } else {
            self.hw.kill();
            self.hw = self.l.hardware()?;
            ev.say(" restarted;");
        }
        Ok(())
    }

    /// The monitor SIGKILLed: what it wrote is kept and valid, and a new one records.
    fn monitor_fault(&mut self, ev: &mut Event) -> Result<()> {
        let csv = self.mon_dir.join("samples.csv");
        let (before, _) = csv_rows(&csv);
        // The newest state published before the kill (the monitor subscribes to the
        // same stream).
        self.w.pump(|_| {}, |_| {});
        let newest_ns = self.w.last_state.map_or(0, |s| s.header.publish_time_ns);
        self.mon.signal(libc::SIGKILL);
        self.mon.wait_timeout(Duration::from_secs(5));
        let (after, ok) = csv_rows(&csv);
        ev.say(format!(" {after} rows on disk (saw {before} before the kill);"));
        if after < before || !ok {
            ev.fail(format!("samples.csv lost rows or has broken rows ({before} -> {after}, ok {ok})"));
        }
        if after == 0 {
            ev.fail("the monitor had recorded nothing".into());
        }
        check_killed_monitor_files(&self.mon_dir, newest_ns, ev);
        (self.mon, self.mon_dir) = self.l.monitor()?;
        let csv = self.mon_dir.join("samples.csv");
        let t = Instant::now();
        while csv_rows(&csv).0 == 0 && t.elapsed() < Duration::from_secs(10) {
            self.w.idle(Duration::from_millis(100));
        }
        match csv_rows(&csv).0 {
            0 => ev.fail("the restarted monitor records nothing".into()),
            r => ev.say(format!(" new monitor recording ({r} rows);")),
        }
        Ok(())
    }

    /// End: an operator's stop ends the run (the controller sends its closing sample),
    /// the monitor writes the report; its verdict (faults expected), then leftovers,
    /// then a new run on the prefix. Returns every violation of the run.
    fn end(mut self, args: &Args, started_s: u64) -> Result<Vec<String>> {
        let stop = contract::wire::operator_request::STOP;
        if let Err(e) = super::operator::send(&args.scenario, &self.prefix, stop) {
            self.violations.push(format!("the operator's stop was not sent: {e:#}"));
        }
        if self.ctl.wait_timeout(Duration::from_secs(20)).is_none() {
            self.violations.push("the controller did not end the run on the operator's stop".into());
            self.ctl.stop(Duration::from_secs(10));
        }
        self.mon.wait_timeout(Duration::from_secs(15));
        self.mon.stop(Duration::from_secs(15));
        self.hw.stop(Duration::from_secs(10));
        drop(self.w);
        let mut v = self.violations;
        check_verdict(&self.mon_dir, &mut v);
        check_leftovers(&self.prefix, &self.l.pids.borrow(), started_s, &mut v);
        check_new_run(&self.l, &self.prefix, &mut v)?;
        Ok(v)
    }
}

/// The killed monitor's files: at most the last second of states is missing from
/// `states.csv` (against `newest_ns`, the newest state published before the kill), and
/// `report.partial.json` is valid and says incomplete.
fn check_killed_monitor_files(dir: &Path, newest_ns: u64, ev: &mut Event) {
    let on_disk_ns =
        csv_last_row(&dir.join("states.csv")).and_then(|r| r.get(1).and_then(|v| v.parse::<u64>().ok())).unwrap_or(0);
    let lost_s = newest_ns.saturating_sub(on_disk_ns) as f64 * 1e-9;
    ev.say(format!(" last {lost_s:.2} s of states not on disk;"));
    if lost_s > 1.0 {
        ev.fail(format!("the killed monitor lost the last {lost_s:.2} s of states (bound 1 s)"));
    }
    let partial = std::fs::read_to_string(dir.join("report.partial.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<monitor::Report>(&t).ok());
    match partial {
        Some(r) if r.incomplete && r.incomplete_reason.is_some() => {
            ev.say(format!(" partial report ({} ticks, incomplete);", r.ticks));
            match ownership(&r) {
                Ok(line) => ev.say(format!(" {line};")),
                Err(e) => ev.fail(format!("the killed monitor's {e}")),
            }
        }
        Some(r) => ev.fail(format!("the partial report does not say incomplete: {}", r.incomplete)),
        None => ev.fail("no valid report.partial.json in the killed monitor's folder".into()),
    }
}

/// The ownership counters of a monitor's report: every restart a take-over (the owners
/// per stream), no sample refused as a second publisher's or not the owner's, no
/// publisher ignored. `Err` says what was seen.
fn ownership(r: &monitor::Report) -> std::result::Result<String, String> {
    let s = &r.streams;
    let owners =
        format!("owners: telemetry {}, state {}, command {}", s.telemetry.owners, s.state.owners, s.command.owners);
    match r.ownership_problems() {
        p if p.is_empty() => Ok(format!("ownership: {owners}, no second publisher, none ignored")),
        p => Err(format!("report ({owners}): {}", p.join(", "))),
    }
}

fn check_verdict(mon_dir: &Path, violations: &mut Vec<String>) {
    match monitor::report::read(mon_dir) {
        Ok(r) => {
            match ownership(&r) {
                Ok(line) => println!("end: the last monitor's {line}"),
                Err(e) => {
                    println!("end: VIOLATION: the last monitor's {e}");
                    violations.push(format!("the last monitor's {e}"));
                }
            }
            println!(
                "end: the run's verdict (the last monitor's report; faults expected: the chaos run ends it with an operator's stop, and coverage, lost hardware, safe stops, rejected commands, tracking and force are reported, not judged): {}{}",
                r.verdict.as_str().to_uppercase(),
                monitor::node::reasons_text(&r.verdict_reasons)
            );
            if r.verdict != monitor::Verdict::Pass {
                violations.push(format!("the run's verdict fails{}", monitor::node::reasons_text(&r.verdict_reasons)));
            }
        }
        Err(e) => violations.push(format!("the last monitor wrote no report: {e}")),
    }
}

/// No iceoryx2 service of the prefix, and no shared memory or node file of any process
/// the run started (killed ones too: iceoryx2 removes a dead node's resources when the
/// next node is created).
fn check_leftovers(prefix: &str, pids: &[u32], started_s: u64, violations: &mut Vec<String>) {
    let left = service_files(prefix);
    if left.is_empty() {
        println!("end: no iceoryx2 service of prefix {prefix} left");
    } else {
        let what = format!("{} iceoryx2 service files of prefix {prefix} left: {left:?}", left.len());
        println!("end: VIOLATION: {what}");
        violations.push(what);
    }
    let left = iceoryx2_leftovers(pids, started_s);
    if left.is_empty() {
        println!("end: no /dev/shm or node file of the run's {} processes left", pids.len());
    } else {
        let what = format!("{} iceoryx2 files of the run's processes left: {left:?}", left.len());
        println!("end: VIOLATION: {what}");
        violations.push(what);
    }
}

/// A new run on the same prefix starts at once.
fn check_new_run(l: &Launcher, prefix: &str, violations: &mut Vec<String>) -> Result<()> {
    let t_new = Instant::now();
    let w = Watch::new(&Prefix::new(prefix)?)?;
    let mut w = w;
    let mut hw = l.hardware()?;
    match w.until_state(Duration::from_secs(5), |_| true) {
        Some(_) => {
            println!("end: a new run on the prefix publishes after {:.0} ms", t_new.elapsed().as_secs_f64() * 1e3)
        }
        None => {
            println!("end: VIOLATION: a new hardware side on the prefix did not publish within 5 s");
            violations.push("new run did not start".into());
        }
    }
    hw.stop(Duration::from_secs(10));
    Ok(())
}
