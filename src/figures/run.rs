//! Figures of a real-time run folder, from the monitor's `samples.csv` (and the tick
//! rate from `report.json`), and the `rtbot figures RUN_DIR` command that redraws them.

use super::{Figure, LinePlot, Plot3d, SIZE, Series, Series3, Style, histogram_ns, percentile_plot, save};
use anyhow::{Context, Result, bail};
use contract::wire::TelemetryFlags;
use monitor::record::measured_column;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// `rtbot figures RUN_DIR`: (re)draw the figures of a real-time run folder.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The run folder (with `samples.csv`, and `report.json` for the tick rate).
    pub run_dir: PathBuf,
    /// Tick rate (Hz) for the deadline line when `report.json` has no `rate_hz`.
    #[arg(long)]
    pub rate_hz: Option<f64>,
}

/// Run the `figures` command.
pub fn run(a: Args) -> Result<()> {
    let files = match a.rate_hz {
        None => run_figures(&a.run_dir)?,
        rate => run_figures_with_rate(&a.run_dir, rate)?,
    };
    println!("{} figure files written to {}", files.len(), a.run_dir.display());
    Ok(())
}

/// The figures of a run folder; the deadline line is drawn when `report.json` has
/// `rate_hz`. Returns the files written.
pub fn run_figures(run_dir: &Path) -> Result<Vec<PathBuf>> {
    run_figures_with_rate(run_dir, None)
}

/// Columns of `samples.csv` by header name.
struct Table {
    cols: HashMap<String, Vec<f64>>,
    rows: usize,
}

impl Table {
    fn parse(text: &str, label: &str) -> Result<Table> {
        let mut lines = text.lines().filter(|l| !l.trim().is_empty());
        let header = lines.next().with_context(|| format!("{label}: empty file, no header"))?;
        let names: Vec<String> = header.split(',').map(|h| h.trim().to_string()).collect();
        let mut data: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
        let mut rows = 0;
        for (k, line) in lines.enumerate() {
            let cells: Vec<&str> = line.split(',').collect();
            if cells.len() < names.len() {
                // A last line cut short by a crash: stop there.
                eprintln!(
                    "{label}: line {} has {} of {} cells; ignoring it and what follows",
                    k + 2,
                    cells.len(),
                    names.len()
                );
                break;
            }
            for (col, cell) in data.iter_mut().zip(&cells) {
                col.push(cell.trim().parse::<f64>().unwrap_or(f64::NAN));
            }
            rows += 1;
        }
        let mut t = Table { cols: names.into_iter().zip(data).collect(), rows };
        t.drop_unmeasured();
        Ok(t)
    }

    /// A tick without a fresh state (`HARDWARE_LOST` in `flags`) measured nothing: its
    /// measured cells are NaN, a break in the lines (the monitor writes them empty;
    /// older folders have 0 there).
    fn drop_unmeasured(&mut self) {
        let Some(flags) = self.cols.get("flags") else { return };
        let bit = TelemetryFlags::HARDWARE_LOST.bits();
        let lost: Vec<bool> = flags.iter().map(|&f| f.is_finite() && (f as u32) & bit != 0).collect();
        for (_, col) in self.cols.iter_mut().filter(|(name, _)| measured_column(name)) {
            for (v, _) in col.iter_mut().zip(&lost).filter(|(_, l)| **l) {
                *v = f64::NAN;
            }
        }
    }

    fn get(&self, name: &str) -> Option<&[f64]> {
        self.cols.get(name).map(Vec::as_slice)
    }

    fn need(&self, name: &str) -> Result<&[f64]> {
        self.get(name).with_context(|| format!("samples.csv has no column `{name}`"))
    }

    /// Largest `n` such that `{prefix}1..{prefix}n` all exist.
    fn count(&self, prefix: &str) -> usize {
        (1..).take_while(|i| self.cols.contains_key(&format!("{prefix}{i}"))).count()
    }
}

fn xy(t: &[f64], v: &[f64], scale: f64) -> Vec<(f64, f64)> {
    t.iter().zip(v).map(|(&a, &b)| (a, b * scale)).collect()
}

/// Like [`run_figures`], with `fallback_rate_hz` for the deadline when `report.json`
/// has no `rate_hz`.
pub fn run_figures_with_rate(run_dir: &Path, fallback_rate_hz: Option<f64>) -> Result<Vec<PathBuf>> {
    let csv_path = run_dir.join("samples.csv");
    let text = std::fs::read_to_string(&csv_path).with_context(|| format!("reading {}", csv_path.display()))?;
    let tab = Table::parse(&text, &csv_path.display().to_string())?;
    if tab.rows == 0 {
        bail!("{}: no samples", csv_path.display());
    }
    let rate = read_rate(run_dir).or(fallback_rate_hz).filter(|r| r.is_finite() && *r > 0.0);
    let deadline_us = rate.map(|r| 1e6 / r);
    let t = tab.need("t_s")?;
    let caption = caption(run_dir);
    let mut out = ee_path(run_dir, &tab, t)?;
    out.extend(ee_path_3d(run_dir, &tab, &caption)?);
    out.extend(joint_and_task(run_dir, &tab, t, &caption)?);
    out.extend(joint_error(run_dir, &tab, t, &caption)?);
    out.extend(latencies(run_dir, &tab, rate, deadline_us)?);
    if out.is_empty() {
        bail!("{}: none of the known columns are present", csv_path.display());
    }
    Ok(out)
}

/// The tip's path against its reference (`rt_ee_path`).
fn ee_path(run_dir: &Path, tab: &Table, t: &[f64]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    if let (Some(rx), Some(rz), Some(ex), Some(ez)) =
        (tab.get("ee_ref_x"), tab.get("ee_ref_z"), tab.get("ee_x"), tab.get("ee_z"))
    {
        let path = LinePlot::new("End-effector path (x-z plane)", "x (m)", "z (m)")
            .with(Series::dashed("reference", rx.iter().copied().zip(rz.iter().copied()).collect()))
            .with(Series::line("measured", ex.iter().copied().zip(ez.iter().copied()).collect()));
        let mut z_t = LinePlot::new("End-effector height vs time", "t (s)", "z (m)");
        z_t.series.push(Series::dashed("reference z", xy(t, rz, 1.0)));
        z_t.series.push(Series::line("measured z", xy(t, ez, 1.0)));
        if let (Some(ry), Some(ey)) = (tab.get("ee_ref_y"), tab.get("ee_y")) {
            let dev: Vec<f64> = (0..tab.rows).map(|i| (ex[i] - rx[i]).hypot(ey[i] - ry[i])).collect();
            let mut p = LinePlot::new("Horizontal offset from the reference", "t (s)", "|(x, y) - reference| (mm)");
            p.series.push(Series::line("horizontal offset", xy(t, &dev, 1e3)));
            out.extend(save(
                run_dir,
                "rt_ee_path",
                (1500, 600),
                &Figure::Panels { title: "End effector vs reference".into(), panels: vec![path, z_t, p], cols: 3 },
            )?);
        } else {
            out.extend(save(
                run_dir,
                "rt_ee_path",
                (1200, 600),
                &Figure::Panels { title: "End effector vs reference".into(), panels: vec![path, z_t], cols: 2 },
            )?);
        }
    }
    Ok(out)
}

/// The tip's path in 3-D against its reference (`rt_ee_path_3d`), from the rows that
/// measured it (a row without a fresh state has no tip).
fn ee_path_3d(run_dir: &Path, tab: &Table, caption: &[String]) -> Result<Vec<PathBuf>> {
    let cols = |stem: &str| ["x", "y", "z"].map(|a| tab.get(&format!("{stem}_{a}")));
    let ([Some(rx), Some(ry), Some(rz)], [Some(ex), Some(ey), Some(ez)]) = (cols("ee_ref"), cols("ee")) else {
        return Ok(Vec::new());
    };
    let points = |x: &[f64], y: &[f64], z: &[f64]| -> Vec<[f64; 3]> {
        (0..tab.rows).map(|i| [x[i], y[i], z[i]]).filter(|p| p.iter().all(|v| v.is_finite())).collect()
    };
    let mut p = Plot3d {
        title: "End-effector path in 3-D: reference (dashed) and measured".into(),
        labels: ["x (m)".into(), "y (m)".into(), "z (m)".into()],
        notes: caption.to_vec(),
        ..Default::default()
    };
    let color = |i| Some(super::color(i));
    p.series.push(Series3 {
        name: "reference".into(),
        points: points(rx, ry, rz),
        style: Style::Dashed(2),
        color: color(0),
    });
    p.series.push(Series3 {
        name: "measured".into(),
        points: points(ex, ey, ez),
        style: Style::Line(2),
        color: color(1),
    });
    save(run_dir, "rt_ee_path_3d", (900, 800), &Figure::ThreeD(p))
}

/// What ran, for the figures' notes: the control law (`controller.json`).
fn caption(run_dir: &Path) -> Vec<String> {
    let read = |f: &str| -> Option<serde_json::Value> {
        serde_json::from_str(&std::fs::read_to_string(run_dir.join(f)).ok()?).ok()
    };
    let law = read("controller.json").and_then(|c| c.get("law")?.as_str().map(String::from));
    law.map(|l| vec![format!("control law: {l}")]).unwrap_or_default()
}

/// The largest joint error `max_i |q_d,i - q_i|` against time, with the ticks of
/// joint-space moves (telemetry flag 256) drawn apart (`rt_joint_error`).
fn joint_error(run_dir: &Path, tab: &Table, t: &[f64], caption: &[String]) -> Result<Vec<PathBuf>> {
    let Some(e) = tab.get("joint_error_rad") else { return Ok(Vec::new()) };
    let mut p = LinePlot::new("Joint error max_i |q_d,i - q_i|", "t (s)", "joint error (deg)");
    p.notes = caption.to_vec();
    p.series.push(Series::line("every tick", xy(t, e, 1f64.to_degrees())));
    if let Some(flags) = tab.get("flags") {
        let moving = |i: usize| flags[i].is_finite() && (flags[i] as u32) & 256 != 0;
        if (0..tab.rows).any(moving) {
            let pts = (0..tab.rows).map(|i| (t[i], if moving(i) { e[i].to_degrees() } else { f64::NAN })).collect();
            p.series.push(Series::line("during joint-space moves", pts));
        }
    }
    save(run_dir, "rt_joint_error", SIZE, &Figure::Plot(p))
}

/// Joint angles, torques, contact force and tracking error, `caption` in their notes.
fn joint_and_task(run_dir: &Path, tab: &Table, t: &[f64], caption: &[String]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let n = tab.count("q_d").max(tab.count("q"));
    if n > 0 {
        let mut p = LinePlot::new("Joint angles: desired (dashed) and measured", "t (s)", "joint angle (deg)");
        p.notes = caption.to_vec();
        for j in 1..=n {
            let c = super::color(j - 1);
            if let Some(qd) = tab.get(&format!("q_d{j}")) {
                p.series.push(Series::dashed(format!("q{j} desired"), xy(t, qd, 1f64.to_degrees())).with_color(c));
            }
            if let Some(q) = tab.get(&format!("q{j}")) {
                p.series.push(Series::line(format!("q{j} measured"), xy(t, q, 1f64.to_degrees())).with_color(c));
            }
        }
        out.extend(save(run_dir, "rt_joint_angles", SIZE, &Figure::Plot(p))?);
    }
    let nt = tab.count("tau");
    if nt > 0 {
        let mut p = LinePlot::new("Commanded joint torques", "t (s)", "torque (N m)");
        p.notes = caption.to_vec();
        for j in 1..=nt {
            p.series.push(Series::line(format!("tau{j}"), xy(t, tab.need(&format!("tau{j}"))?, 1.0)));
        }
        out.extend(save(run_dir, "rt_torques", SIZE, &Figure::Plot(p))?);
    }
    if let (Some(fx), Some(fy), Some(fz)) = (tab.get("force_x"), tab.get("force_y"), tab.get("force_z")) {
        let mut p = LinePlot::new("Contact force on the environment", "t (s)", "force (N)")
            .with(Series::line("F_x", xy(t, fx, 1.0)))
            .with(Series::line("F_y", xy(t, fy, 1.0)))
            .with(Series::line("F_z", xy(t, fz, 1.0)));
        p.notes = caption.to_vec();
        out.extend(save(run_dir, "rt_contact_force", SIZE, &Figure::Plot(p))?);
    }
    if let Some(e) = tab.get("tracking_error_m") {
        let mut p = LinePlot::new("Tracking error |p_ref - p|", "t (s)", "tracking error (mm)")
            .with(Series::line("tracking error", xy(t, e, 1e3)));
        p.notes = caption.to_vec();
        out.extend(save(run_dir, "rt_tracking_error", SIZE, &Figure::Plot(p))?);
    }
    Ok(out)
}

/// Latency percentile plots, one per latency and all together, against the deadline.
fn latencies(run_dir: &Path, tab: &Table, rate: Option<f64>, deadline_us: Option<f64>) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let lat = [
        ("wake_latency_ns", "wake-up latency", "rt_latency_wake"),
        ("compute_ns", "compute time", "rt_latency_compute"),
        ("round_trip_ns", "round trip (IPC)", "rt_latency_round_trip"),
        ("command_delivery_ns", "command delivery (IPC)", "rt_latency_command_delivery"),
    ];
    let mut hists = Vec::new();
    for (col, label, file) in lat {
        let Some(v) = tab.get(col) else { continue };
        let h = histogram_ns(v.iter().copied())?;
        if h.is_empty() {
            continue;
        }
        let p = percentile_plot(&format!("Latency percentiles: {label}"), &[(label.to_string(), &h)], deadline_us);
        out.extend(save(run_dir, file, SIZE, &Figure::Plot(p))?);
        hists.push((label.to_string(), h));
    }
    if !hists.is_empty() {
        let refs: Vec<(String, &hdrhistogram::Histogram<u64>)> = hists.iter().map(|(n, h)| (n.clone(), h)).collect();
        let mut p = percentile_plot("Latency percentiles", &refs, deadline_us);
        if let Some(r) = rate {
            p.notes.push(format!("{} samples at {r:.0} Hz", tab.rows));
        }
        out.extend(save(run_dir, "rt_latency_percentiles", (1200, 750), &Figure::Plot(p))?);
    }
    Ok(out)
}

/// The tick rate (Hz) of `report.json`, the one key the figures need (a folder from an
/// older or interrupted run may hold a report that is otherwise not a
/// `monitor::report::Report`).
fn read_rate(run_dir: &Path) -> Option<f64> {
    #[derive(serde::Deserialize)]
    struct Rate {
        rate_hz: f64,
    }
    let text = std::fs::read_to_string(run_dir.join("report.json")).ok()?;
    serde_json::from_str::<Rate>(&text).ok().map(|r| r.rate_hz)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_by_header_names_with_extra_columns() {
        let t = Table::parse("t_s, extra ,q_d1,q1\n0,1,2,3\n0.001,x,4,5\n0.002,1\n", "test").unwrap();
        assert_eq!(t.rows, 2);
        assert_eq!(t.get("q1").unwrap(), &[3.0, 5.0]);
        assert!(t.get("extra").unwrap()[1].is_nan());
        assert_eq!(t.count("q_d"), 1);
        assert_eq!(t.count("tau"), 0);
    }

    #[test]
    fn a_tick_without_a_state_is_a_gap_in_the_measured_columns_only() {
        // Tick 1 without a state, as the monitor writes it (empty) and as older folders
        // did (0): no point of the tip, joints or force; the reference is kept.
        let text = "t_s,flags,q_d1,q1,tau1,ee_ref_x,ee_x,force_z,round_trip_ns\n\
                    0,0,1,1.5,2,0.5,0.6,9,100\n\
                    0.001,132,1,,,0.5,,,\n\
                    0.002,132,1,0,0,0.5,0,0,0\n\
                    0.003,128,1,1.25,3,0.5,0.7,8,90\n";
        let t = Table::parse(text, "test").unwrap();
        let finite = |c: &str| t.get(c).unwrap().iter().map(|v| v.is_finite()).collect::<Vec<_>>();
        for c in ["q1", "tau1", "ee_x", "force_z", "round_trip_ns"] {
            assert_eq!(finite(c), [true, false, false, true], "{c}");
        }
        for c in ["t_s", "q_d1", "ee_ref_x"] {
            assert_eq!(finite(c), [true; 4], "{c}");
        }
        assert_eq!(t.get("ee_x").unwrap()[3], 0.7);
    }
}
