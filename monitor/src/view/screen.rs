//! What the live screen shows and where. [`render`] is pure: it draws a [`Screen`]
//! (the figures of the report as it stands, the verdict so far, the latest samples,
//! short histories, the logs) into a ratatui frame of any size.
//!
//! Top to bottom: the header (run, phase and flags in words), the verdict so far with
//! its reasons, what each process got (core, policy, memory lock, dma latency), the
//! latencies (p50 .. p99.99, max, the max as a share of the deadline, and a bar per
//! second of that second's max on a log scale from 1 us to the deadline: [`bar_eighths`]),
//! the tip error and the contact force as time plots, the joints, and side by side the
//! newest deadline misses with the safety counters and the log pane.
//!
//! A terminal too narrow for a header line wraps it between its parts (none is cut). A
//! title or process line too wide shortens its words, then drops whole figures or parts
//! from its end ([`fit_title`]): a number is never cut. One too narrow for the latency
//! bars leaves them out. One too short for all of it drops the joints, then the plots,
//! then the process lines. The last line then names what is hidden or left out. Below
//! [`MIN_WIDTH`] x [`MIN_HEIGHT`] only a short summary is shown.

use super::logs::Logs;
use super::{LiveInfo, phase_name, phase_words, status_words, telemetry_flag_words};
use crate::aggregate::{Aggregator, DeadlineMiss, LatencyKind, LatencySummary};
use crate::report::{ProcessReport, Report, Verdict};
use crate::verdict::{Judgement, VerdictRules};
use contract::wire::{StateSample, TelemetrySample, phase};
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{
    Axis, Block, Borders, Cell, Chart, Dataset, GraphType, Paragraph, Row, Sparkline, SparklineBar, Table, Wrap,
};
use std::collections::VecDeque;

/// Below this width (columns) only a summary is shown.
pub const MIN_WIDTH: u16 = 72;
/// Below this height (lines) only a summary is shown.
pub const MIN_HEIGHT: u16 = 16;

/// Seconds kept by the histories.
pub const HISTORY_S: usize = 60;
/// Samples per second of the time plots (one per redraw).
pub const PLOT_HZ: usize = 4;

const VERDICT_H: u16 = 2;
const PROCESSES_H: u16 = 3;
const LATENCY_H: u16 = LatencyKind::ALL.len() as u16 + 3;
const PLOTS_H: u16 = 9;
const BOTTOM_MIN_H: u16 = 5;
/// The latency bars are left out below this many columns (seconds).
pub const SPARK_MIN_W: u16 = 8;
/// Deadline misses listed by the view (the newest; the report lists the first 1000).
pub const MISSES_SHOWN: usize = crate::aggregate::NEWEST_MISSES_KEEP;

/// Short histories for the sparklines and the time plots.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct History {
    /// Per latency (in [`LatencyKind::ALL`] order), the max of each one-second interval (ns).
    pub latency_max_ns: [VecDeque<u64>; 5],
    /// `(monitor time s, tip error mm)` of running ticks with a known error.
    pub tip_error_mm: VecDeque<(f64, f64)>,
    /// `(monitor time s, |f| N)` of the newest state.
    pub force_n: VecDeque<(f64, f64)>,
}

fn keep<T>(q: &mut VecDeque<T>, v: T, n: usize) {
    if q.len() >= n {
        q.pop_front();
    }
    q.push_back(v);
}

impl History {
    /// The end of a one-second interval: its max of each latency (before the reset).
    pub fn on_interval(&mut self, agg: &Aggregator) {
        for (i, k) in LatencyKind::ALL.iter().enumerate() {
            let h = agg.interval_histogram(*k);
            keep(&mut self.latency_max_ns[i], if h.is_empty() { 0 } else { h.max() }, HISTORY_S);
        }
    }

    /// A redraw at `t_s`: the newest tip error (running, known) and contact force.
    pub fn on_draw(&mut self, agg: &Aggregator, t_s: f64) {
        let n = HISTORY_S * PLOT_HZ;
        if let Some(t) = agg.last_telemetry()
            && t.phase == phase::RUNNING
            && !t.flags.contains(contract::wire::TelemetryFlags::TRACKING_UNKNOWN)
        {
            keep(&mut self.tip_error_mm, (t_s, t.tracking_error_m * 1e3), n);
        }
        if let Some(s) = agg.last_state() {
            keep(&mut self.force_n, (t_s, norm(&s.wrench)), n);
        }
    }
}

fn norm(w: &[f64]) -> f64 {
    (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt()
}

/// Everything one frame shows.
pub struct Screen {
    /// Run, time, rate, deadline.
    pub live: LiveInfo,
    /// The report as it stands: every figure shown is the one the report gives.
    pub report: Report,
    /// The verdict so far ([`crate::verdict::judge_so_far`]).
    pub so_far: Judgement,
    /// The verdict's rules (limits drawn on the plots).
    pub rules: Option<VerdictRules>,
    /// The newest tick's telemetry.
    pub telemetry: Option<TelemetrySample>,
    /// The newest state.
    pub state: Option<StateSample>,
    /// Joint names.
    pub joint_names: Vec<String>,
    /// The newest deadline misses, oldest first (at most [`MISSES_SHOWN`]).
    pub newest_misses: Vec<DeadlineMiss>,
    /// The histories.
    pub history: History,
    /// The logs.
    pub logs: Logs,
}

impl Screen {
    /// A screen of `report` (before the first sample) with `logs`.
    pub fn new(report: Report, logs: Logs) -> Screen {
        Screen {
            live: LiveInfo::default(),
            report,
            so_far: Judgement { verdict: Verdict::Fail, reasons: Vec::new(), deadline_verdict: Verdict::Fail },
            rules: None,
            telemetry: None,
            state: None,
            joint_names: Vec::new(),
            newest_misses: Vec::new(),
            history: History::default(),
            logs,
        }
    }

    /// Take the newest of `agg`, with the report and the verdict so far built from it.
    pub fn update(&mut self, agg: &Aggregator, report: Report, so_far: Judgement, live: &LiveInfo) {
        self.report = report;
        self.so_far = so_far;
        self.live = live.clone();
        self.telemetry = agg.last_telemetry().copied();
        self.state = agg.last_state().copied();
        self.newest_misses.clear();
        self.newest_misses.extend(agg.newest_deadline_misses().copied());
        if self.joint_names.is_empty() {
            self.joint_names = agg.check().joint_names().to_vec();
        }
        self.history.on_draw(agg, live.elapsed_s);
        self.logs.poll();
    }
}

/// A duration in us or ms.
pub fn us(ns: u64) -> String {
    let u = ns as f64 / 1e3;
    if u >= 1000.0 {
        format!("{:.2}ms", u / 1e3)
    } else if u >= 10.0 || ns == 0 {
        format!("{u:.0}us")
    } else {
        format!("{u:.1}us")
    }
}

fn bold() -> Style {
    Style::default().add_modifier(Modifier::BOLD)
}

fn red() -> Style {
    Style::default().fg(Color::Red)
}

fn green() -> Style {
    Style::default().fg(Color::Green)
}

/// The sections that may be left out, in the order they are dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Optional {
    Joints,
    Plots,
    Processes,
}

impl Optional {
    fn name(self) -> &'static str {
        match self {
            Optional::Joints => "joints",
            Optional::Plots => "plots",
            Optional::Processes => "process lines",
        }
    }
}

/// What a terminal of some width leaves out of each section (names for the hidden line).
struct Cuts {
    processes: Vec<&'static str>,
    plots: Vec<&'static str>,
    sparklines: bool,
    /// The columns the view needs to leave nothing out.
    needs_w: u16,
}

impl Cuts {
    fn of(s: &Screen, width: u16) -> Cuts {
        let mut processes = Vec::new();
        let mut needs_w = LAT_TEXT_W + 2 + SPARK_MIN_W;
        for (_, p) in process_rows(s) {
            let (_, dropped) = process_line(p, width);
            needs_w = needs_w.max(PROC_LABEL_W + process_parts(p).join(" · ").chars().count() as u16);
            add_names(&mut processes, &dropped);
        }
        let mut plots = Vec::new();
        for ((_, dropped), full) in plot_titles(s, width).into_iter().zip(plot_titles(s, u16::MAX / 4)) {
            add_names(&mut plots, &dropped);
            needs_w = needs_w.max(2 * (text_w(&full.0) + 2));
        }
        Cuts { processes, plots, sparklines: spark_width(width) < SPARK_MIN_W, needs_w }
    }

    /// What is left out of the sections `shown`.
    fn names(&self, shown: &[Optional]) -> Vec<&'static str> {
        let mut v = Vec::new();
        if shown.contains(&Optional::Processes) {
            v.extend(&self.processes);
        }
        if self.sparklines {
            v.push("latency bars");
        }
        if shown.contains(&Optional::Plots) {
            v.extend(&self.plots);
        }
        v
    }
}

fn add_names(to: &mut Vec<&'static str>, names: &[&'static str]) {
    for n in names {
        if !to.contains(n) {
            to.push(n);
        }
    }
}

fn text_w(t: &str) -> u16 {
    Span::raw(t).width() as u16
}

/// Draw `s` into `frame`.
pub fn render(frame: &mut Frame, s: &Screen) {
    let area = frame.area();
    if area.width < MIN_WIDTH || area.height < MIN_HEIGHT {
        return render_summary(frame, s, area);
    }
    let head = header_lines(s, area.width);
    let header_h = head.len() as u16;
    let joints_h = s.joint_names.len() as u16 + 3;
    let cuts = Cuts::of(s, area.width);
    let mut shown = vec![Optional::Processes, Optional::Plots, Optional::Joints];
    let height = |shown: &[Optional], hidden_rows: u16| {
        let opt: u16 = shown
            .iter()
            .map(|o| match o {
                Optional::Joints => joints_h,
                Optional::Plots => PLOTS_H,
                Optional::Processes => PROCESSES_H,
            })
            .sum();
        header_h + VERDICT_H + LATENCY_H + BOTTOM_MIN_H + opt + hidden_rows
    };
    let full = height(&shown, 0);
    while height(&shown, hidden_lines(area, &shown, &cuts, full).len() as u16) > area.height && !shown.is_empty() {
        shown.pop();
    }
    let hidden = hidden_lines(area, &shown, &cuts, full);
    let on = |o| shown.contains(&o);
    let mut c = vec![Constraint::Length(header_h), Constraint::Length(VERDICT_H)];
    c.push(Constraint::Length(if on(Optional::Processes) { PROCESSES_H } else { 0 }));
    c.push(Constraint::Length(LATENCY_H));
    c.push(Constraint::Length(if on(Optional::Plots) { PLOTS_H } else { 0 }));
    c.push(Constraint::Length(if on(Optional::Joints) { joints_h } else { 0 }));
    c.push(Constraint::Min(BOTTOM_MIN_H));
    c.push(Constraint::Length(hidden.len() as u16));
    let r = Layout::vertical(c).split(area);
    frame.render_widget(Paragraph::new(head), r[0]);
    verdict(frame, s, r[1]);
    if on(Optional::Processes) {
        processes(frame, s, r[2]);
    }
    latency(frame, s, r[3]);
    if on(Optional::Plots) {
        plots(frame, s, r[4]);
    }
    if on(Optional::Joints) {
        joints(frame, s, r[5]);
    }
    bottom(frame, s, r[6]);
    if !hidden.is_empty() {
        frame.render_widget(Paragraph::new(hidden).style(Style::default().fg(Color::Yellow)), r[7]);
    }
}

/// The last rows when a terminal `area` leaves something out (none when it does not):
/// `hidden (terminal WxH, the view needs ...): what`, wrapped between words. `full` is
/// the height of the whole layout (lines).
fn hidden_lines(area: Rect, shown: &[Optional], cuts: &Cuts, full: u16) -> Vec<Line<'static>> {
    let mut hidden: Vec<&str> = [Optional::Processes, Optional::Plots, Optional::Joints]
        .into_iter()
        .filter(|o| !shown.contains(o))
        .map(Optional::name)
        .collect();
    let cut = cuts.names(shown);
    let needs = match (hidden.is_empty(), cut.is_empty()) {
        (true, true) => return Vec::new(),
        (false, false) => format!("{} columns and {full} lines", cuts.needs_w),
        (false, true) => format!("{full} lines"),
        (true, false) => format!("{} columns", cuts.needs_w),
    };
    hidden.extend(cut);
    let text =
        format!("hidden (terminal {}x{}, the view needs {needs}): {}", area.width, area.height, hidden.join(", "));
    wrap_words(&text, area.width).into_iter().map(Line::from).collect()
}

/// `text` in rows at most `width` wide, broken between words (a word wider than a row
/// is broken at the width).
fn wrap_words(text: &str, width: u16) -> Vec<String> {
    let parts = text.split(' ').map(|w| vec![Span::raw(w.to_string())]).collect();
    let rows = pack_with(parts, width, " ");
    rows.into_iter().map(|l| l.spans.iter().map(|s| s.content.as_ref()).collect()).collect()
}

/// A terminal below the minimum: the essentials, and what to do.
fn render_summary(frame: &mut Frame, s: &Screen, area: Rect) {
    let rep = &s.report;
    let ph = s.telemetry.map_or("no telemetry yet", |t| phase_name(t.phase));
    let lines = vec![
        Line::from(Span::styled("rtbot monitor", bold())),
        Line::from(format!("{ph} · ticks {} · misses {}", rep.ticks, rep.deadline_misses)),
        verdict_line(s),
        Line::from(format!(
            "terminal {}x{} is smaller than the view's {MIN_WIDTH}x{MIN_HEIGHT}: latencies, plots, processes, misses and logs are hidden; enlarge it to see them",
            area.width, area.height
        )),
    ];
    frame.render_widget(Paragraph::new(lines).wrap(Wrap { trim: true }), area);
}

/// The header's three lines, each a list of parts, packed into rows of `width`.
fn header_lines(s: &Screen, width: u16) -> Vec<Line<'static>> {
    let (live, rep) = (&s.live, &s.report);
    let (ph, words, t_s, flags) = match &s.telemetry {
        Some(t) => (phase_name(t.phase), phase_words(t.phase), t.t_s, telemetry_flag_words(t.flags)),
        None => ("-", "no telemetry yet", 0.0, "none".into()),
    };
    let hw = s.state.map_or_else(|| "no state yet".to_string(), |st| status_words(st.status));
    let misses =
        Span::styled(format!("misses {}", rep.deadline_misses), if rep.deadline_misses > 0 { red() } else { green() });
    let raw = |t: String| vec![Span::raw(t)];
    let title = vec![
        vec![Span::styled("rtbot monitor", bold()), Span::raw(format!("  prefix {}", live.prefix))],
        raw(format!("folder {}", live.run_dir)),
        raw(format!("up {:.0} s", live.elapsed_s)),
        raw("Ctrl-C ends the run and writes the report".into()),
    ];
    let run = vec![
        vec![Span::raw("phase "), Span::styled(ph, bold()), Span::raw(format!(" ({words})"))],
        raw(format!("t {t_s:.2} of {} s", rep.planned_duration_s)),
        raw(format!("ticks {}", rep.ticks)),
        raw(format!("{:.0} Hz", live.tick_rate_hz)),
        raw(format!("deadline {}", us(live.deadline_ns))),
        vec![misses],
        raw(format!("overruns {}", rep.overruns)),
    ];
    let status = vec![raw(format!("controller flags: {flags}")), raw(format!("hardware: {hw}"))];
    [title, run, status].into_iter().flat_map(|parts| pack(parts, width)).collect()
}

/// `parts` joined by ` · ` into rows at most `width` wide, each part whole on one row
/// (a part wider than `width` alone is broken at the width).
fn pack(parts: Vec<Vec<Span<'static>>>, width: u16) -> Vec<Line<'static>> {
    pack_with(parts, width, " · ")
}

/// [`pack`] with the separator `sep`.
fn pack_with(parts: Vec<Vec<Span<'static>>>, width: u16, sep: &'static str) -> Vec<Line<'static>> {
    let width = usize::from(width.max(1));
    let sep_w = sep.chars().count();
    let mut rows: Vec<Vec<Span<'static>>> = vec![Vec::new()];
    let mut used = 0;
    for part in parts {
        let w: usize = part.iter().map(Span::width).sum();
        if used > 0 && used + sep_w + w <= width {
            rows.last_mut().expect("a row").push(Span::raw(sep));
            used += sep_w;
        } else if used > 0 {
            rows.push(Vec::new());
            used = 0;
        }
        for span in part {
            for piece in break_span(span, width.saturating_sub(used), width) {
                if used > 0 && used + piece.width() > width {
                    rows.push(Vec::new());
                    used = 0;
                }
                used += piece.width();
                rows.last_mut().expect("a row").push(piece);
            }
        }
    }
    rows.into_iter().map(Line::from).collect()
}

/// `span` in pieces: the first at most `first` wide, the others at most `width`.
fn break_span(span: Span<'static>, first: usize, width: usize) -> Vec<Span<'static>> {
    if span.width() <= first {
        return vec![span];
    }
    let (mut out, mut cur, mut room) = (Vec::new(), String::new(), first);
    for ch in span.content.chars() {
        let w = Span::raw(ch.to_string()).width();
        if w > room && !cur.is_empty() {
            out.push(Span::styled(std::mem::take(&mut cur), span.style));
            room = width;
        }
        cur.push(ch);
        room = room.saturating_sub(w);
    }
    if !cur.is_empty() {
        out.push(Span::styled(cur, span.style));
    }
    out
}

fn verdict_line(s: &Screen) -> Line<'static> {
    let j = &s.so_far;
    let final_seen = s.report.stop_cause.is_some();
    let label = if final_seen { "verdict" } else { "so far" };
    let (word, style) = match j.verdict {
        Verdict::Pass => ("PASS", green().add_modifier(Modifier::BOLD)),
        Verdict::Fail => ("FAIL", red().add_modifier(Modifier::BOLD)),
    };
    let tail = if !j.reasons.is_empty() {
        format!(": {}", j.reasons.join("; "))
    } else if final_seen {
        " (the controller ended the run)".into()
    } else {
        " (how the run ends and its coverage are judged at its end)".into()
    };
    Line::from(vec![Span::raw(format!("{label} ")), Span::styled(word, style), Span::raw(tail)])
}

fn verdict(frame: &mut Frame, s: &Screen, area: Rect) {
    frame.render_widget(Paragraph::new(verdict_line(s)).wrap(Wrap { trim: true }), area);
}

/// Width of a process line's name column.
const PROC_LABEL_W: u16 = 11;

/// A process's parts: pid, core, policy, memory lock, dma latency (in the order they
/// are dropped from the end when the line is too wide).
fn process_parts(p: Option<&ProcessReport>) -> Vec<String> {
    let Some(p) = p else { return vec!["not seen yet".into()] };
    let core = p.core.map_or("not pinned".to_string(), |c| format!("core {c}"));
    let policy = if p.policy == "SCHED_FIFO" { format!("SCHED_FIFO {}", p.priority) } else { p.policy.clone() };
    vec![
        format!("pid {}", p.pid),
        core,
        policy,
        format!("memory {}", if p.memory_locked { "locked" } else { "not locked" }),
        format!("dma latency {}", if p.dma_latency_held { "held at 0" } else { "not held" }),
    ]
}

const PROCESS_PART_NAMES: [&str; 5] = ["pid", "core", "policy", "memory lock", "dma latency"];

/// A process line that fits `width` (its name column included): whole parts, those
/// that do not fit dropped from the end; returns the names of those dropped.
fn process_line(p: Option<&ProcessReport>, width: u16) -> (String, Vec<&'static str>) {
    let parts = process_parts(p);
    let room = usize::from(width.saturating_sub(PROC_LABEL_W));
    for n in (1..=parts.len()).rev() {
        let t = parts[..n].join(" · ");
        if Span::raw(t.as_str()).width() <= room || n == 1 {
            let dropped = if p.is_some() { PROCESS_PART_NAMES[n..].to_vec() } else { Vec::new() };
            return (t, dropped);
        }
    }
    (String::new(), Vec::new())
}

fn process_rows(s: &Screen) -> [(&'static str, Option<&ProcessReport>); 3] {
    let m = &s.report.machine;
    [("controller", m.controller.as_ref()), ("hardware", m.hardware.as_ref()), ("monitor", m.monitor.as_ref())]
}

fn processes(frame: &mut Frame, s: &Screen, area: Rect) {
    let lines: Vec<Line> = process_rows(s)
        .into_iter()
        .map(|(name, p)| {
            let text = process_line(p, area.width).0;
            Line::from(vec![Span::styled(format!("{name:<11}"), bold()), Span::raw(text)])
        })
        .collect();
    frame.render_widget(Paragraph::new(lines), area);
}

/// The longest form of a title that fits `width` columns: one of `labels` (longest
/// first) followed by `figs` joined by `, `. The words of the label are shortened
/// before a figure is dropped, and figures are dropped whole from the end: a number is
/// never cut. Each figure is `(text, name)`; returns the title and the names of the
/// figures left out.
pub fn fit_title(labels: &[&str], figs: &[(String, &'static str)], width: u16) -> (String, Vec<&'static str>) {
    for n in (0..=figs.len()).rev() {
        let body: Vec<&str> = figs[..n].iter().map(|f| f.0.as_str()).collect();
        for label in labels {
            let t = format!("{label}{}", body.join(", "));
            if text_w(&t) <= width {
                return (t, figs[n..].iter().map(|f| f.1).collect());
            }
        }
    }
    (String::new(), figs.iter().map(|f| f.1).collect())
}

/// Column layout of the latency rows: name, six figures, share of the deadline.
const LAT_COLS: [usize; 8] = [17, 8, 8, 8, 8, 8, 8, 10];
/// Width of the latency rows' text.
const LAT_TEXT_W: u16 = 75;

fn latency_row(cells: [String; 8]) -> String {
    cells.iter().zip(LAT_COLS).map(|(c, w)| format!("{c:<w$}")).collect()
}

/// Columns left for the latency bars in a terminal `width` wide.
fn spark_width(width: u16) -> u16 {
    width.saturating_sub(2 + LAT_TEXT_W)
}

/// The height of a second's latency bar in eighths of a row (0 ..= 8): 0 for a second
/// without a value, else a log scale from 1 us (one eighth) to `deadline_ns` (a full
/// bar; more is full too). A 100 us max against a 1 ms deadline is 6 eighths, 10 us 3.
pub fn bar_eighths(max_ns: u64, deadline_ns: u64) -> u64 {
    if max_ns == 0 {
        return 0;
    }
    let top_us = (deadline_ns as f64 / 1e3).max(10.0);
    let v_us = (max_ns as f64 / 1e3).max(1.0);
    ((8.0 * v_us.ln() / top_us.ln()).ceil() as u64).clamp(1, 8)
}

fn latency(frame: &mut Frame, s: &Screen, area: Rect) {
    let d = s.live.deadline_ns;
    let bars = spark_width(area.width) >= SPARK_MIN_W;
    let labels: &[&str] = if bars {
        &[
            "latency (whole run) · bars: each second's max, log scale from 1 us to the deadline ",
            "latency (whole run) · bars: max per second, log, 1 us to ",
            "latency · bars: max/s, log, top ",
            "latency (whole run)",
        ]
    } else {
        &["latency (whole run)"]
    };
    let figs = if bars { vec![(us(d), "deadline")] } else { Vec::new() };
    let block = Block::default().borders(Borders::ALL).title(fit_title(labels, &figs, area.width.saturating_sub(2)).0);
    let inner = block.inner(area);
    frame.render_widget(block, area);
    let [left, right] = Layout::horizontal([Constraint::Length(LAT_TEXT_W), Constraint::Min(0)]).areas(inner);
    let head = ["latency", "p50", "p90", "p99", "p99.9", "p99.99", "max", "max/dl"].map(String::from);
    let mut lines = vec![Line::from(Span::styled(latency_row(head), bold()))];
    for k in LatencyKind::ALL {
        let l: &LatencySummary = s.report.latency(k);
        let share =
            if d > 0 && l.count > 0 { format!("{:.0} %", 100.0 * l.max_ns as f64 / d as f64) } else { "-".into() };
        let row = latency_row([
            k.name().into(),
            us(l.p50_ns),
            us(l.p90_ns),
            us(l.p99_ns),
            us(l.p999_ns),
            us(l.p9999_ns),
            us(l.max_ns),
            share,
        ]);
        let over = bound_by_deadline(k) && d > 0 && l.max_ns > d;
        lines.push(Line::from(Span::styled(row, if over { red() } else { Style::default() })));
    }
    frame.render_widget(Paragraph::new(lines), left);
    if bars {
        latency_bars(frame, s, right);
    }
}

/// Wake-up and compute come before the publish the deadline bounds, and so does the
/// command's delivery; the round trip and the state's age span a period by design.
fn bound_by_deadline(k: LatencyKind) -> bool {
    matches!(k, LatencyKind::Wake | LatencyKind::Compute | LatencyKind::CommandDelivery)
}

/// One row of bars per latency, the newest second on the right; a second over the
/// deadline is red (for the latencies the deadline bounds).
fn latency_bars(frame: &mut Frame, s: &Screen, right: Rect) {
    let d = s.live.deadline_ns;
    for (i, (k, h)) in LatencyKind::ALL.iter().zip(&s.history.latency_max_ns).enumerate() {
        let row = Rect { y: right.y + 1 + i as u16, height: 1, ..right };
        if row.y >= right.bottom() || row.width == 0 {
            break;
        }
        let data: Vec<SparklineBar> = h
            .iter()
            .skip(h.len().saturating_sub(row.width as usize))
            .map(|&v| {
                let over = bound_by_deadline(*k) && d > 0 && v > d;
                SparklineBar::from(bar_eighths(v, d)).style(if over { red() } else { green() })
            })
            .collect();
        frame.render_widget(Sparkline::default().data(data).max(8), row);
    }
}

fn time_plot<'a>(title: String, points: &'a [(f64, f64)], t_now: f64, limit: Option<f64>, unit: &str) -> Chart<'a> {
    let x0 = (t_now - HISTORY_S as f64).max(0.0);
    let top = points.iter().map(|p| p.1).fold(limit.unwrap_or(0.0), f64::max).max(1e-9) * 1.1;
    let ds = Dataset::default()
        .data(points)
        .graph_type(GraphType::Line)
        .marker(Marker::Braille)
        .style(Style::default().fg(Color::Cyan));
    Chart::new(vec![ds])
        .block(Block::default().borders(Borders::ALL).title(title))
        .x_axis(
            Axis::default()
                .bounds([x0, x0 + HISTORY_S as f64])
                .labels([format!("{x0:.0} s"), format!("{:.0} s", x0 + HISTORY_S as f64)]),
        )
        .y_axis(Axis::default().bounds([0.0, top]).labels(["0".to_string(), format!("{top:.2} {unit}")]))
}

/// The plots' titles for a terminal `width` wide ([`fit_title`]): the report's figures.
fn plot_titles(s: &Screen, width: u16) -> [(String, Vec<&'static str>); 2] {
    let [l, r] = plot_areas(Rect::new(0, 0, width, 1));
    let tr = &s.report.tracking;
    let mut tip = vec![
        (format!("max {:.3}", tr.ee_error_max_m * 1e3), "tip error max"),
        (format!("RMS {:.3}", tr.ee_error_rms_m * 1e3), "tip error RMS"),
    ];
    if let Some(r) = s.rules {
        tip.push((format!("limit {}", r.settings.max_tip_error_m * 1e3), "tip error limit"));
    }
    let cf = &s.report.contact_force;
    let mut force =
        vec![(format!("mean {:.3}", cf.mean_n), "force mean"), (format!("std {:.3}", cf.std_n), "force std")];
    let want = s.rules.map_or(0.0, |r| r.commanded_force_n);
    if want > 0.0 {
        force.push((format!("commanded {want}"), "commanded force"));
    }
    [
        fit_title(&["tip error (mm): ", "tip error mm: ", "tip mm: "], &tip, l.width.saturating_sub(2)),
        fit_title(&["force |f| (N) in contact: ", "force |f| (N): ", "|f| N: "], &force, r.width.saturating_sub(2)),
    ]
}

fn plot_areas(area: Rect) -> [Rect; 2] {
    Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(area)
}

fn plots(frame: &mut Frame, s: &Screen, area: Rect) {
    let [l, r] = plot_areas(area);
    let [(tip_title, _), (force_title, _)] = plot_titles(s, area.width);
    let tip: Vec<(f64, f64)> = s.history.tip_error_mm.iter().copied().collect();
    frame.render_widget(time_plot(tip_title, &tip, s.live.elapsed_s, None, "mm"), l);
    let want = s.rules.map_or(0.0, |r| r.commanded_force_n);
    let force: Vec<(f64, f64)> = s.history.force_n.iter().copied().collect();
    frame.render_widget(time_plot(force_title, &force, s.live.elapsed_s, (want > 0.0).then_some(want), "N"), r);
}

fn joints(frame: &mut Frame, s: &Screen, area: Rect) {
    let rows: Vec<Row> = s
        .joint_names
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let (qd, q, tau) =
                s.telemetry.map_or((0.0, 0.0, 0.0), |t| (t.q_d[i].to_degrees(), t.q[i].to_degrees(), t.tau[i]));
            let applied = s.state.map_or(0.0, |st| st.tau_applied[i]);
            Row::new(vec![
                Cell::from(name.clone()),
                Cell::from(format!("{qd:9.3}")),
                Cell::from(format!("{q:9.3}")),
                Cell::from(format!("{tau:9.2}")),
                Cell::from(format!("{applied:9.2}")),
            ])
        })
        .collect();
    let w = [14, 12, 12, 12, 14].map(Constraint::Length);
    let t = Table::new(rows, w)
        .header(Row::new(vec!["joint", "q_d (deg)", "q (deg)", "tau (N m)", "applied (N m)"]).style(bold()))
        .block(Block::default().borders(Borders::ALL).title("joints (newest tick)"));
    frame.render_widget(t, area);
}

fn misses_and_safety(s: &Screen, rows: usize) -> Vec<Line<'static>> {
    let rep = &s.report;
    let d = s.live.deadline_ns;
    let sf = &rep.safety;
    let mut lines = vec![
        Line::from(format!(
            "hardware: safe stops {} · commands rejected {}",
            sf.safe_stop_events, sf.rejected_commands
        )),
        Line::from(format!("controller: states rejected {} · stale {}", sf.rejected_states, sf.stale_states)),
        Line::from(format!(
            "monitor: rejected {} · missed {} · before attach {}",
            sf.rejected_samples, sf.monitor_missed, sf.missed_before_attach
        )),
        Line::from(Span::styled(format!("deadline misses: {} (newest first)", rep.deadline_misses), bold())),
    ];
    let room = rows.saturating_sub(lines.len());
    for m in s.newest_misses.iter().rev().take(room) {
        let late = m.publish_after_release_ns.saturating_sub(d);
        lines.push(Line::from(format!(
            "tick {} at {:.3} s: late {} (release +{})",
            m.tick,
            m.t_s,
            us(late),
            us(m.publish_after_release_ns)
        )));
    }
    if s.newest_misses.is_empty() {
        lines.push(Line::from("none"));
    }
    lines
}

fn bottom(frame: &mut Frame, s: &Screen, area: Rect) {
    let [l, r] = Layout::horizontal([Constraint::Percentage(45), Constraint::Percentage(55)]).areas(area);
    let b = Block::default().borders(Borders::ALL).title("misses and safety");
    let rows = b.inner(l).height as usize;
    frame.render_widget(Paragraph::new(misses_and_safety(s, rows)).block(b), l);
    let b =
        Block::default().borders(Borders::ALL).title("log (newest lines of controller.log, hardware.log, monitor.log)");
    let rows = b.inner(r).height as usize;
    let lines: Vec<Line> = s
        .logs
        .newest(rows)
        .map(|l| {
            Line::from(vec![Span::styled(format!("{:<4}", source_tag(l.source)), bold()), Span::raw(l.text.clone())])
        })
        .collect();
    frame.render_widget(Paragraph::new(lines).block(b), r);
}

/// The log pane's short name of a process.
fn source_tag(source: &str) -> &'static str {
    match source {
        "controller" => "ctl",
        "hardware" => "hw",
        "monitor" => "mon",
        _ => "?",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn texts(lines: &[Line]) -> Vec<String> {
        lines.iter().map(|l| l.spans.iter().map(|s| s.content.as_ref()).collect()).collect()
    }

    #[test]
    fn parts_are_packed_whole_and_one_wider_than_the_row_is_broken_at_its_width() {
        let p = |t: &str| vec![Span::raw(t.to_string())];
        let rows = pack(vec![p("ab"), p("cd"), p("0123456789"), p("e")], 7);
        assert_eq!(texts(&rows), ["ab · cd", "0123456", "789 · e"]);
        let rows = pack(vec![p("ab"), p("cd"), p("e")], 6);
        assert_eq!(texts(&rows), ["ab", "cd · e"]);
    }
}
