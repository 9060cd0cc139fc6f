//! Histograms, their 7-field summaries, `.hgrm` files and the progress bars.

use anyhow::{Context, Result};
use hdrhistogram::Histogram;
use monitor::LatencySummary;
use std::io::{IsTerminal, Write};
use std::path::Path;
use std::time::{Duration, Instant};

/// A latency histogram of nanoseconds with the bounds of every other one in the stack
/// ([`contract::latency::histogram`]: 1 ns to 100 s, 3 significant digits).
pub fn hist() -> Histogram<u64> {
    contract::latency::histogram().expect("valid histogram bounds")
}

/// Record one value (ns); 0 is recorded as 1 ns (the histogram's lowest value).
#[inline]
pub fn record(h: &mut Histogram<u64>, ns: u64) {
    h.saturating_record(ns.max(1));
}

/// `{count, p50_ns, p90_ns, p99_ns, p999_ns, p9999_ns, max_ns}` of a histogram.
pub fn figure(h: &Histogram<u64>) -> LatencySummary {
    LatencySummary::of(h)
}

/// Write `h` as an HdrHistogram percentile distribution (values in us, as the monitor
/// writes them) to `dir/name`.
pub fn write_hgrm(dir: &Path, name: &str, h: &Histogram<u64>) -> Result<()> {
    let path = dir.join(name);
    let mut buf = Vec::new();
    monitor::hdr::write_percentile_distribution(h, 1e3, 5, &mut buf).with_context(|| format!("formatting {name}"))?;
    std::fs::write(&path, buf).with_context(|| format!("writing {}", path.display()))
}

/// A textual progress bar on stderr. On a terminal it redraws one line; otherwise it
/// prints one line when it starts and one when it ends.
pub struct Progress {
    label: String,
    tty: bool,
    start: Instant,
    last_draw: Option<Instant>,
}

impl Progress {
    /// Start a bar.
    pub fn new(label: impl Into<String>) -> Self {
        let label = label.into();
        let tty = std::io::stderr().is_terminal();
        if !tty {
            eprintln!("rtbot bench: {label} ...");
        }
        let mut p = Progress { label, tty, start: Instant::now(), last_draw: None };
        p.set(0.0);
        p
    }

    /// Show `fraction` (0..=1) done. Redraws at most 10 times a second.
    pub fn set(&mut self, fraction: f64) {
        if !self.tty {
            return;
        }
        let now = Instant::now();
        if self.last_draw.is_some_and(|t| now.duration_since(t) < Duration::from_millis(100)) {
            return;
        }
        self.last_draw = Some(now);
        self.draw(fraction, "");
    }

    fn draw(&self, fraction: f64, tail: &str) {
        const W: usize = 30;
        let f = fraction.clamp(0.0, 1.0);
        let n = (f * W as f64).round() as usize;
        let bar: String = "#".repeat(n) + &"-".repeat(W - n);
        let mut e = std::io::stderr().lock();
        let _ = write!(
            e,
            "\r\x1b[2K{:<44} [{bar}] {:>3.0}% {:>6.1} s{tail}",
            self.label,
            f * 100.0,
            self.start.elapsed().as_secs_f64()
        );
        let _ = e.flush();
    }

    /// End the bar with a short note.
    pub fn finish(self, note: &str) {
        if self.tty {
            self.draw(1.0, &format!("  {note}"));
            eprintln!();
        } else {
            eprintln!("rtbot bench: {} done in {:.1} s  {note}", self.label, self.start.elapsed().as_secs_f64());
        }
    }
}

/// Format ns as us for the table: sub-10-us values with ns resolution.
pub fn us(ns: u64) -> String {
    let v = ns as f64 / 1e3;
    if ns < 10_000 {
        format!("{v:.3}")
    } else if ns < 1_000_000 {
        format!("{v:.1}")
    } else {
        format!("{v:.0}")
    }
}

/// `a / b`, or `None` when `b` is 0.
pub fn ratio(a: u64, b: f64) -> Option<f64> {
    if b > 0.0 { Some(a as f64 / b) } else { None }
}
