//! The live view: a ratatui screen refreshed a few times per second when stdout is a
//! terminal, or one compact status line per second otherwise (as in CI).
//!
//! - [`screen`]: what the screen shows and where ([`screen::render`], pure, tested on
//!   ratatui's `TestBackend`), and the short histories it plots ([`screen::History`]);
//! - [`tui`]: the terminal while the view owns it ([`Tui`]): nothing else of the
//!   process writes to it (stdout and stderr go to `monitor.log` in the run folder),
//!   restored on exit, on Ctrl-C and on a panic;
//! - [`logs`]: the latest lines of the run folder's logs, for the log pane.
//!
//! The screen leaves the terminal in cooked mode (only echo is turned off), so Ctrl-C
//! still raises SIGINT for the whole foreground process group, as the launcher expects.

pub mod logs;
pub mod screen;
pub mod tui;

pub use screen::{History, Screen, render};
pub use tui::Tui;

use crate::aggregate::{Aggregator, LatencyKind};
use contract::wire::{Status, TelemetryFlags, phase};
use std::io::{self, IsTerminal};

/// What the view shows besides the aggregation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LiveInfo {
    /// Seconds since the monitor started.
    pub elapsed_s: f64,
    /// Telemetry samples per second over the last second (the tick rate, Hz).
    pub tick_rate_hz: f64,
    /// The run folder.
    pub run_dir: String,
    /// The run prefix.
    pub prefix: String,
    /// The deadline of a tick (ns): its release plus this (0: unknown).
    pub deadline_ns: u64,
}

fn us(ns: u64) -> String {
    let u = ns as f64 / 1e3;
    if u >= 1000.0 { format!("{:.1}ms", u / 1e3) } else { format!("{u:.0}us") }
}

/// Name of a controller phase.
pub fn phase_name(p: u32) -> &'static str {
    match p {
        phase::WAITING => "waiting",
        phase::APPROACH => "approach",
        phase::RUNNING => "running",
        phase::HOLDING => "holding",
        phase::FINISHED => "finished",
        _ => "unknown",
    }
}

/// What a controller phase means, in words.
pub fn phase_words(p: u32) -> &'static str {
    match p {
        phase::WAITING => "waiting for the hardware's first state",
        phase::APPROACH => "approaching the start of the task",
        phase::RUNNING => "running the task",
        phase::HOLDING => "holding still (hardware lost, or an operator's hold)",
        phase::FINISHED => "finished",
        _ => "unknown phase",
    }
}

/// The telemetry flags set in `f`, in words (`none` for none; `FINAL` is not named).
pub fn telemetry_flag_words(f: TelemetryFlags) -> String {
    let words = [
        (TelemetryFlags::DEADLINE_MISS, "deadline missed"),
        (TelemetryFlags::OVERRUN, "releases skipped"),
        (TelemetryFlags::HARDWARE_LOST, "no fresh state from the hardware"),
        (TelemetryFlags::STATE_REJECTED, "newest state rejected"),
        (TelemetryFlags::LIMIT_CLAMPED, "a joint reference clamped to its limit"),
        (TelemetryFlags::HARDWARE_SAFE_STOP, "hardware in safe stop"),
        (TelemetryFlags::TRACKING_UNKNOWN, "tracking error unknown"),
        (TelemetryFlags::JOINT_MOVE, "joint-space move"),
    ];
    join_words(words.iter().filter(|(b, _)| f.contains(*b)).map(|(_, w)| *w))
}

/// The hardware status flags set in `s`, in words (`none` for none).
pub fn status_words(s: Status) -> String {
    let words = [
        (Status::SAFE_STOP, "safe stop"),
        (Status::WATCHDOG, "watchdog tripped"),
        (Status::FAULT, "fault"),
        (Status::CONTACT, "in contact"),
        (Status::COMMAND_REJECTED, "a command rejected"),
        (Status::SATURATED, "torque saturated"),
        (Status::WAITING, "waiting for a command"),
    ];
    join_words(words.iter().filter(|(b, _)| s.contains(*b)).map(|(_, w)| *w))
}

fn join_words<'a>(it: impl Iterator<Item = &'a str>) -> String {
    let v: Vec<&str> = it.collect();
    if v.is_empty() { "none".into() } else { v.join(", ") }
}

/// Names of the state status flags set in `s`.
pub fn status_names(s: Status) -> String {
    s.names()
}

/// Names of the telemetry flags set in `f`.
pub fn telemetry_flag_names(f: TelemetryFlags) -> String {
    f.names()
}

/// The compact status line (printed once per second when stdout is not a terminal).
pub fn status_line(agg: &Aggregator, live: &LiveInfo) -> String {
    let lat = |k: LatencyKind| {
        let s = agg.summary(k);
        format!("{}/{}/{}/{}", us(s.p50_ns), us(s.p99_ns), us(s.p999_ns), us(s.max_ns))
    };
    let unknown = TelemetryFlags::TRACKING_UNKNOWN | TelemetryFlags::HARDWARE_LOST;
    let (phase, err_now) = match agg.last_telemetry() {
        Some(t) if !t.flags.intersects(unknown) && t.tracking_error_m.is_finite() => {
            (phase_name(t.phase), format!("{:.3} mm", t.tracking_error_m * 1e3))
        }
        Some(t) => (phase_name(t.phase), "unknown".into()),
        None => ("no-telemetry", "unknown".into()),
    };
    // The report's figures (running ticks), beside the instantaneous error.
    let tr = agg.tracking();
    let (force, st) = match agg.last_state() {
        Some(s) => {
            let w = &s.wrench;
            ((w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt(), status_names(s.status))
        }
        None => (0.0, "no-state".into()),
    };
    format!(
        "[monitor {:.0}s] {phase} ticks {} ({:.0} Hz) | p50/p99/p99.9/max wake {} compute {} rt {} cmd {} | misses {} overruns {} | tip error now {err_now}, running max {:.3} rms {:.3} mm | F {:.2} N | {st} | rejected {} missed {}",
        live.elapsed_s,
        agg.ticks(),
        live.tick_rate_hz,
        lat(LatencyKind::Wake),
        lat(LatencyKind::Compute),
        lat(LatencyKind::RoundTrip),
        lat(LatencyKind::CommandDelivery),
        agg.deadline_misses(),
        agg.overruns(),
        tr.max() * 1e3,
        tr.rms() * 1e3,
        force,
        agg.rejected_samples(),
        agg.monitor_missed(),
    )
}

/// How the monitor shows progress.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ViewMode {
    /// The live screen when stdout is a terminal, else one line per second.
    Auto,
    /// The live screen.
    Tui,
    /// One status line per second.
    Line,
    /// Nothing until the report.
    None,
}

impl ViewMode {
    /// Resolve `Auto` against stdout.
    pub fn resolve(self) -> ViewMode {
        match self {
            ViewMode::Auto if io::stdout().is_terminal() => ViewMode::Tui,
            ViewMode::Auto => ViewMode::Line,
            other => other,
        }
    }
}
