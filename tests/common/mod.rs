//! Helpers for the end-to-end tests: start the real processes (this package's binary),
//! and watch their samples from the test process over iceoryx2.
#![allow(dead_code)]

use contract::names::Prefix;
use contract::ports::{Ipc, MONITOR_BUFFER, Svc, drain};
use contract::wire::{StateSample, TelemetrySample};
use iceoryx2::port::subscriber::Subscriber;
use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

pub fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_rtbot")
}

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `rtbot <args>` from the repository root with `input` on its stdin, to its end: its
/// exit status, stdout and stderr. The input is written from a thread while the output
/// is read, so that neither side can block on a full pipe; a command that exits without
/// reading (it refused its robot file) breaks the pipe, which is not an error here.
pub fn run_with_stdin(args: &[&str], input: &str) -> std::process::Output {
    use std::io::Write;
    use std::process::Stdio;
    let mut child = Command::new(exe())
        .args(args)
        .current_dir(root())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start rtbot");
    let mut stdin = child.stdin.take().unwrap();
    let input = input.to_owned();
    let writer = std::thread::spawn(move || match stdin.write_all(input.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e),
        _ => Ok(()),
    });
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap().expect("writing rtbot's stdin");
    out
}

pub fn scenario() -> String {
    root().join("config/scenarios/default.toml").display().to_string()
}

/// `rtbot run <args> --out <folder>` from the repository root, the folder fresh under
/// the tests' temporary directory (`name` and this process's id): its report (a panic
/// with the run's output when there is none), the folder and the output.
pub fn run_to_report(name: &str, args: &[&str]) -> (monitor::report::Report, PathBuf, String) {
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(exe()).arg("run").args(args).arg("--out").arg(&out).current_dir(root()).output();
    let o = o.expect("run rtbot run");
    let log = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    let r = monitor::report::read(&out).unwrap_or_else(|e| panic!("{name}: no report ({e}): {log}"));
    (r, out, log)
}

/// The default scenario with 200-period timeouts ([`tolerant`]).
pub fn tolerant_scenario() -> String {
    static PATH: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    PATH.get_or_init(|| tolerant("default.toml")).clone()
}

/// The shipped scenario `name` (in `config/scenarios/`) with its robot path made
/// absolute and 200-period watchdog and state timeout: a VM stall of tens of ms does not
/// stop the arm safely in a test whose subject is something else. Written once per
/// test process.
pub fn tolerant(name: &str) -> String {
    let dir = root().join("config/scenarios");
    let text = std::fs::read_to_string(dir.join(name)).expect("read the scenario");
    let mut changed = 0;
    let out: Vec<String> = text
        .lines()
        .map(|l| {
            let key = l.split('=').next().unwrap_or("").trim();
            match key {
                "robot" => {
                    let rel = l.split('"').nth(1).expect("robot = \"...\"");
                    format!("robot = {:?}", dir.join(rel).display().to_string())
                }
                "watchdog_periods" | "state_timeout_periods" => {
                    changed += 1;
                    format!("{key} = 200")
                }
                _ => l.to_string(),
            }
        })
        .collect();
    assert_eq!(changed, 2, "{name} no longer names both timeouts");
    let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("tolerant-{}-{name}", std::process::id()));
    std::fs::write(&path, out.join("\n") + "\n").expect("write the tolerant scenario");
    path.display().to_string()
}

/// A unique prefix per test and process.
pub fn prefix(tag: &str) -> String {
    format!("t{}-{tag}", std::process::id())
}

/// A child process with a death signal, stopped when dropped (SIGTERM, then SIGKILL
/// after 2 s): the launcher's own (`rtsys::child`).
pub use rtsys::child::{ChildProc as Proc, Output};

pub fn spawn(sub: &str, args: &[&str]) -> Proc {
    let mut c = Command::new(exe());
    c.arg(sub).args(args).current_dir(root());
    Proc::spawn(sub, c, &Output::Stderr).expect("start process")
}

pub fn hardware(prefix: &str, extra: &[&str]) -> Proc {
    hardware_of(Kind::Sim, prefix, extra)
}

/// A hardware side the tests run: a kind of `hardware_sim::registry` (by name), or a
/// driver from outside the repository whose command line is `$RTBOT_DRIVER_CMD` (the
/// conformance run of docs/drivers.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Kind(pub &'static str);

#[allow(non_upper_case_globals)]
impl Kind {
    /// `rtbot hardware-sim`.
    pub const Sim: Kind = Kind("sim");
    /// `rtbot position-driver`.
    pub const Position: Kind = Kind("position");
    /// `drivers/mujoco/driver.py` (Python).
    pub const Mujoco: Kind = Kind("mujoco");
    /// `$RTBOT_DRIVER_CMD`: a driver someone wrote from the docs.
    pub const External: Kind = Kind("external");

    /// Whether it can run here; prints why not.
    pub fn available(self) -> bool {
        if self == Kind::External {
            let ok = std::env::var_os("RTBOT_DRIVER_CMD").is_some();
            if !ok {
                println!("skipped: no external driver (set RTBOT_DRIVER_CMD to its command line; docs/drivers.md)");
            }
            return ok;
        }
        let kind = hardware_sim::registry::find(self.0).expect("a kind of the registry");
        match rtbot::launch::python::check(kind) {
            Ok(_) => true,
            Err(e) => {
                println!("skipped: {e}");
                false
            }
        }
    }
}

/// The Python for the MuJoCo driver, if it has the packages (the launcher's lookup).
pub fn mujoco_python() -> Option<String> {
    let kind = hardware_sim::registry::find("mujoco").expect("mujoco is in the registry");
    rtbot::launch::python::check(kind).ok().flatten().map(|p| p.display().to_string())
}

pub fn hardware_of(kind: Kind, prefix: &str, extra: &[&str]) -> Proc {
    hardware_in(&scenario(), kind, prefix, extra)
}

/// A hardware side of `kind` on scenario file `sc`, started as the launcher starts it.
pub fn hardware_in(sc: &str, kind: Kind, prefix: &str, extra: &[&str]) -> Proc {
    let cmd = hardware_command(sc, kind, prefix, extra);
    Proc::spawn(kind.0, cmd, &Output::Stderr).expect("start the hardware side")
}

/// The command line of [`hardware_in`], not started.
pub fn hardware_command(sc: &str, kind: Kind, prefix: &str, extra: &[&str]) -> Command {
    let mut a: Vec<String> = vec!["--no-rt".into()];
    a.extend(extra.iter().map(|s| s.to_string()));
    let mut cmd = if kind == Kind::External {
        let line = std::env::var("RTBOT_DRIVER_CMD").expect("RTBOT_DRIVER_CMD");
        let mut words = line.split_whitespace();
        let mut c = Command::new(words.next().expect("a command in RTBOT_DRIVER_CMD"));
        c.args(words).args(["--scenario", sc, "--prefix", prefix]).args(&a).env("RTBOT_BIN", exe());
        c
    } else {
        let k = hardware_sim::registry::find(kind.0).expect("a kind of the registry");
        let plan = rtbot::launch::Plan::new(exe().into(), std::path::Path::new(sc), prefix, k);
        plan.command(rtbot::launch::Role::Hardware, &a)
    };
    cmd.current_dir(root());
    cmd
}

pub fn controller(prefix: &str, duration: &str, extra: &[&str]) -> Proc {
    controller_in(&scenario(), prefix, duration, extra)
}

/// A controller on scenario file `sc`.
pub fn controller_in(sc: &str, prefix: &str, duration: &str, extra: &[&str]) -> Proc {
    let mut a = vec!["--scenario", sc, "--prefix", prefix, "--no-rt", "--duration", duration];
    a.extend_from_slice(extra);
    spawn("controller", &a)
}

/// The test's own view of a run: every state and telemetry sample.
pub struct Watch {
    _ipc: Ipc,
    states: Subscriber<Svc, StateSample, ()>,
    telemetry: Subscriber<Svc, TelemetrySample, ()>,
    pub state_log: Vec<(u64, StateSample)>,
    pub telemetry_log: Vec<(u64, TelemetrySample)>,
}

impl Watch {
    pub fn new(prefix: &str) -> Watch {
        let p = Prefix::new(prefix).unwrap();
        let ipc = Ipc::new(&p, "test-watch").unwrap();
        let states = ipc.state_subscriber(MONITOR_BUFFER).unwrap();
        let telemetry = ipc.telemetry_subscriber(MONITOR_BUFFER).unwrap();
        Watch { _ipc: ipc, states, telemetry, state_log: Vec::new(), telemetry_log: Vec::new() }
    }

    /// Collect samples for `d`.
    pub fn pump(&mut self, d: Duration) {
        let t0 = Instant::now();
        loop {
            let now = rtsys::clock::now_ns();
            drain(&self.states, |s| self.state_log.push((now, *s)));
            drain(&self.telemetry, |s| self.telemetry_log.push((now, *s)));
            if t0.elapsed() >= d {
                return;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Collect until `pred` holds for a new state sample, or `timeout`. Returns whether it held.
    pub fn until_state(&mut self, timeout: Duration, pred: impl Fn(&StateSample) -> bool) -> bool {
        let t0 = Instant::now();
        let mut from = self.state_log.len();
        while t0.elapsed() < timeout {
            self.pump(Duration::from_millis(10));
            if self.state_log[from..].iter().any(|(_, s)| pred(s)) {
                return true;
            }
            from = self.state_log.len();
        }
        false
    }

    /// Collect until `pred` holds for a new telemetry sample, or `timeout`.
    pub fn until_telemetry(&mut self, timeout: Duration, pred: impl Fn(&TelemetrySample) -> bool) -> bool {
        let t0 = Instant::now();
        let mut from = self.telemetry_log.len();
        while t0.elapsed() < timeout {
            self.pump(Duration::from_millis(10));
            if self.telemetry_log[from..].iter().any(|(_, s)| pred(s)) {
                return true;
            }
            from = self.telemetry_log.len();
        }
        false
    }
}

/// Runs of one test file one at a time: each is a whole loop (or two simulated hosts) on
/// the machine's two cores, and two at once disturb each other (a failure would then say
/// something about the neighbour, not about the run). Hold the guard for the test.
pub fn alone() -> std::sync::MutexGuard<'static, ()> {
    static RUNS: std::sync::Mutex<()> = std::sync::Mutex::new(());
    RUNS.lock().unwrap_or_else(|e| e.into_inner())
}
