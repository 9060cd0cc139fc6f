//! The live view: a ratatui screen refreshed a few times per second when stdout is a
//! terminal, or one compact status line per second otherwise (as in CI).
//!
//! The screen leaves the terminal in cooked mode (only echo is turned off), so Ctrl-C
//! still raises SIGINT for the whole foreground process group, as the launcher expects.

use crate::aggregate::{Aggregator, LatencyKind};
use contract::wire::{Status, TelemetryFlags, phase};
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Cell, Paragraph, Row, Table};
use std::io::{self, IsTerminal, Stdout};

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
    let (phase, err_mm) = match agg.last_telemetry() {
        Some(t) => (phase_name(t.phase), t.tracking_error_m * 1e3),
        None => ("no-telemetry", 0.0),
    };
    let (force, st) = match agg.last_state() {
        Some(s) => {
            let w = &s.wrench;
            ((w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt(), status_names(s.status))
        }
        None => (0.0, "no-state".into()),
    };
    format!(
        "[monitor {:.0}s] {phase} ticks {} ({:.0} Hz) | p50/p99/p99.9/max wake {} compute {} rt {} cmd {} | misses {} overruns {} | err {:.3} mm | F {:.2} N | {st} | rejected {} missed {}",
        live.elapsed_s,
        agg.ticks(),
        live.tick_rate_hz,
        lat(LatencyKind::Wake),
        lat(LatencyKind::Compute),
        lat(LatencyKind::RoundTrip),
        lat(LatencyKind::CommandDelivery),
        agg.deadline_misses(),
        agg.overruns(),
        err_mm,
        force,
        agg.rejected_samples(),
        agg.monitor_missed(),
    )
}

/// Draw the live screen into `frame`.
pub fn render(frame: &mut Frame, agg: &Aggregator, live: &LiveInfo) {
    let n = agg.check().joints();
    let [top, lat, joints, bottom] = Layout::vertical([
        Constraint::Length(4),
        Constraint::Length(LatencyKind::ALL.len() as u16 + 3),
        Constraint::Length(n as u16 + 3),
        Constraint::Min(5),
    ])
    .areas(frame.area());

    let bold = Style::default().add_modifier(Modifier::BOLD);
    let (phase, tflags, t_s) = match agg.last_telemetry() {
        Some(t) => (phase_name(t.phase), telemetry_flag_names(t.flags), t.t_s),
        None => ("no telemetry yet", "-".into(), 0.0),
    };
    let misses = agg.deadline_misses();
    let miss_style = if misses > 0 { Style::default().fg(Color::Red) } else { Style::default().fg(Color::Green) };
    let header = vec![
        Line::from(vec![
            Span::styled("rtbot monitor ", bold),
            Span::raw(format!("prefix {}  run {}  up {:.0} s  ", live.prefix, live.run_dir, live.elapsed_s)),
            Span::raw("(Ctrl-C ends the run and writes the report)"),
        ]),
        Line::from(vec![
            Span::raw(format!(
                "phase {phase}  t {t_s:.2} s  ticks {}  rate {:.0} Hz  ",
                agg.ticks(),
                live.tick_rate_hz
            )),
            Span::styled(format!("deadline misses {misses}"), miss_style),
            Span::raw(format!("  overruns {}  flags {tflags}", agg.overruns())),
        ]),
    ];
    frame.render_widget(Paragraph::new(header).block(Block::default().borders(Borders::BOTTOM)), top);

    let rows: Vec<Row> = LatencyKind::ALL
        .iter()
        .map(|&k| {
            let s = agg.summary(k);
            let iv = agg.interval_histogram(k);
            Row::new(vec![
                Cell::from(k.name()),
                Cell::from(s.count.to_string()),
                Cell::from(us(s.p50_ns)),
                Cell::from(us(s.p99_ns)),
                Cell::from(us(s.p999_ns)),
                Cell::from(us(s.max_ns)),
                Cell::from(if iv.is_empty() { "-".into() } else { us(iv.max()) }),
            ])
        })
        .collect();
    let widths = [
        Constraint::Length(18),
        Constraint::Length(10),
        Constraint::Length(10),
        Constraint::Length(10),
        Constraint::Length(10),
        Constraint::Length(10),
        Constraint::Length(12),
    ];
    let table = Table::new(rows, widths)
        .header(Row::new(vec!["latency", "count", "p50", "p99", "p99.9", "max", "max (last s)"]).style(bold))
        .block(Block::default().borders(Borders::ALL).title("latency (whole run)"));
    frame.render_widget(table, lat);

    let names = agg.check().joint_names();
    let jrows: Vec<Row> = (0..n)
        .map(|i| {
            let (qd, q, tau) = match agg.last_telemetry() {
                Some(t) => (t.q_d[i].to_degrees(), t.q[i].to_degrees(), t.tau[i]),
                None => (0.0, 0.0, 0.0),
            };
            let applied = agg.last_state().map_or(0.0, |s| s.tau_applied[i]);
            Row::new(vec![
                Cell::from(names.get(i).cloned().unwrap_or_else(|| format!("j{}", i + 1))),
                Cell::from(format!("{qd:9.3}")),
                Cell::from(format!("{q:9.3}")),
                Cell::from(format!("{tau:9.2}")),
                Cell::from(format!("{applied:9.2}")),
            ])
        })
        .collect();
    let jw = [
        Constraint::Length(14),
        Constraint::Length(12),
        Constraint::Length(12),
        Constraint::Length(12),
        Constraint::Length(14),
    ];
    let jt = Table::new(jrows, jw)
        .header(Row::new(vec!["joint", "q_d (deg)", "q (deg)", "tau (N m)", "applied (N m)"]).style(bold))
        .block(Block::default().borders(Borders::ALL).title("joints"));
    frame.render_widget(jt, joints);

    let (err_mm, force) = match agg.last_telemetry() {
        Some(t) => (t.tracking_error_m * 1e3, t.force),
        None => (0.0, [0.0; 3]),
    };
    let st = agg.last_state().map_or_else(|| "no state yet".to_string(), |s| status_names(s.status));
    let safe = agg.last_state().is_some_and(|s| s.status.contains(Status::SAFE_STOP));
    let tr = agg.tracking();
    let cf = agg.contact_force();
    let lines = vec![
        Line::from(format!(
            "tracking error {err_mm:.4} mm (running: max {:.4} mm, RMS {:.4} mm)",
            tr.max() * 1e3,
            tr.rms() * 1e3
        )),
        Line::from(format!(
            "contact force [{:.2}, {:.2}, {:.2}] N (in contact: mean {:.3} N, std {:.3} N, {} states)",
            force[0],
            force[1],
            force[2],
            cf.mean(),
            cf.std(),
            cf.n
        )),
        Line::from(vec![
            Span::raw("hardware status "),
            Span::styled(st, if safe { Style::default().fg(Color::Red) } else { Style::default() }),
            Span::raw(format!(
                "  safe stops {}  commands rejected {}  states rejected {}",
                agg.safe_stop_events(),
                agg.hardware_rejected_commands(),
                agg.controller_rejected_states()
            )),
        ]),
        Line::from(format!(
            "monitor: rejected {}  missed (gaps) {}  missed before attach {}",
            agg.rejected_samples(),
            agg.monitor_missed(),
            agg.missed_before_attach()
        )),
    ];
    frame.render_widget(
        Paragraph::new(lines).block(Block::default().borders(Borders::ALL).title("task and safety")),
        bottom,
    );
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

/// The live screen on stdout (alternate screen, cursor hidden, echo off); restored on drop.
pub struct Tui {
    terminal: ratatui::Terminal<ratatui::backend::CrosstermBackend<Stdout>>,
    saved: Option<libc::termios>,
    notes: Vec<String>,
}

impl Tui {
    /// Take over the terminal.
    pub fn start() -> io::Result<Tui> {
        use ratatui::crossterm::{cursor, execute, terminal};
        let saved = disable_echo();
        let mut out = io::stdout();
        execute!(out, terminal::EnterAlternateScreen, cursor::Hide)?;
        let terminal = ratatui::Terminal::new(ratatui::backend::CrosstermBackend::new(out))?;
        Ok(Tui { terminal, saved, notes: Vec::new() })
    }

    /// A line of the monitor's own to show (the newest few are kept).
    pub fn note(&mut self, line: &str) {
        if self.notes.len() >= 32 {
            self.notes.remove(0);
        }
        self.notes.push(line.to_string());
    }

    /// Redraw.
    pub fn draw(&mut self, agg: &Aggregator, live: &LiveInfo) -> io::Result<()> {
        self.terminal.draw(|f| render(f, agg, live)).map(|_| ())
    }
}

impl Drop for Tui {
    fn drop(&mut self) {
        use ratatui::crossterm::{cursor, execute, terminal};
        let _ = execute!(io::stdout(), terminal::LeaveAlternateScreen, cursor::Show);
        if let Some(t) = self.saved {
            // SAFETY: restoring the attributes read from the same descriptor.
            unsafe { libc::tcsetattr(libc::STDIN_FILENO, libc::TCSANOW, &t) };
        }
    }
}

/// Turn off echo and line buffering on stdin (keeping ISIG, so Ctrl-C still signals);
/// returns the previous settings, or `None` if stdin is not a terminal.
fn disable_echo() -> Option<libc::termios> {
    if !io::stdin().is_terminal() {
        return None;
    }
    // SAFETY: termios is plain data; tcgetattr fills it for a valid descriptor.
    unsafe {
        let mut t: libc::termios = std::mem::zeroed();
        if libc::tcgetattr(libc::STDIN_FILENO, &mut t) != 0 {
            return None;
        }
        let saved = t;
        t.c_lflag &= !(libc::ECHO | libc::ICANON);
        if libc::tcsetattr(libc::STDIN_FILENO, libc::TCSANOW, &t) != 0 {
            return None;
        }
        Some(saved)
    }
}
