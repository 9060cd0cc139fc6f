//! `rtbot export mcap RUN_DIR`: `run.mcap` of a run folder recorded before the monitor
//! wrote one, from its `samples.csv` and `states.csv` (see [`super::export`]).
//!
//! The clock mapping: the monitor's wall-clock start (the `StartTime` of `wake.hlog`,
//! else the modification time of `samples.csv` minus the run's span) is paired with the
//! earliest publish time of the two files, so log times are right to within the
//! monitor's start-up lag (milliseconds); the pair is in the file's `clock` metadata.

use super::export::McapArgs;
use anyhow::{Context, Result, bail};
use contract::scenario::Scenario;
use monitor::mcap::{ClockMap, Event, Recorder, Setup, frames, from_csv};
use std::path::{Path, PathBuf};
use std::time::UNIX_EPOCH;

/// Run `rtbot export mcap`.
pub fn run(a: McapArgs) -> Result<()> {
    let dir = &a.run_dir;
    let out = a.out.clone().unwrap_or_else(|| dir.join(monitor::mcap::FILE_NAME));
    if out.exists() {
        bail!("{} exists already; remove it or pass --out", out.display());
    }
    let scenario_path = match &a.scenario {
        Some(p) => p.clone(),
        None => scenario_of(dir)?,
    };
    let sc = Scenario::load(&scenario_path).with_context(|| format!("loading scenario {}", scenario_path.display()))?;
    let read = |name: &str| -> Result<(String, String)> {
        let p = dir.join(name);
        let text = std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))?;
        Ok((text, p.display().to_string()))
    };
    let (st, sf) = read("samples.csv")?;
    let (telemetry, n) = from_csv::samples(&st, &sf)?;
    let (xt, xf) = read("states.csv")?;
    let states = from_csv::states(&xt, &xf)?;
    if n != sc.robot.chain.joints.len() {
        bail!("{sf} has {n} joints, the robot of {} has {}", scenario_path.display(), sc.robot.chain.joints.len());
    }
    let clock = clock_of(dir, &telemetry, &states)?;
    let events = merge(telemetry, states);
    let frames = frames::Frames::new(&sc.robot).context("placing the robot's frames")?;
    let description = frames::robot_description(&sc.robot, &sc.robot_path);
    let run = [
        ("scenario", scenario_path.display().to_string()),
        ("robot", sc.robot.chain.name.clone()),
        ("joints", n.to_string()),
        ("exported_from", dir.display().to_string()),
    ];
    let run = run.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
    let tmp = tmp_path(&out);
    let _ = std::fs::remove_file(&tmp);
    let written = write(&tmp, Setup { frames, description, clock, run }, &events);
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    std::fs::rename(&tmp, &out).with_context(|| format!("renaming {} to {}", tmp.display(), out.display()))?;
    println!("export mcap: {} ({} samples)", out.display(), events.len());
    Ok(())
}

fn write(path: &Path, setup: Setup, events: &[Event]) -> Result<()> {
    let mut rec = Recorder::open(Some(path), setup).map_err(anyhow::Error::msg)?;
    for e in events {
        rec.handle(e);
    }
    rec.close().map_err(anyhow::Error::msg).with_context(|| format!("writing {}", path.display()))
}

fn tmp_path(out: &Path) -> PathBuf {
    let mut name = out.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".tmp");
    out.with_file_name(name)
}

/// Telemetry and states in publish-time order (each file's own order kept).
fn merge(t: Vec<contract::wire::TelemetrySample>, s: Vec<contract::wire::StateSample>) -> Vec<Event> {
    let mut out = Vec::with_capacity(t.len() + s.len());
    let (mut t, mut s) = (t.into_iter().peekable(), s.into_iter().peekable());
    loop {
        let take_t = match (t.peek(), s.peek()) {
            (Some(a), Some(b)) => a.header.publish_time_ns <= b.header.publish_time_ns,
            (Some(_), None) => true,
            (None, Some(_)) => false,
            (None, None) => break,
        };
        out.push(if take_t {
            Event::Telemetry(t.next().unwrap_or_default())
        } else {
            Event::State(s.next().unwrap_or_default())
        });
    }
    out
}

/// The scenario named in the run's report.json (or report.partial.json).
fn scenario_of(dir: &Path) -> Result<PathBuf> {
    for name in ["report.json", "report.partial.json"] {
        let p = dir.join(name);
        if let Ok(text) = std::fs::read_to_string(&p) {
            let r: monitor::report::Report =
                serde_json::from_str(&text).with_context(|| format!("reading {}", p.display()))?;
            if !r.scenario.path.is_empty() {
                return Ok(PathBuf::from(r.scenario.path));
            }
        }
    }
    bail!("{} has no report naming its scenario; pass --scenario", dir.display())
}

/// The clock pair: the monitor's wall-clock start and the earliest publish time.
fn clock_of(dir: &Path, t: &[contract::wire::TelemetrySample], s: &[contract::wire::StateSample]) -> Result<ClockMap> {
    let times = t.iter().map(|x| x.header.publish_time_ns).chain(s.iter().map(|x| x.header.publish_time_ns));
    let (first, last) = times.fold((u64::MAX, 0), |(lo, hi), x| (lo.min(x), hi.max(x)));
    if first == u64::MAX {
        bail!("{} has no samples to export", dir.display());
    }
    let start = match hlog_start_ns(&dir.join("wake.hlog")) {
        Some(ns) => ns,
        None => {
            let p = dir.join("samples.csv");
            let m =
                std::fs::metadata(&p).and_then(|m| m.modified()).with_context(|| format!("reading {}", p.display()))?;
            let end = m.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64);
            end.saturating_sub(last - first)
        }
    };
    Ok(ClockMap { monotonic_ns: first, unix_ns: start })
}

/// `#[StartTime: 1700000000.123 (seconds since epoch), ...]` of an interval log (ns).
fn hlog_start_ns(path: &Path) -> Option<u64> {
    let text = std::fs::read_to_string(path).ok()?;
    let rest = text.lines().find_map(|l| l.strip_prefix("#[StartTime: "))?;
    let secs: f64 = rest.split_whitespace().next()?.parse().ok()?;
    Some((secs * 1e9) as u64)
}
