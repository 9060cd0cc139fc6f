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
    /// The run's verdict (`pass` or `fail`; `fail` without a report).
    pub verdict: monitor::Verdict,
    /// Why it failed, in the report's own sentences.
    pub verdict_reasons: Vec<String>,
    /// What went wrong, if the report is missing.
    pub error: Option<String>,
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
    let status = wait_or_stop(&mut child, duration_s, &mut bar)?;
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
        verdict: monitor::Verdict::Fail,
        verdict_reasons: Vec::new(),
        error: None,
    };
    match monitor::report::read(&dir) {
        Ok(rep) => {
            (r.ticks, r.deadline_misses, r.overruns) = (rep.ticks, rep.deadline_misses, rep.overruns);
            let l = &rep.latency;
            (r.wake, r.command_delivery, r.round_trip, r.compute) =
                (l.wake, l.command_delivery, l.round_trip, l.compute);
            (r.verdict, r.verdict_reasons) = (rep.verdict, rep.verdict_reasons);
        }
        Err(e) => {
            r.error = Some(format!(
                "no report in {}: {e}; rtbot run exit {exit_code:?}, see {}",
                dir.display(),
                log.display()
            ));
            r.verdict_reasons.push("the run wrote no report".into());
        }
    }
    bar.finish(&format!(
        "{} ticks, {} misses, wake p99 {:.1} us, verdict {}{}",
        r.ticks,
        r.deadline_misses,
        r.wake.p99_ns as f64 / 1e3,
        r.verdict.as_str(),
        monitor::node::reasons_text(&r.verdict_reasons)
    ));
    Ok(r)
}

/// Wait for `rtbot run` to end, showing progress; past its duration + 90 s, stop it
/// (SIGINT, then SIGKILL 5 s later): `None` then.
fn wait_or_stop(
    child: &mut std::process::Child,
    duration_s: f64,
    bar: &mut Progress,
) -> Result<Option<std::process::ExitStatus>> {
    let t0 = Instant::now();
    // Start-up, the monitor's report and the shutdown take a few seconds.
    let expected = duration_s + 2.0;
    let limit = Duration::from_secs_f64(duration_s + 90.0);
    loop {
        if let Some(s) = child.try_wait()? {
            return Ok(Some(s));
        }
        if t0.elapsed() > limit {
            // SAFETY: kill(2) on our own child: SIGINT lets the launcher stop its children.
            unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
            std::thread::sleep(Duration::from_secs(5));
            let _ = child.kill();
            let _ = child.wait();
            return Ok(None);
        }
        bar.set(t0.elapsed().as_secs_f64() / expected);
        std::thread::sleep(Duration::from_millis(100));
    }
}
