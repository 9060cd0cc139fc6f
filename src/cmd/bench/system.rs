//! Stage 4, the system: `rtbot run` (this binary, as a child so that its output goes
//! to a log) at one rate and clock mode, and the figures of its `report.json`.

use super::stats::Progress;
use anyhow::{Context, Result};
use monitor::LatencySummary;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// One system run.
pub struct SystemRun {
    /// Tick rate (Hz).
    pub rate_hz: u32,
    /// `controller` or `hardware`.
    pub clock: &'static str,
    /// The run folder.
    pub dir: PathBuf,
    /// Exit code of `rtbot run` (0 pass, 3 verdict fail, others errors), or None if killed.
    pub exit_code: Option<i32>,
    /// Controller ticks.
    pub ticks: u64,
    /// Deadline misses.
    pub deadline_misses: u64,
    /// Skipped releases.
    pub overruns: u64,
    /// Wake-up latency.
    pub wake: LatencySummary,
    /// Command delivery latency.
    pub command_delivery: LatencySummary,
    /// State-to-command round trip.
    pub round_trip: LatencySummary,
    /// Tick compute as the controller measured it.
    pub compute: LatencySummary,
    /// What went wrong, if the report is missing.
    pub error: Option<String>,
}

fn summary(v: &serde_json::Value) -> LatencySummary {
    let g = |k: &str| v.get(k).and_then(|x| x.as_u64()).unwrap_or(0);
    LatencySummary {
        count: g("count"),
        p50_ns: g("p50_ns"),
        p90_ns: g("p90_ns"),
        p99_ns: g("p99_ns"),
        p999_ns: g("p999_ns"),
        p9999_ns: g("p9999_ns"),
        max_ns: g("max_ns"),
    }
}

/// Run `rtbot run` once into `base/<rate>hz-<clock>/`.
pub fn run_once(
    scenario: &Path,
    rate_hz: u32,
    clock: &'static str,
    duration_s: f64,
    cpus: Option<&[usize]>,
    base: &Path,
) -> Result<SystemRun> {
    let name = format!("{rate_hz}hz-{clock}");
    let dir = base.join(&name);
    let log = base.join(format!("{name}.log"));
    let exe = std::env::current_exe().context("finding this executable")?;
    let mut cmd = Command::new(exe);
    cmd.arg("run")
        .arg("--scenario")
        .arg(scenario)
        .args(["--rate", &rate_hz.to_string(), "--duration", &duration_s.to_string(), "--clock", clock])
        .args(["--view", "none", "--no-figures"])
        .arg("--out")
        .arg(&dir);
    if let Some(c) = cpus {
        cmd.arg("--cpus").arg(c.iter().map(|c| c.to_string()).collect::<Vec<_>>().join(","));
    }
    let f = std::fs::File::create(&log).with_context(|| format!("creating {}", log.display()))?;
    cmd.stdin(Stdio::null()).stdout(f.try_clone()?).stderr(f);
    let mut child = cmd.spawn().context("starting rtbot run")?;
    let mut bar = Progress::new(format!("system: {rate_hz} Hz, {clock} clock, {duration_s} s"));
    let t0 = Instant::now();
    // Start-up, the monitor's report and the shutdown take a few seconds.
    let expected = duration_s + 2.0;
    let limit = Duration::from_secs_f64(duration_s + 90.0);
    let status = loop {
        if let Some(s) = child.try_wait()? {
            break Some(s);
        }
        if t0.elapsed() > limit {
            // SAFETY: kill(2) on our own child: SIGINT lets the launcher stop its children.
            unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
            std::thread::sleep(Duration::from_secs(5));
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        bar.set(t0.elapsed().as_secs_f64() / expected);
        std::thread::sleep(Duration::from_millis(100));
    };
    let exit_code = status.and_then(|s| s.code());
    let mut r = SystemRun {
        rate_hz,
        clock,
        dir: dir.clone(),
        exit_code,
        ticks: 0,
        deadline_misses: 0,
        overruns: 0,
        wake: LatencySummary::default(),
        command_delivery: LatencySummary::default(),
        round_trip: LatencySummary::default(),
        compute: LatencySummary::default(),
        error: None,
    };
    let report = dir.join("report.json");
    match std::fs::read_to_string(&report)
        .map_err(anyhow::Error::from)
        .and_then(|t| Ok(serde_json::from_str::<serde_json::Value>(&t)?))
    {
        Ok(doc) => {
            r.ticks = doc["ticks"].as_u64().unwrap_or(0);
            r.deadline_misses = doc["deadline_misses"].as_u64().unwrap_or(0);
            r.overruns = doc["overruns"].as_u64().unwrap_or(0);
            r.wake = summary(&doc["latency"]["wake"]);
            r.command_delivery = summary(&doc["latency"]["command_delivery"]);
            r.round_trip = summary(&doc["latency"]["round_trip"]);
            r.compute = summary(&doc["latency"]["compute"]);
        }
        Err(e) => {
            r.error = Some(format!(
                "no report ({}): {e:#}; rtbot run exit {:?}, see {}",
                report.display(),
                exit_code,
                log.display()
            ))
        }
    }
    bar.finish(&format!(
        "{} ticks, {} misses, wake p99 {:.1} us",
        r.ticks,
        r.deadline_misses,
        r.wake.p99_ns as f64 / 1e3
    ));
    Ok(r)
}
