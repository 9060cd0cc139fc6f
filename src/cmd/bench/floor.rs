//! Stage 1, the OS floor: the scheduling latency of a plain periodic SCHED_FIFO thread
//! at one rate, by `cyclictest` (rt-tests) when it is installed, else by the project's
//! own equivalent timer loop (the same loop as cyclictest's: `clock_nanosleep` to an
//! absolute CLOCK_MONOTONIC release, latency = wake-up minus release, releases in the
//! past skipped).

use super::stats::{Progress, hist, record};
use anyhow::{Context, Result, bail};
use hdrhistogram::Histogram;
use rtsys::clock::{now_ns, sleep_until_ns};
use rtsys::setup::RtRequest;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Which tool measures the floor.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FloorTool {
    /// cyclictest if it is installed, else the timer loop.
    Auto,
    /// cyclictest (rt-tests) only.
    Cyclictest,
    /// The project's own SCHED_FIFO timer loop.
    Timer,
}

/// The SCHED_FIFO priority of the floor thread (the controller's default).
pub const FLOOR_PRIORITY: i32 = 80;
/// cyclictest's histogram range (us); later wake-ups are overflows.
const CYCLICTEST_MAX_US: u64 = 20_000;

/// One floor measurement.
pub struct Floor {
    /// Wake-up latency (ns).
    pub hist: Histogram<u64>,
    /// `cyclictest` or `timer-loop`.
    pub tool: &'static str,
    /// What ran (the command line, or a description of the loop).
    pub command: String,
    /// Wake-ups at least one period late.
    pub late: u64,
    /// Why the timer loop stood in for cyclictest, if it did.
    pub note: Option<String>,
}

/// Where cyclictest is, if installed.
pub fn find_cyclictest() -> Option<PathBuf> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .chain([PathBuf::from("/usr/bin"), PathBuf::from("/usr/sbin"), PathBuf::from("/usr/local/bin")])
        .map(|d| d.join("cyclictest"))
        .find(|p| p.is_file())
}

/// `--floor-tool cyclictest` needs cyclictest (checked before anything runs).
pub fn check_tool(tool: FloorTool) -> Result<(), String> {
    if tool == FloorTool::Cyclictest && find_cyclictest().is_none() {
        return Err(NO_CYCLICTEST.into());
    }
    Ok(())
}

const NO_CYCLICTEST: &str = "--floor-tool cyclictest: cyclictest is not installed (apt-get install rt-tests)";

/// Measure the floor at `rate_hz` for `duration_s`, pinned to `cpu`.
pub fn measure(tool: FloorTool, rate_hz: u32, duration_s: f64, cpu: Option<usize>, dir: &Path) -> Result<Floor> {
    let ct = find_cyclictest();
    match (tool, ct) {
        (FloorTool::Timer, _) => timer_loop(rate_hz, duration_s, cpu, None),
        (FloorTool::Cyclictest, None) => {
            bail!(NO_CYCLICTEST)
        }
        (FloorTool::Cyclictest, Some(p)) => cyclictest(&p, rate_hz, duration_s, cpu, dir),
        (FloorTool::Auto, None) => timer_loop(rate_hz, duration_s, cpu, Some("cyclictest is not installed".into())),
        (FloorTool::Auto, Some(p)) => match cyclictest(&p, rate_hz, duration_s, cpu, dir) {
            Ok(f) => Ok(f),
            Err(e) => timer_loop(rate_hz, duration_s, cpu, Some(format!("cyclictest failed: {e:#}"))),
        },
    }
}

fn period_us(rate_hz: u32) -> u64 {
    (1e6 / rate_hz as f64).round() as u64
}

fn cyclictest(exe: &Path, rate_hz: u32, duration_s: f64, cpu: Option<usize>, dir: &Path) -> Result<Floor> {
    let period = period_us(rate_hz);
    let dur = format!("{}", duration_s.ceil().max(1.0) as u64);
    let mut args: Vec<String> = vec![
        "-m".into(),
        "-p".into(),
        FLOOR_PRIORITY.to_string(),
        "-i".into(),
        period.to_string(),
        "-t".into(),
        "1".into(),
        "-D".into(),
        dur.clone(),
        "-q".into(),
        "-h".into(),
        CYCLICTEST_MAX_US.to_string(),
    ];
    if let Some(c) = cpu {
        args.extend(["-a".into(), c.to_string()]);
    }
    let command = format!("{} {}", exe.display(), args.join(" "));
    let out_path = dir.join(format!("cyclictest-{rate_hz}hz.txt"));
    let out = std::fs::File::create(&out_path).with_context(|| format!("creating {}", out_path.display()))?;
    let mut child = Command::new(exe)
        .args(&args)
        .stdin(Stdio::null())
        .stdout(out.try_clone()?)
        .stderr(out)
        .spawn()
        .with_context(|| format!("starting {}", exe.display()))?;
    let mut bar = Progress::new(format!("floor {rate_hz} Hz (cyclictest)"));
    let t0 = Instant::now();
    let limit = Duration::from_secs_f64(duration_s.ceil() + 30.0);
    let status = loop {
        if let Some(s) = child.try_wait()? {
            break s;
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            bar.finish("timed out");
            bail!("cyclictest did not finish within {:.0} s", limit.as_secs_f64());
        }
        bar.set(t0.elapsed().as_secs_f64() / duration_s.ceil().max(1.0));
        std::thread::sleep(Duration::from_millis(50));
    };
    let text = std::fs::read_to_string(&out_path).with_context(|| format!("reading {}", out_path.display()))?;
    if !status.success() {
        bar.finish("failed");
        bail!("cyclictest exited with {status}: {}", text.lines().last().unwrap_or(""));
    }
    let parsed = parse_cyclictest(&text).with_context(|| format!("parsing {}", out_path.display()))?;
    let mut h = hist();
    // cyclictest's bins are whole microseconds (the latency truncated): record each
    // bin at its midpoint; overflows (beyond the histogram) at the reported maximum.
    for &(bin, n) in &parsed.bins {
        if n > 0 {
            h.saturating_record_n((bin * 1000 + 500).max(1), n);
        }
    }
    if parsed.overflows > 0 {
        h.saturating_record_n((parsed.max_us * 1000).max(CYCLICTEST_MAX_US * 1000), parsed.overflows);
    }
    if h.is_empty() {
        bar.finish("no samples");
        bail!("cyclictest reported no samples");
    }
    let late: u64 = parsed.bins.iter().filter(|(b, _)| *b >= period).map(|(_, n)| n).sum::<u64>() + parsed.overflows;
    bar.finish(&format!("{} wake-ups, max {} us", h.len(), parsed.max_us));
    Ok(Floor { hist: h, tool: "cyclictest", command, late, note: None })
}

/// What cyclictest's `-q -h` output holds.
#[derive(Debug, Default, PartialEq)]
pub struct CyclictestOutput {
    /// `(latency_us, count)` per histogram bin.
    pub bins: Vec<(u64, u64)>,
    /// Wake-ups beyond the histogram.
    pub overflows: u64,
    /// Largest latency (us).
    pub max_us: u64,
}

/// Parse the histogram output of `cyclictest -t 1 -q -h N`: data lines `"%06d %06lu"`,
/// then `# Total:`, `# Max Latencies:` and `# Histogram Overflows:` lines.
pub fn parse_cyclictest(text: &str) -> Result<CyclictestOutput> {
    let mut out = CyclictestOutput::default();
    let mut saw_max = false;
    for line in text.lines() {
        let l = line.trim();
        if let Some(rest) = l.strip_prefix('#') {
            let rest = rest.trim();
            let num = |s: &str| s.split_whitespace().next().and_then(|v| v.parse::<u64>().ok());
            if let Some(v) = rest.strip_prefix("Max Latencies:") {
                out.max_us = num(v).context("Max Latencies")?;
                saw_max = true;
            } else if let Some(v) = rest.strip_prefix("Histogram Overflows:") {
                out.overflows = num(v).context("Histogram Overflows")?;
            }
            continue;
        }
        if l.is_empty() {
            continue;
        }
        let mut it = l.split_whitespace();
        let (Some(b), Some(n)) = (it.next(), it.next()) else { continue };
        if let (Ok(b), Ok(n)) = (b.parse::<u64>(), n.parse::<u64>()) {
            out.bins.push((b, n));
        }
    }
    if !saw_max || out.bins.is_empty() {
        bail!("no histogram in the output (was -h given?)");
    }
    Ok(out)
}

fn timer_loop(rate_hz: u32, duration_s: f64, cpu: Option<usize>, note: Option<String>) -> Result<Floor> {
    let period_ns = (1e9 / rate_hz as f64).round() as u64;
    let label = format!("floor {rate_hz} Hz (timer loop)");
    let handle = std::thread::Builder::new()
        .name("bench-floor".into())
        .spawn(move || -> Result<(Histogram<u64>, u64, String)> {
            let granted = rtsys::setup::apply(&RtRequest {
                core: cpu,
                fifo_priority: Some(FLOOR_PRIORITY),
                lock_memory: false,
                hold_dma_latency: false,
            });
            let mut h = hist();
            let mut late = 0u64;
            let mut bar = Progress::new(label);
            rtsys::setup::prefault_stack(64 * 1024);
            let start = now_ns() + period_ns;
            let end = start + (duration_s * 1e9) as u64;
            let mut next = start;
            let mut since_bar = 0u32;
            loop {
                sleep_until_ns(next);
                let now = now_ns();
                let lat = now - next;
                record(&mut h, lat);
                if lat >= period_ns {
                    late += 1;
                }
                if now >= end {
                    break;
                }
                next += period_ns;
                while next < now {
                    next += period_ns;
                }
                since_bar += 1;
                if since_bar >= 500 {
                    since_bar = 0;
                    bar.set((now - start) as f64 / (end - start) as f64);
                }
            }
            bar.finish(&format!("{} wake-ups, max {:.1} us", h.len(), h.max() as f64 / 1e3));
            Ok((h, late, granted.to_string()))
        })
        .context("starting the floor thread")?;
    let (h, late, granted) = handle.join().map_err(|_| anyhow::anyhow!("the floor thread panicked"))??;
    let command = format!(
        "rtbot timer loop: one thread, clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME) every {period_ns} ns for {duration_s} s ({granted})"
    );
    Ok(Floor { hist: h, tool: "timer-loop", command, late, note })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_cyclictest_histograms() {
        let text = "# /dev/cpu_dma_latency set to 0us\n# Histogram\n000000 000000\n000013 000001\n000017 000006\n\
                    # Total: 000000007\n# Min Latencies: 00013\n# Avg Latencies: 00052\n# Max Latencies: 04417\n\
                    # Histogram Overflows: 00374\n# Histogram Overflow at cycle number:\n# Thread 0: 00000 00003\n";
        let p = parse_cyclictest(text).unwrap();
        assert_eq!(p.bins, vec![(0, 0), (13, 1), (17, 6)]);
        assert_eq!((p.overflows, p.max_us), (374, 4417));
        assert!(parse_cyclictest("T: 0 ( 1) P:80 I:1000 C: 10 Min: 1 Act: 2 Avg: 3 Max: 4").is_err());
    }
}
