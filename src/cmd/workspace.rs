//! `rtbot workspace`: the elbow arm's workspace under its joint limits (the seed's
//! Question 1): the r-z cross-section (filled region and boundary curves, like the
//! seed's CAD drawing) and the 3D workspace as a point cloud (the section swept about z).
//!
//! `--point x,y,z` answers instead whether a point is reachable: with every joint
//! solution within the limits (deg), or with the distance to the workspace (m). Exit
//! status 0 either way; `--json` prints one JSON object.

use crate::figures::{self, Figure, LinePlot, Plot3d, Region, Series, Series3, Style};
use anyhow::{Context, Result, bail};
use glam::DVec3;
use plotters::style::RGBColor;
use robot::JVec;
use robot::arms::elbow::ElbowIk;
use robot::arms::workspace::ElbowWorkspace;
use robot::kinematics::forward_kinematics;
use robot::spec::RobotSpec;
use robot::{Data, Model};
use rtsys::rundir::create_run_dir;
use serde_json::json;
use std::path::{Path, PathBuf};

/// Options of `rtbot workspace`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Robot file (an elbow arm).
    #[arg(long, default_value = "config/robots/arm.toml")]
    pub robot: PathBuf,
    /// URDF only: the link that ends the chain.
    #[arg(long, value_name = "LINK")]
    pub tip: Option<String>,
    /// Answer whether this point (m, base frame) is reachable, instead of drawing.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub point: Option<String>,
    /// With --point: print JSON.
    #[arg(long)]
    pub json: bool,
    /// Grid size of the sampled section (per joint).
    #[arg(long, default_value_t = 80)]
    pub samples: usize,
    /// Output folder (default runs/<timestamp>-workspace/); must be new or empty.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Run `rtbot workspace`.
pub fn run(a: Args) -> Result<()> {
    let text =
        std::fs::read_to_string(&a.robot).with_context(|| format!("reading robot file {}", a.robot.display()))?;
    let spec = RobotSpec::parse_with_tip(&text, &a.robot.display().to_string(), a.tip.as_deref())?;
    let model: Model<3> = spec.chain.into_model::<3>().context("the workspace command needs the 3-joint elbow arm")?;
    let ik = ElbowIk::from_model(&model)?;
    let ws = ElbowWorkspace::new(ik.clone())?;
    if let Some(p) = &a.point {
        let p = parse_point(p)?;
        return answer(&model, &ik, &ws, p, a.json);
    }
    if !(4..=400).contains(&a.samples) {
        bail!("--samples {}: must be in 4..=400", a.samples);
    }
    let dir = create_run_dir(a.out.as_deref(), "workspace")?;
    let files = draw(&dir, &model, &ws, a.samples)?;
    println!("workspace of {}: {} figure files", model.name, files.len());
    println!("{}", dir.display());
    Ok(())
}

/// `"x,y,z"` in metres.
pub fn parse_point(s: &str) -> Result<DVec3> {
    let v: Vec<f64> = s
        .split(',')
        .map(|c| c.trim().parse::<f64>().with_context(|| format!("--point {s:?}: `{}` is not a number", c.trim())))
        .collect::<Result<_>>()?;
    if v.len() != 3 || v.iter().any(|x| !x.is_finite()) {
        bail!("--point {s:?}: expected three finite numbers x,y,z (m)");
    }
    Ok(DVec3::new(v[0], v[1], v[2]))
}

fn answer(model: &Model<3>, ik: &ElbowIk, ws: &ElbowWorkspace, p: DVec3, json_out: bool) -> Result<()> {
    let (sols, n) = ik.all_solutions(p, 0.0);
    let mut data = Data::new(model);
    let within: Vec<_> = sols.iter().take(n).flatten().filter(|s| s.violation.is_none()).collect();
    let reachable = !within.is_empty();
    let distance = if reachable { 0.0 } else { ws.distance(p) };
    let sol_json: Vec<_> = within
        .iter()
        .map(|s| {
            let fk = forward_kinematics(model, &mut data, &s.q).pos;
            json!({
                "branch": branch_name(s.branch.shoulder_flipped, s.branch.elbow_positive),
                "q_deg": s.q.iter().map(|v| v.to_degrees()).collect::<Vec<_>>(),
                "q_rad": s.q.iter().copied().collect::<Vec<_>>(),
                "fk_m": fk.to_array(),
                "fk_error_m": (fk - p).length(),
            })
        })
        .collect();
    // Solutions that exist but pass a limit (for the message).
    let outside: Vec<String> =
        sols.iter().take(n).flatten().filter_map(|s| s.violation.map(|v| v.to_string())).collect();
    if json_out {
        let v = json!({
            "point_m": p.to_array(),
            "reachable": reachable,
            "solutions": sol_json,
            "distance_m": distance,
            "solutions_outside_limits": outside,
        });
        println!("{}", serde_json::to_string(&v).context("encoding JSON")?);
        return Ok(());
    }
    println!("point ({:.5}, {:.5}, {:.5}) m:", p.x, p.y, p.z);
    if reachable {
        println!("  reachable within the joint limits, {} solution(s):", within.len());
        for s in &within {
            let fk = forward_kinematics(model, &mut data, &s.q).pos;
            println!(
                "    {:<24} q = ({:8.3}, {:8.3}, {:8.3}) deg   FK error {:.1e} m",
                branch_name(s.branch.shoulder_flipped, s.branch.elbow_positive),
                s.q[0].to_degrees(),
                s.q[1].to_degrees(),
                s.q[2].to_degrees(),
                (fk - p).length()
            );
        }
    } else {
        println!("  NOT reachable within the joint limits: {distance:.6} m from the workspace");
        for o in outside {
            println!("    a solution exists without limits, but {o}");
        }
    }
    Ok(())
}

fn branch_name(flipped: bool, positive: bool) -> &'static str {
    match (flipped, positive) {
        (false, false) => "shoulder front, q3 < 0",
        (false, true) => "shoulder front, q3 > 0",
        (true, false) => "shoulder flipped, q3 < 0",
        (true, true) => "shoulder flipped, q3 > 0",
    }
}

/// Draw the r-z cross-section on an `n` x `n` joint grid and the 3D point cloud; returns
/// the figure files.
fn draw(dir: &Path, model: &Model<3>, ws: &ElbowWorkspace, n: usize) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let p = section_plot(model, ws, n);
    files.extend(figures::save(dir, "workspace_section", (1000, 900), &Figure::Plot(p))?);
    let p3 = cloud_plot(ws);
    files.extend(figures::save(dir, "workspace_3d", (1000, 900), &Figure::ThreeD(p3))?);
    Ok(files)
}

/// The r-z cross-section (m): the reachable region on an `n` x `n` grid of (q2, q3), its
/// boundary, the seed's line and the arm at home.
fn section_plot(model: &Model<3>, ws: &ElbowWorkspace, n: usize) -> LinePlot {
    let ik = ws.ik();
    let lim = |j: usize| {
        let (lo, hi) = ik.limits[j];
        format!(
            "{:+.0}..{:+.0}°",
            lo.max(-std::f64::consts::PI).to_degrees(),
            hi.min(std::f64::consts::PI).to_degrees()
        )
    };
    let mut p = LinePlot::new(
        format!("Workspace cross-section (r-z plane), q2 {}, q3 {}, q1 free", lim(1), lim(2)),
        "r = sqrt(x² + y²) (m)",
        "z (m)",
    );
    p.regions.push(Region {
        name: "reachable within the joint limits".into(),
        polygons: section_cells(ws, n),
        color: RGBColor(170, 205, 240),
    });
    for (k, curve) in ws.section_boundary(400).into_iter().enumerate() {
        let name = if k == 0 { "boundary" } else { "" };
        p.series.push(Series::line(name, curve).with_color(RGBColor(20, 60, 160)).with_style(Style::Line(3)));
    }
    // The seed's line and the joints at home, for orientation.
    p.series.push(
        Series::dashed(
            "seed's line x = 1.70711 m, z 1.90711 → 1.20011 m",
            vec![(1.70711, 1.90711), (1.70711, 1.20011)],
        )
        .with_color(RGBColor(200, 0, 0)),
    );
    let mut data = Data::new(model);
    let home: Vec<(f64, f64)> = robot::kinematics::skeleton(model, &mut data, &JVec::<3>::zeros())
        .iter()
        .map(|q| (q.x.hypot(q.y), q.z))
        .collect();
    p.series.push(Series::line("arm at q = 0", home.clone()).with_color(RGBColor(60, 60, 60)));
    p.series.push(Series::dots("", home).with_color(RGBColor(60, 60, 60)).with_style(Style::Dots(5)));
    p.equal_aspect = true;
    p.legend_lower = true;
    p
}

/// Filled region: each cell of the `n` x `n` (q2, q3) grid maps to a quadrilateral of
/// the section (r, z in m).
fn section_cells(ws: &ElbowWorkspace, n: usize) -> Vec<Vec<(f64, f64)>> {
    let pts = ws.section_samples(n);
    let mut cells = Vec::with_capacity((n - 1) * (n - 1));
    for i in 0..n - 1 {
        for j in 0..n - 1 {
            let at = |a: usize, b: usize| pts[a * n + b];
            cells.push(vec![at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)]);
        }
    }
    cells
}

/// The 3D workspace as a point cloud (m), in six height bands coloured by z.
fn cloud_plot(ws: &ElbowWorkspace) -> Plot3d {
    let cloud = ws.cloud(24, 48);
    let (zmin, zmax) = cloud.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| (a.min(q.z), b.max(q.z)));
    let bands = 6;
    let mut series = Vec::new();
    for b in 0..bands {
        let lo = zmin + (zmax - zmin) * b as f64 / bands as f64;
        let hi = zmin + (zmax - zmin) * (b + 1) as f64 / bands as f64;
        let pts: Vec<[f64; 3]> =
            cloud.iter().filter(|q| q.z >= lo && (q.z < hi || b == bands - 1)).map(|q| q.to_array()).collect();
        let t = b as f64 / (bands - 1) as f64;
        let c = RGBColor((40.0 + 200.0 * t) as u8, (90.0 + 60.0 * (1.0 - t)) as u8, (220.0 - 180.0 * t) as u8);
        series.push(Series3 {
            name: format!("z {lo:.2}..{hi:.2} m"),
            points: pts,
            style: Style::Dots(1),
            color: Some(c),
        });
    }
    Plot3d {
        title: "3D workspace: the section swept about z (point cloud)".into(),
        labels: ["x (m)".into(), "y (m)".into(), "z (m)".into()],
        series,
        notes: vec![format!("{} points", cloud.len())],
        yaw: 0.7,
        pitch: 0.45,
    }
}
