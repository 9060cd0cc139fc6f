//! Helpers for the end-to-end tests: start the real processes (this package's binary),
//! and watch their samples from the test process over iceoryx2.
#![allow(dead_code)]

use contract::names::Prefix;
use contract::ports::{Ipc, MONITOR_BUFFER, Svc, drain};
use contract::wire::{StateSample, TelemetrySample};
use iceoryx2::port::subscriber::Subscriber;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

pub fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_rtbot")
}

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn scenario() -> String {
    root().join("config/scenarios/default.toml").display().to_string()
}

/// The default scenario with a 200 ms watchdog and state timeout (200 periods, not 20),
/// for tests whose subject is not the watchdog: this shared VM stalls a process for
/// more than 20 ms now and then, and a debug build at SCHED_OTHER under a parallel
/// `cargo test` more so. Written once per test process next to the build's temp files.
pub fn tolerant_scenario() -> String {
    static PATH: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    PATH.get_or_init(|| {
        let text = std::fs::read_to_string(scenario()).expect("read the default scenario");
        let robot = root().join("config/robots/arm.toml");
        let mut changed = 0;
        let out: Vec<String> = text
            .lines()
            .map(|l| {
                let key = l.split('=').next().unwrap_or("").trim();
                match key {
                    "robot" => format!("robot = {:?}", robot.display().to_string()),
                    "watchdog_periods" | "state_timeout_periods" => {
                        changed += 1;
                        format!("{key} = 200")
                    }
                    _ => l.to_string(),
                }
            })
            .collect();
        assert_eq!(changed, 2, "the default scenario no longer names both timeouts");
        let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("tolerant-{}.toml", std::process::id()));
        std::fs::write(&path, out.join("\n") + "\n").expect("write the tolerant scenario");
        path.display().to_string()
    })
    .clone()
}

/// A unique prefix per test and process.
pub fn prefix(tag: &str) -> String {
    format!("t{}-{tag}", std::process::id())
}

/// A child process, killed when dropped.
pub struct Proc(pub Child);

impl Drop for Proc {
    /// SIGTERM, up to 2 s to end cleanly (and remove its iceoryx2 node), then SIGKILL.
    fn drop(&mut self) {
        if let Ok(None) = self.0.try_wait() {
            self.signal(libc::SIGTERM);
            if self.wait_exit(Duration::from_secs(2)).is_none() {
                let _ = self.0.kill();
            }
        }
        let _ = self.0.wait();
    }
}

impl Proc {
    pub fn signal(&self, sig: i32) {
        // SAFETY: kill(2) on our own child.
        unsafe { libc::kill(self.0.id() as i32, sig) };
    }
    pub fn wait_exit(&mut self, timeout: Duration) -> Option<std::process::ExitStatus> {
        let t0 = Instant::now();
        while t0.elapsed() < timeout {
            if let Ok(Some(s)) = self.0.try_wait() {
                return Some(s);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        None
    }
}

pub fn spawn(sub: &str, args: &[&str]) -> Proc {
    let child = Command::new(exe())
        .arg(sub)
        .args(args)
        .current_dir(root())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("start process");
    Proc(child)
}

pub fn hardware(prefix: &str, extra: &[&str]) -> Proc {
    hardware_of(Kind::Sim, prefix, extra)
}

/// The hardware sides the contract suite runs against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `rtbot hardware-sim`.
    Sim,
    /// `rtbot position-driver`.
    Position,
    /// `drivers/mujoco/driver.py` (Python).
    Mujoco,
}

/// The Python for the MuJoCo driver (`$RTBOT_PYTHON` or `python3`), if it has the packages.
pub fn mujoco_python() -> Option<String> {
    let py = std::env::var("RTBOT_PYTHON").unwrap_or_else(|_| "python3".into());
    let ok = Command::new(&py)
        .args(["-c", "import mujoco, iceoryx2"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    ok.then_some(py)
}

pub fn hardware_of(kind: Kind, prefix: &str, extra: &[&str]) -> Proc {
    hardware_in(&scenario(), kind, prefix, extra)
}

/// A hardware side of `kind` on scenario file `sc`.
pub fn hardware_in(sc: &str, kind: Kind, prefix: &str, extra: &[&str]) -> Proc {
    let mut a = vec!["--scenario", sc, "--prefix", prefix, "--no-rt"];
    a.extend_from_slice(extra);
    match kind {
        Kind::Sim => spawn("hardware-sim", &a),
        Kind::Position => spawn("position-driver", &a),
        Kind::Mujoco => {
            let py = mujoco_python().expect("mujoco is installed");
            let child = Command::new(py)
                .arg(root().join("drivers/mujoco/driver.py"))
                .args(&a)
                .env("RTBOT_BIN", exe())
                .current_dir(root())
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::inherit())
                .spawn()
                .expect("start the MuJoCo driver");
            Proc(child)
        }
    }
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
