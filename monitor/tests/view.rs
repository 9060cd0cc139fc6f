//! The live view on ratatui's `TestBackend`: the labels at the places the layout puts
//! them, the figures those of the report, the verdict so far with its reasons, the log
//! pane, and what a small or resized terminal shows.

mod common;
use common::*;
use contract::wire::{ProcessInfo, TelemetryFlags};
use monitor::report::{Report, RunMeta};
use monitor::verdict::{VerdictRules, judge_so_far};
use monitor::view::logs::Logs;
use monitor::view::{LiveInfo, Screen, render};
use monitor::{Aggregator, Verdict};
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::buffer::Buffer;
use ratatui::style::Color;

const TICKS: u64 = 375;
const MISS_SEQ: u64 = 200;

fn rules() -> VerdictRules {
    VerdictRules::defaults(0.005, 10.0)
}

/// 375 running ticks of a 0.5 s run (no closing sample yet), in contact at 10 N,
/// tracking 0.02 mm but `peak_m` once, one deadline miss published 1.31 ms after its
/// release.
fn run(peak_m: f64) -> Aggregator {
    let mut a = aggregator();
    for seq in 1..=TICKS {
        let mut t = telemetry(seq);
        t.planned_duration_s = 0.5;
        t.tracking_error_m = if seq == 100 { peak_m } else { 2e-5 };
        if seq == MISS_SEQ {
            t.flags |= TelemetryFlags::DEADLINE_MISS;
            t.publish_ns = t.release_ns + 1_310_000;
            t.deadline_misses_total = 1;
        }
        if seq > MISS_SEQ {
            t.deadline_misses_total = 1;
        }
        a.on_telemetry(&t).unwrap();
        a.on_state(&contact_state(seq, [10.0, 0.0, 0.0])).unwrap();
    }
    a
}

fn screen(a: &Aggregator) -> Screen {
    let meta = RunMeta {
        rate_hz: Some(1000.0),
        scenario_rate_hz: 1000.0,
        prefix: "t".into(),
        monitor_process: ProcessInfo { pid: 44, core: -1, ..Default::default() },
        rules: Some(rules()),
        ..Default::default()
    };
    let rep = Report::build(a, &meta);
    let so_far = judge_so_far(a, &rules(), 1000.0);
    let mut logs = Logs::empty();
    logs.push("controller", "controller: 3 joints, 1000 Hz, controller clock, prefix t, core 1");
    logs.push("monitor", "monitor: operator request `hold` from rtbot-operator (pid 7)");
    let mut s = Screen::new(rep.clone(), logs);
    s.rules = Some(rules());
    let live = LiveInfo {
        elapsed_s: 3.0,
        tick_rate_hz: 1000.0,
        run_dir: "runs/x".into(),
        prefix: "t".into(),
        deadline_ns: 1_000_000,
    };
    s.update(a, rep, so_far, &live);
    // One second below the deadline, one above it.
    s.history.latency_max_ns[0].extend([100_000, 2_000_000]);
    s
}

fn draw(s: &Screen, w: u16, h: u16) -> Buffer {
    let mut term = Terminal::new(TestBackend::new(w, h)).unwrap();
    term.draw(|f| render(f, s)).unwrap();
    term.backend().buffer().clone()
}

fn row(b: &Buffer, y: u16) -> String {
    (0..b.area.width).map(|x| b[(x, y)].symbol()).collect()
}

fn text_at(b: &Buffer, x: u16, y: u16, len: usize) -> String {
    (x..x + len as u16).map(|x| b[(x, y)].symbol()).collect()
}

#[test]
fn the_labels_are_where_the_layout_puts_them_and_the_figures_are_the_reports() {
    let a = run(7.6e-4);
    let s = screen(&a);
    let b = draw(&s, 120, 40);
    let expected_rows = [
        (0, "rtbot monitor  prefix t · folder runs/x · up 3 s · Ctrl-C ends the run and writes the report"),
        (
            1,
            "phase running (running the task) · t 0.37 of 0.5 s · ticks 375 · 1000 Hz · deadline 1.00ms · misses 1 · overruns 0",
        ),
        (2, "controller flags: none · hardware: in contact"),
        (3, "so far PASS (how the run ends and its coverage are judged at its end)"),
        (4, ""),
        (5, "controller pid 42 · core 1 · SCHED_FIFO 80 · memory locked · dma latency not held"),
        (6, "hardware   pid 43 · core 0 · SCHED_FIFO 70 · memory locked · dma latency held at 0"),
        (7, "monitor    pid 44 · not pinned · SCHED_OTHER · memory not locked · dma latency not held"),
    ];
    for (y, want) in expected_rows {
        assert_eq!(row(&b, y).trim_end(), want, "row {y}");
    }
    // The latency block: its title, the column heads, one row per latency.
    assert!(
        row(&b, 8)
            .starts_with("┌latency (whole run) · bars: each second's max, log scale from 1 us to the deadline 1.00ms─"),
        "{}",
        row(&b, 8)
    );
    assert_eq!(text_at(&b, 0, 9, 76), "│latency          p50     p90     p99     p99.9   p99.99  max     max/dl    ");
    let names = ["wake", "compute", "command_delivery", "round_trip", "state_age"];
    for (i, n) in names.iter().enumerate() {
        assert_eq!(text_at(&b, 1, 10 + i as u16, n.len()), *n, "latency row {i}");
    }
    assert_eq!(
        text_at(&b, 1, 10, 75).trim_end(),
        "wake             10us    10us    10us    10us    10us    10us    1 %"
    );
    // The bars: a second of 100 us (a tenth of the deadline) is drawn, 6 eighths on the
    // log scale from 1 us to the deadline, in green; the second above the deadline is a
    // full bar, in red.
    assert_eq!(b[(76, 10)].symbol(), "▆");
    assert_eq!(b[(76, 10)].fg, Color::Green);
    assert_eq!(b[(77, 10)].symbol(), "█");
    assert_eq!(b[(77, 10)].fg, Color::Red);
    // The plots, titled with the report's figures (0.76 mm, not 0.0000).
    let tr = &s.report.tracking;
    assert!((tr.ee_error_max_m - 7.6e-4).abs() < 1e-12);
    let tip = format!("┌tip error (mm): max 0.760, RMS {:.3}, limit 1", tr.ee_error_rms_m * 1e3);
    assert!(row(&b, 16).starts_with(&tip), "{}", row(&b, 16));
    // The force title is too wide for its 58 columns: its label is shortened, no figure cut.
    assert_eq!(text_at(&b, 60, 16, 53), "┌force |f| (N): mean 10.000, std 0.000, commanded 10─");
    assert!(row(&b, 25).starts_with("┌joints (newest tick)"));
    assert!(row(&b, 26).starts_with("│joint          q_d (deg)    q (deg)      tau (N m)    applied (N m)"));
    assert!(row(&b, 28).starts_with("│q2                40.107       40.107         2.00         2.00"));
    // Misses and safety, the log pane.
    assert!(row(&b, 31).starts_with("┌misses and safety"));
    assert_eq!(text_at(&b, 54, 31, 20), "┌log (newest lines o");
    let left = |y| row(&b, y).split('│').nth(1).unwrap().trim_end().to_string();
    assert_eq!(left(32), "hardware: safe stops 0 · commands rejected 0");
    assert_eq!(left(33), "controller: states rejected 0 · stale 0");
    assert_eq!(left(34), "monitor: rejected 0 · missed 0 · before attach 0");
    assert_eq!(left(35), "deadline misses: 1 (newest first)");
    assert_eq!(left(36), "tick 199 at 0.199 s: late 310us (release +1.31ms)");
    assert_eq!(text_at(&b, 55, 32, 30), "ctl controller: 3 joints, 1000");
    assert_eq!(text_at(&b, 55, 33, 30), "mon monitor: operator request ");
    assert_eq!(row(&b, 39).chars().next(), Some('└'));
}

#[test]
fn the_verdict_so_far_gives_the_reasons_and_the_final_one_says_so() {
    let a = run(1.5e-3);
    let b = draw(&screen(&a), 120, 40);
    let r = row(&b, 3);
    assert!(r.starts_with("so far FAIL: the tip was up to 1.500 mm from its reference while running"), "{r}");
    // The report judges the same rule the same way.
    let j = judge_so_far(&a, &rules(), 1000.0);
    assert_eq!(j.verdict, Verdict::Fail);
    assert_eq!(j.reasons.len(), 1, "{:?}", j.reasons);
    // Not yet running, nothing held against the task; the full verdict would say it never ran.
    let empty = aggregator();
    assert!(judge_so_far(&empty, &rules(), 1000.0).reasons.is_empty());
    let full = monitor::verdict::judge(&empty, &rules(), 1000.0, None);
    assert_eq!(full.verdict, Verdict::Fail);
}

#[test]
fn a_small_terminal_hides_sections_and_says_which() {
    let a = run(7.6e-4);
    let s = screen(&a);
    // 100 x 26: no room for the joints and the plots (the header takes 4 rows: its
    // second line is wrapped).
    let b = draw(&s, 100, 26);
    let last = row(&b, 25);
    assert!(last.trim_end() == "hidden (terminal 100x26, the view needs 37 lines): plots, joints", "{last}");
    assert!(row(&b, 0).starts_with("rtbot monitor"));
    assert!(row(&b, 6).starts_with("controller pid 42"), "process lines kept: {}", row(&b, 6));
    assert!(row(&b, 9).starts_with("┌latency"));
    assert!(row(&b, 17).starts_with("┌misses and safety"));
    // Below the minimum: a summary that says what is hidden.
    let b = draw(&s, 50, 10);
    assert_eq!(row(&b, 0).trim_end(), "rtbot monitor");
    assert_eq!(row(&b, 1).trim_end(), "running · ticks 375 · misses 1");
    let all: String = (0..10).map(|y| row(&b, y)).collect();
    assert!(all.contains("terminal 50x10 is smaller than the"), "{all}");
}

#[test]
fn a_narrow_terminal_wraps_the_header_between_its_parts() {
    let a = run(7.6e-4);
    let s = screen(&a);
    // Each part of the header, as the full-width view shows it.
    let parts = [
        "rtbot monitor  prefix t",
        "folder runs/x",
        "up 3 s",
        "Ctrl-C ends the run and writes the report",
        "phase running (running the task)",
        "t 0.37 of 0.5 s",
        "ticks 375",
        "1000 Hz",
        "deadline 1.00ms",
        "misses 1",
        "overruns 0",
        "controller flags: none",
        "hardware: in contact",
    ];
    for w in [72, 80, 100, 110] {
        let b = draw(&s, w, 40);
        // The header: the rows above the verdict line.
        let head: Vec<String> = (0..40)
            .map(|y| row(&b, y))
            .take_while(|r| !r.starts_with("so far "))
            .map(|r| r.trim_end().into())
            .collect();
        assert!(head.len() > 3 && head.len() < 12, "{w} columns: {head:#?}");
        for p in parts {
            assert_eq!(head.iter().filter(|r| r.contains(p)).count(), 1, "{w} columns: {p:?} whole, once: {head:#?}");
        }
        for r in &head {
            assert!(!r.starts_with(" · ") && !r.ends_with(" ·"), "{w} columns: a row starts or ends a part: {r:?}");
            let words: Vec<&str> = r.split(" · ").collect();
            assert!(words.iter().all(|x| parts.contains(x)), "{w} columns: {r:?} is made of whole parts");
        }
        // The sections below keep their order, after the wrapped header.
        assert!(row(&b, head.len() as u16).starts_with("so far PASS"), "{w} columns");
        assert!(row(&b, head.len() as u16 + 2).starts_with("controller pid 42"), "{w} columns");
        assert!(row(&b, head.len() as u16 + 5).starts_with("┌latency"), "{w} columns");
    }
}

#[test]
fn a_resized_terminal_holds_one_frame_only() {
    let a = run(7.6e-4);
    let s = screen(&a);
    let mut term = Terminal::new(TestBackend::new(140, 45)).unwrap();
    term.draw(|f| render(f, &s)).unwrap();
    term.backend_mut().resize(90, 30);
    term.draw(|f| render(f, &s)).unwrap();
    // What is on the resized screen is exactly a fresh frame of that size.
    assert_eq!(*term.backend().buffer(), draw(&s, 90, 30));
}

fn live_info() -> LiveInfo {
    LiveInfo {
        elapsed_s: 3.0,
        tick_rate_hz: 1000.0,
        run_dir: "runs/x".into(),
        prefix: "t".into(),
        deadline_ns: 1_000_000,
    }
}

/// Line mode gives the tip error now beside the report's running max and RMS, and
/// `unknown` (never a perfect 0) on a tick that has none.
#[test]
fn the_status_line_gives_the_error_now_and_the_reports_figures() {
    let mut a = run(7e-4);
    let rep = Report::build(&a, &RunMeta { rate_hz: Some(1000.0), ..Default::default() });
    let line = monitor::view::status_line(&a, &live_info());
    let want = format!(
        "tip error now 0.020 mm, running max {:.3} rms {:.3} mm",
        rep.tracking.ee_error_max_m * 1e3,
        rep.tracking.ee_error_rms_m * 1e3
    );
    assert!(line.contains(&want), "{line}\nwants {want}");
    assert!(want.contains("max 0.700"), "{want}");
    for flag in [TelemetryFlags::TRACKING_UNKNOWN, TelemetryFlags::HARDWARE_LOST] {
        let mut t = telemetry(TICKS + 1);
        t.flags |= flag;
        t.tracking_error_m = 0.0;
        a.on_telemetry(&t).unwrap();
        let line = monitor::view::status_line(&a, &live_info());
        assert!(line.contains("tip error now unknown, running max"), "{flag:?}: {line}");
    }
}

/// The figures of the plots' titles and the parts of the process lines, each with the
/// name the hidden line gives it when it is left out.
fn figures(s: &Screen) -> Vec<(String, &'static str)> {
    let tr = &s.report.tracking;
    vec![
        (format!("max {:.3}", tr.ee_error_max_m * 1e3), "tip error max"),
        (format!("RMS {:.3}", tr.ee_error_rms_m * 1e3), "tip error RMS"),
        ("limit 1".into(), "tip error limit"),
        ("mean 10.000".into(), "force mean"),
        ("std 0.000".into(), "force std"),
        ("commanded 10".into(), "commanded force"),
    ]
}

#[test]
fn a_narrow_terminal_never_cuts_a_number_and_names_what_it_leaves_out() {
    let a = run(7.6e-4);
    let s = screen(&a);
    let mut left_out_at_72 = Vec::new();
    for w in [72, 80, 90, 100, 120, 140] {
        let b = draw(&s, w, 50);
        let rows: Vec<String> = (0..50).map(|y| row(&b, y)).collect();
        let plots = rows.iter().find(|r| r.starts_with("┌tip ")).unwrap_or_else(|| panic!("{w}: {rows:#?}"));
        // The hidden line: the rows below the bottom boxes' lower edge.
        let edge = rows.iter().rposition(|r| r.starts_with('└')).unwrap();
        let last = rows[edge + 1..].iter().map(|r| r.trim_end()).collect::<Vec<_>>().join(" ");
        let last = last.trim();
        let hidden: Vec<&str> = last.split_once("): ").map_or(vec![], |(_, names)| names.split(", ").collect());
        for (fig, name) in figures(&s) {
            // Whole (followed by `,` or the box's line), or named as left out; never cut.
            let whole = [",", "─", "┐"].iter().any(|end| plots.contains(&format!("{fig}{end}")));
            assert!(whole != hidden.contains(&name), "{w} columns: {fig:?} whole or named {name:?}:\n{plots}\n{last}");
            // One left out leaves no piece of itself (`RMS 0.0` of `RMS 0.020`).
            let word = fig.split(' ').next().unwrap();
            assert!(whole || !plots.contains(&format!(" {word} ")), "{w} columns: {fig:?} cut:\n{plots}");
        }
        // Each process line holds whole parts; the dma latency part is whole or named.
        for y in rows.iter().filter(|r| r.contains(" pid 4")) {
            let dma = y.contains("dma latency not held") || y.contains("dma latency held at 0");
            assert!(dma || hidden.contains(&"dma latency"), "{w} columns: {y}\n{last}");
            assert!(dma || !y.contains("dma"), "{w} columns: a part cut: {y}");
        }
        // The latency bars: drawn, or named as left out.
        let wake = rows.iter().position(|r| r.starts_with("│wake ")).unwrap() as u16;
        let bars = w > 76 && b[(76, wake)].symbol() == "▆";
        assert!(bars != hidden.contains(&"latency bars"), "{w} columns: bars {bars}\n{last}");
        if w == 72 {
            left_out_at_72 = hidden.iter().map(|h| h.to_string()).collect();
            assert!(last.starts_with("hidden (terminal 72x50, the view needs 128 columns): "), "{last}");
        }
        if w == 140 {
            assert!(hidden.is_empty(), "140 columns leave nothing out: {last}");
        }
    }
    assert_eq!(left_out_at_72, ["dma latency", "latency bars", "tip error limit", "commanded force"]);
}

#[test]
fn the_misses_pane_lists_the_newest_misses_after_the_reports_first_1000() {
    let mut a = aggregator();
    for seq in 1..=1200 {
        let mut t = telemetry(seq);
        t.flags |= TelemetryFlags::DEADLINE_MISS;
        t.publish_ns = t.release_ns + 1_500_000;
        t.deadline_misses_total = seq;
        a.on_telemetry(&t).unwrap();
    }
    let s = screen(&a);
    // The report keeps the first 1000, as documented.
    assert_eq!(s.report.deadline_miss_ticks.len(), 1000);
    assert_eq!(s.report.deadline_miss_ticks.last().map(|m| m.tick), Some(999));
    let b = draw(&s, 120, 40);
    let left = |y| row(&b, y).split('│').nth(1).unwrap_or("").trim_end().to_string();
    let at = (0..40).find(|&y| left(y).starts_with("deadline misses: ")).expect("the misses pane");
    assert_eq!(left(at), "deadline misses: 1200 (newest first)");
    assert_eq!(left(at + 1), "tick 1199 at 1.199 s: late 500us (release +1.50ms)");
    assert_eq!(left(at + 2), "tick 1198 at 1.198 s: late 500us (release +1.50ms)");
}
