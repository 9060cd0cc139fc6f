//! `rtbot plan SCENARIO`: a scenario computed offline, without the processes.
//!
//! 1. Preflight: the whole trajectory is walked through position IK before anything
//!    is computed; a refusal prints the preflight message on stderr and exits with 2.
//!    `--ignore-joint-limits` lifts the position limits (the crossing is still found
//!    and marked on every figure).
//! 2. The scenario's control law (`[controller] law`, the same object the real-time
//!    loop runs, `controller::replay`) along the trajectory at `--dt` (default 1 ms)
//!    from the start configuration (closed form for the elbow arm, `q_hint` picks the
//!    branch), the arm on its reference: the joint reference by CLIK (the tip position,
//!    the full pose for 6+ joints), `qd` from damped least squares and `qdd` from
//!    `J qdd = a - Jdot qd` (ERRATA 6, no finite differences).
//! 3. Torques: the law's feed-forward with the scenario's wrench, exerted by the end
//!    effector on the environment (for `clik_rnea_pd` RNEA, ERRATA 5:
//!    `tau = M qdd + C qd + g + J^T w`).
//!
//! A one-shot trajectory is computed to its end, a back-and-forth one for one period
//! (two legs). Output: `trajectory.csv` (`t, q1..qn, qd1..qdn, qdd1..qddn, x, y, z,
//! tau1..taun`, SI units, radians), `summary.json` and the figures (PNG and SVG).
//! `--compare-seed-method` also integrates the seed's own method (open-loop Euler at
//! 0.05 s with the full 6x3 pseudo-inverse and zero angular velocity, ERRATA 3).

use crate::figures::{self, Figure, LinePlot, Plot3d, RefLine, Series, Series3, Style};
use anyhow::{Context, Result};
use contract::scenario::Scenario;
use controller::law::Law;
use controller::replay::Replay;
use glam::DVec3;
use plotters::style::RGBColor;
use robot::arms::elbow::ElbowIk;
use robot::arms::seed_method::seed_step;
use robot::arms::workspace::ElbowWorkspace;
use robot::dynamics::Wrench;
use robot::ik::dls::solve_position;
use robot::kinematics::{forward_kinematics, skeleton};
use robot::model::JointKind;
use robot::preflight::{PreflightError, PreflightOptions, preflight};
use robot::trajectory::Trajectory;
use robot::{Data, DofVisitor, JVec, Model};
use rtbot::launch::check::{self, Refused};
use rtsys::rundir::create_run_dir;
use serde_json::json;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Options of `rtbot plan`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenario file (config/scenarios/*.toml).
    pub scenario: PathBuf,
    /// IK and dynamics step (s).
    #[arg(long, default_value_t = 1e-3, allow_negative_numbers = true)]
    pub dt: f64,
    /// Compute even if a joint passes its position limit (reproduces the seed's figures).
    #[arg(long)]
    pub ignore_joint_limits: bool,
    /// Compute even if a joint needs more torque than its effort limit (marked on the
    /// torque figure either way).
    #[arg(long)]
    pub ignore_effort_limits: bool,
    /// Also integrate the seed's method (open-loop Euler, 6x3 pseudo-inverse, dt 0.05 s).
    #[arg(long)]
    pub compare_seed_method: bool,
    /// Output folder (default runs/<timestamp>-plan/); must be new or empty.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Exit status of a scenario the preflight refuses.
pub const EXIT_REFUSED: i32 = 2;

/// The seed method's step (s).
const SEED_DT_S: f64 = 0.05;

/// Everything `rtbot plan` would refuse, before anything is computed or written: the
/// step, the scenario, the output folder (exit code 2, nothing written).
fn check(a: &Args) -> Result<Scenario, Refused> {
    if !(a.dt.is_finite() && a.dt > 0.0 && a.dt <= 0.1) {
        return Err(Refused(format!("--dt {}: must be in (0, 0.1] s", a.dt)));
    }
    let (sc, _) = check::scenario(&a.scenario)?;
    check::out_folder(a.out.as_deref())?;
    Ok(sc)
}

/// Run `rtbot plan`.
pub fn run(a: Args) -> Result<ExitCode> {
    let sc = match check(&a) {
        Ok(sc) => sc,
        Err(r) => {
            eprintln!("rtbot plan: {r}");
            return Ok(ExitCode::from(EXIT_REFUSED as u8));
        }
    };
    let chain = sc.robot.chain.clone();
    // The elbow arm's start configuration in closed form; other robots by Newton from the hint.
    let elbow = if chain.dof() == 3 {
        chain.clone().into_model::<3>().ok().and_then(|m| ElbowIk::from_model(&m).ok())
    } else {
        None
    };
    let plan =
        robot::dispatch(chain, Planner { sc: &sc, args: &a, elbow }).context("dispatching on the joint count")?;
    match plan {
        Ok(()) => Ok(ExitCode::SUCCESS),
        Err(PlanError::Refused(msg)) => {
            eprintln!("rtbot plan: {}: refused by the preflight check: {msg}", a.scenario.display());
            eprintln!("(--ignore-joint-limits or --ignore-effort-limits compute it anyway, as the seed did)");
            Ok(ExitCode::from(EXIT_REFUSED as u8))
        }
        Err(PlanError::Other(e)) => Err(e),
    }
}

enum PlanError {
    Refused(String),
    Other(anyhow::Error),
}

impl From<anyhow::Error> for PlanError {
    fn from(e: anyhow::Error) -> Self {
        PlanError::Other(e)
    }
}

impl From<rtsys::rundir::RunDirError> for PlanError {
    fn from(e: rtsys::rundir::RunDirError) -> Self {
        PlanError::Other(e.into())
    }
}

struct Planner<'a> {
    sc: &'a Scenario,
    args: &'a Args,
    elbow: Option<ElbowIk>,
}

/// The first instant a joint needs more than its effort limit (the plan's RNEA + J^T w,
/// the controller's feed-forward).
fn effort_violation<const N: usize>(model: &Model<N>, rows: &[Row<N>]) -> Option<PreflightError> {
    rows.iter().find_map(|r| {
        model.joints.iter().enumerate().find(|(i, j)| r.tau[*i].abs() > j.limit.effort_nm).map(|(i, j)| {
            PreflightError::EffortLimit {
                t_s: r.t,
                joint: i,
                name: j.name.clone(),
                tau_nm: r.tau[i],
                limit_nm: j.limit.effort_nm,
            }
        })
    })
}

/// A joint limit crossed (with `--ignore-joint-limits`).
struct Crossing {
    joint: usize,
    t_s: f64,
    kind: JointKind,
    /// rad or m, by `kind`.
    limit: f64,
    worst: f64,
}

impl Crossing {
    fn note(&self) -> String {
        format!(
            "joint {} passes its limit {} at t = {:.3} s (reaches {}): computed with --ignore-joint-limits",
            self.joint + 1,
            self.kind.show(self.limit),
            self.t_s,
            self.kind.show(self.worst)
        )
    }

    /// `plan.json`'s `limit_crossing`: the values in deg for a revolute joint
    /// (`limit_deg`, `worst_deg`), in m for a prismatic one (`limit_m`, `worst_m`).
    fn json(&self) -> serde_json::Value {
        let (unit, scale) = if self.kind == JointKind::Prismatic { ("m", 1.0) } else { ("deg", 1f64.to_degrees()) };
        json!({
            "joint": self.joint + 1,
            "t_s": self.t_s,
            format!("limit_{unit}"): self.limit * scale,
            format!("worst_{unit}"): self.worst * scale,
        })
    }
}

impl DofVisitor for Planner<'_> {
    type Output = Result<(), PlanError>;
    fn visit<const N: usize>(self, model: Model<N>) -> Self::Output {
        plan::<N>(self, model)
    }
}

struct Row<const N: usize> {
    t: f64,
    q: JVec<N>,
    qd: JVec<N>,
    qdd: JVec<N>,
    p: DVec3,
    tau: JVec<N>,
    /// Distance of the tip from the path's straight segments (m); NaN during a
    /// joint-space move, whose tip path is not a straight line.
    deviation_m: f64,
    error_m: f64,
}

/// The rows of the scenario's law replayed along `traj` from `q0` (its joint reference,
/// `tau` its feed-forward torque: for `clik_rnea_pd` RNEA + J^T w at the reference).
fn replay<const N: usize>(
    sc: &Scenario,
    model: &Model<N>,
    traj: &Trajectory,
    q0: &JVec<N>,
    a: &Args,
) -> Result<Vec<Row<N>>, PlanError> {
    let cfg = controller::setup::law_config(sc, q0, !a.ignore_joint_limits);
    let mut law = Law::configure(&sc.controller.law, &cfg).map_err(|e| PlanError::Other(e.into()))?;
    let orientation = forward_kinematics(model, &mut Data::new(model), q0).rot;
    let run = Replay {
        model,
        traj,
        orientation,
        wrench: Wrench::from_array(sc.wrench),
        dt_s: a.dt,
        horizon_s: traj.horizon_s(),
    };
    let mut rows: Vec<Row<N>> = Vec::with_capacity((run.horizon_s / a.dt).round() as usize + 1);
    run.run(&mut law, q0, |k| {
        rows.push(Row {
            t: k.t_s,
            q: k.out.q_d,
            qd: k.out.qd_d,
            qdd: k.out.qdd_d,
            p: k.tip,
            tau: k.out.tau_ff,
            deviation_m: if k.reference.joint.is_some() { f64::NAN } else { traj.distance_from_line(k.tip) },
            error_m: (k.reference.pose.p - k.tip).length(),
        })
    });
    if let Some(r) = rows.iter().find(|r| !(r.tau.iter().all(|v| v.is_finite()) && r.q.iter().all(|v| v.is_finite()))) {
        return Err(anyhow::anyhow!("the IK diverged at t = {:.3} s", r.t).into());
    }
    Ok(rows)
}

fn plan<const N: usize>(pl: Planner<'_>, model: Model<N>) -> Result<(), PlanError> {
    let (sc, a) = (pl.sc, pl.args);
    let traj = sc.trajectory;
    let horizon = traj.horizon_s();
    let workspace = pl.elbow.clone().and_then(|ik| ElbowWorkspace::new(ik).ok());
    let distance = |p: DVec3| workspace.as_ref().map(|w| w.distance(p));
    let q0 = start_configuration(&pl, &model, &distance)?;
    let crossing = run_preflight(a, &model, &traj, &q0, horizon, &distance)?;
    let ik_model = if a.ignore_joint_limits { model.without_position_limits() } else { model.clone() };
    let rows = walk(a, sc, &ik_model, &q0)?;
    let seed = a.compare_seed_method.then(|| seed_method(&ik_model, &traj, &q0, horizon));
    let dir = create_run_dir(a.out.as_deref(), "plan")?;
    write_csv(&dir.join("trajectory.csv"), &rows)?;
    let files = draw(&dir, sc, &ik_model, &rows, seed.as_deref(), crossing.as_ref())?;
    summarize(
        &Outcome {
            sc,
            a,
            horizon,
            q0,
            rows: &rows,
            seed: seed.as_deref(),
            crossing: crossing.as_ref(),
            kinds: model.joints.iter().map(|j| j.kind).collect(),
        },
        &dir,
        &files,
    )
}

/// The start: the elbow arm's closed form (the branch of the hint), else the scenario's
/// joint values or its tip pose solved from the hint.
fn start_configuration<const N: usize>(
    pl: &Planner<'_>,
    model: &Model<N>,
    distance: &dyn Fn(DVec3) -> Option<f64>,
) -> Result<JVec<N>, PlanError> {
    let (sc, a) = (pl.sc, pl.args);
    if sc.q_hint.len() != N && !sc.q_hint.is_empty() {
        return Err(anyhow::anyhow!("q_hint has {} values for a {N}-joint robot", sc.q_hint.len()).into());
    }
    let hint = JVec::<N>::from_fn(|i, _| sc.q_hint.get(i).copied().unwrap_or(0.0));
    let start = sc.trajectory.sample(0.0).p;
    Ok(match &pl.elbow {
        Some(ik) => {
            let h3 = [hint[0], hint[1], hint[2]];
            let q = ik.solve(start, &JVec::<3>::from(h3), |p| distance(p).unwrap_or(f64::NAN));
            match q {
                Ok(q) => JVec::<N>::from_fn(|i, _| q[i]),
                Err(e) if a.ignore_joint_limits => {
                    // Outside the limits at the start: the nearest solution regardless of limits.
                    let mut q = hint;
                    let mut d = Data::new(model);
                    solve_position(model, &mut d, &mut q, start, 1e-12, 100);
                    eprintln!("rtbot plan: warning: start configuration: {e}");
                    q
                }
                Err(e) => return Err(PlanError::Refused(format!("start configuration: {e}"))),
            }
        }
        None => robot::ik::start::start_configuration(model, &sc.start())
            .map_err(|e| PlanError::Refused(format!("start configuration: {e}")))?,
    })
}

/// The preflight; with `--ignore-joint-limits`, the first limit crossing (and the rest
/// checked without position limits).
fn run_preflight<const N: usize>(
    a: &Args,
    model: &Model<N>,
    traj: &Trajectory,
    q0: &JVec<N>,
    horizon: f64,
    distance: &dyn Fn(DVec3) -> Option<f64>,
) -> Result<Option<Crossing>, PlanError> {
    let opts = PreflightOptions { dt_s: a.dt.min(1e-3), horizon_s: horizon, ..Default::default() };
    let mut crossing = None;
    match preflight(model, traj, q0, &opts, distance) {
        Ok(_) => {}
        Err(PreflightError::JointLimit { t_s, joint, kind, limit, worst, .. }) if a.ignore_joint_limits => {
            crossing = Some(Crossing { joint, t_s, kind, limit, worst });
            let lifted = PreflightOptions { check_limits: false, ..opts };
            preflight(&model.without_position_limits(), traj, q0, &lifted, distance)
                .map_err(|e| PlanError::Refused(e.to_string()))?;
        }
        Err(e) => return Err(PlanError::Refused(e.to_string())),
    }

    Ok(crossing)
}

/// The scenario's law along the whole task, one row per `--dt`, checked against the
/// effort limits.
fn walk<const N: usize>(a: &Args, sc: &Scenario, ik_model: &Model<N>, q0: &JVec<N>) -> Result<Vec<Row<N>>, PlanError> {
    let rows = replay(sc, ik_model, &sc.trajectory, q0, a)?;
    if !a.ignore_effort_limits
        && let Some(e) = effort_violation(ik_model, &rows)
    {
        return Err(PlanError::Refused(e.to_string()));
    }
    Ok(rows)
}

/// The seed's own method: open-loop Euler at 0.05 s with the 6x3 pseudo-inverse.
fn seed_method<const N: usize>(
    ik_model: &Model<N>,
    traj: &Trajectory,
    q0: &JVec<N>,
    horizon: f64,
) -> Vec<(f64, f64, DVec3)> {
    let mut q = *q0;
    let mut d = Data::new(ik_model);
    let n = (horizon / SEED_DT_S).round() as usize;
    (0..=n)
        .map(|k| {
            let t = k as f64 * SEED_DT_S;
            let p = seed_step(ik_model, &mut d, &mut q, traj.sample(t).v, SEED_DT_S);
            (t, traj.distance_from_line(p), p)
        })
        .collect()
}

/// What a plan found, for its summary.
struct Outcome<'a, const N: usize> {
    sc: &'a Scenario,
    a: &'a Args,
    horizon: f64,
    q0: JVec<N>,
    rows: &'a [Row<N>],
    seed: Option<&'a [(f64, f64, DVec3)]>,
    crossing: Option<&'a Crossing>,
    /// Each joint's kind (degrees only for revolute joints).
    kinds: Vec<robot::JointKind>,
}

/// `summary.json` and the lines printed.
fn summarize<const N: usize>(o: &Outcome<'_, N>, dir: &Path, files: &[PathBuf]) -> Result<(), PlanError> {
    let (sc, a, horizon, rows, crossing) = (o.sc, o.a, o.horizon, o.rows, o.crossing);
    // f64::max skips the NaN of joint-space moves.
    let max_dev = rows.iter().map(|r| r.deviation_m).fold(0.0, f64::max);
    let max_err = rows.iter().map(|r| r.error_m).fold(0.0, f64::max);
    let max_tau: Vec<f64> = (0..N).map(|j| rows.iter().map(|r| r.tau[j].abs()).fold(0.0, f64::max)).collect();
    let seed_dev = o.seed.map(|s| s.iter().map(|r| r.1).fold(0.0, f64::max));
    let last = rows.last().map(|r| r.q).unwrap_or(o.q0);
    let summary = json!({
        "scenario": sc.name,
        "scenario_file": a.scenario.display().to_string(),
        "dt_s": a.dt,
        "duration_s": horizon,
        "rows": rows.len(),
        "ignore_joint_limits": a.ignore_joint_limits,
        "limit_crossing": crossing.map(Crossing::json),
        "max_deviation_from_line_m": max_dev,
        "max_tracking_error_m": max_err,
        "max_abs_torque_nm": max_tau,
        // Degrees for revolute joints (null for a prismatic one); rad or m for all.
        "q_end_deg": o.kinds.iter().zip(last.iter()).map(|(k, v)| k.degrees(*v)).collect::<Vec<_>>(),
        "q_end": last.as_slice(),
        "joint_kinds": o.kinds.iter().map(|k| k.name()).collect::<Vec<_>>(),
        "seed_method_max_deviation_m": seed_dev,
        "wrench_exerted_on_environment": sc.wrench,
        "figures": files.iter().filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned())).collect::<Vec<_>>(),
    });
    let sj = dir.join("summary.json");
    std::fs::write(&sj, serde_json::to_string_pretty(&summary).context("encoding summary")? + "\n")
        .with_context(|| format!("writing {}", sj.display()))?;

    println!("plan {} ({} rows at dt = {} s over {horizon:.3} s)", sc.name, rows.len(), a.dt);
    if let Some(c) = crossing {
        println!("  WARNING: {}", c.note());
    }
    let joint_rows = rows.iter().filter(|r| r.deviation_m.is_nan()).count();
    let of_moves = if joint_rows > 0 {
        format!(", over the Cartesian moves ({joint_rows} rows of joint-space moves have no line)")
    } else {
        String::new()
    };
    println!("  max deviation from the straight line: {:.3} µm (CLIK){of_moves}", max_dev * 1e6);
    println!("  max tracking error: {:.3} µm", max_err * 1e6);
    if let Some(d) = seed_dev {
        println!("  seed method (open-loop Euler, 6x3 pseudo-inverse, dt = 0.05 s): max deviation {:.4} m", d);
    }
    let taus: Vec<String> = max_tau.iter().enumerate().map(|(j, v)| format!("tau{} {:.2}", j + 1, v)).collect();
    println!("  max |tau| (N m): {}", taus.join(", "));
    let q_end: Vec<String> = o.kinds.iter().zip(last.iter()).map(|(k, v)| k.show(*v).to_string()).collect();
    println!("  q at the end: {}", q_end.join(", "));
    println!("{}", dir.display());
    Ok(())
}

fn write_csv<const N: usize>(path: &Path, rows: &[Row<N>]) -> Result<()> {
    let f = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut w = std::io::BufWriter::new(f);
    let mut head = vec!["t".to_string()];
    for p in ["q", "qd", "qdd"] {
        head.extend((1..=N).map(|j| format!("{p}{j}")));
    }
    head.extend(["x", "y", "z"].map(String::from));
    head.extend((1..=N).map(|j| format!("tau{j}")));
    let io = |e| anyhow::anyhow!("writing {}: {e}", path.display());
    writeln!(w, "{}", head.join(",")).map_err(io)?;
    for r in rows {
        let mut cells = vec![num(r.t)];
        for v in [&r.q, &r.qd, &r.qdd] {
            cells.extend(v.iter().copied().map(num));
        }
        cells.extend([r.p.x, r.p.y, r.p.z].map(num));
        cells.extend(r.tau.iter().copied().map(num));
        writeln!(w, "{}", cells.join(",")).map_err(io)?;
    }
    w.flush().map_err(io)?;
    Ok(())
}

/// The shortest text that reads back to the same `f64` (scientific for tiny and huge values).
fn num(x: f64) -> String {
    let a = x.abs();
    if a == 0.0 || (1e-4..1e7).contains(&a) { format!("{x}") } else { format!("{x:e}") }
}

fn series_per_joint<const N: usize>(
    rows: &[Row<N>],
    name: &str,
    scale: f64,
    f: impl Fn(&Row<N>) -> &JVec<N>,
) -> Vec<Series> {
    (0..N)
        .map(|j| Series::line(format!("{name}{}", j + 1), rows.iter().map(|r| (r.t, f(r)[j] * scale)).collect()))
        .collect()
}

/// The figures of a plan: the 3-D path with the robot, joint angles, velocities,
/// accelerations, torques, and the deviation from the line.
fn draw<const N: usize>(
    dir: &Path,
    sc: &Scenario,
    model: &Model<N>,
    rows: &[Row<N>],
    seed: Option<&[(f64, f64, DVec3)]>,
    crossing: Option<&Crossing>,
) -> Result<Vec<PathBuf>> {
    let f = Figs {
        dir,
        sc,
        tag: format!("scenario {}", sc.name),
        notes: crossing.map(Crossing::note).into_iter().collect(),
    };
    let mut files = draw_3d(&f, model, rows)?;
    files.extend(draw_joints(&f, rows, crossing)?);
    files.extend(draw_torques(&f, model, rows)?);
    files.extend(draw_deviation(&f, rows, seed)?);
    Ok(files)
}

/// What every figure of a plan shares.
struct Figs<'a> {
    dir: &'a Path,
    sc: &'a Scenario,
    tag: String,
    notes: Vec<String>,
}

const RED: RGBColor = RGBColor(200, 0, 0);

fn draw_3d<const N: usize>(f: &Figs<'_>, model: &Model<N>, rows: &[Row<N>]) -> Result<Vec<PathBuf>> {
    let (dir, sc, tag, notes, red) = (f.dir, f.sc, &f.tag, &f.notes, RED);
    let mut data = Data::new(model);
    let mut p3 = Plot3d {
        title: format!("End-effector path and the robot at a few instants ({tag})"),
        labels: ["x (m)".into(), "y (m)".into(), "z (m)".into()],
        notes: notes.clone(),
        ..Default::default()
    };
    let line = sc.trajectory.line();
    p3.series.push(Series3 {
        name: "straight line (reference)".into(),
        points: vec![line.start.to_array(), line.end().to_array()],
        style: Style::Dashed(2),
        color: Some(RGBColor(0, 0, 0)),
    });
    p3.series.push(Series3 {
        name: "end-effector path (CLIK)".into(),
        points: rows.iter().map(|r| r.p.to_array()).collect(),
        style: Style::Line(3),
        color: Some(red),
    });
    let shots = 5;
    for k in 0..shots {
        let i = (k * (rows.len() - 1)) / (shots - 1).max(1);
        let r = &rows[i];
        let pts = skeleton(model, &mut data, &r.q);
        let c = figures::color(k);
        p3.series.push(Series3 {
            name: format!("robot at t = {:.2} s", r.t),
            points: pts.iter().map(|p| p.to_array()).collect(),
            style: Style::Line(3),
            color: Some(c),
        });
        p3.series.push(Series3 {
            name: String::new(),
            points: pts.iter().map(|p| p.to_array()).collect(),
            style: Style::Dots(4),
            color: Some(c),
        });
    }
    figures::save(dir, "ee_path_3d", (1000, 900), &Figure::ThreeD(p3))
}

fn draw_joints<const N: usize>(f: &Figs<'_>, rows: &[Row<N>], crossing: Option<&Crossing>) -> Result<Vec<PathBuf>> {
    let (dir, tag, notes, red, deg) = (f.dir, &f.tag, &f.notes, RED, 1f64.to_degrees());
    let mut files = Vec::new();
    let mut p = LinePlot::new(format!("Joint angles ({tag})"), "t (s)", "joint angle (deg)");
    p.series = series_per_joint(rows, "q", deg, |r| &r.q);
    p.notes = notes.clone();
    if let Some(c) = crossing {
        p.hlines.push(RefLine {
            // In the plot's scale (every joint's value x 180/pi).
            value: c.limit * deg,
            label: match c.kind {
                JointKind::Revolute => format!("joint {} limit {:.0}°", c.joint + 1, c.limit.to_degrees()),
                JointKind::Prismatic => format!("joint {} limit {}", c.joint + 1, c.kind.show(c.limit)),
            },
            color: red,
        });
        p.vlines.push(RefLine { value: c.t_s, label: format!("limit crossed at t = {:.3} s", c.t_s), color: red });
        p.legend_lower = true;
    }
    files.extend(figures::save(dir, "joint_angles", figures::SIZE, &Figure::Plot(p))?);

    let mut p = LinePlot::new(format!("Joint velocities ({tag})"), "t (s)", "joint velocity (deg/s)");
    p.series = series_per_joint(rows, "qd", deg, |r| &r.qd);
    p.notes = notes.clone();
    files.extend(figures::save(dir, "joint_velocities", figures::SIZE, &Figure::Plot(p))?);

    let mut p = LinePlot::new(format!("Joint accelerations ({tag})"), "t (s)", "joint acceleration (deg/s²)");
    p.series = series_per_joint(rows, "qdd", deg, |r| &r.qdd);
    p.notes = notes.clone();
    files.extend(figures::save(dir, "joint_accelerations", figures::SIZE, &Figure::Plot(p))?);

    Ok(files)
}

fn draw_torques<const N: usize>(f: &Figs<'_>, model: &Model<N>, rows: &[Row<N>]) -> Result<Vec<PathBuf>> {
    let (dir, sc, notes) = (f.dir, f.sc, &f.notes);
    let w = sc.wrench;
    let mut p = LinePlot::new(
        format!("Joint torques, RNEA with F = ({:.0}, {:.0}, {:.0}) N on the environment", w[0], w[1], w[2]),
        "t (s)",
        "joint torque (N m)",
    );
    p.series = series_per_joint(rows, "tau", 1.0, |r| &r.tau);
    p.notes = notes.clone();
    for (i, j) in model.joints.iter().enumerate().filter(|(_, j)| j.limit.effort_nm.is_finite()) {
        let near = rows.iter().map(|r| r.tau[i].abs()).fold(0.0, f64::max) >= 0.5 * j.limit.effort_nm;
        if near {
            for sign in [1.0, -1.0] {
                let label = if sign > 0.0 {
                    format!("{} effort limit {} N m", j.name, j.limit.effort_nm)
                } else {
                    String::new()
                };
                p.hlines.push(RefLine { value: sign * j.limit.effort_nm, label, color: RGBColor(200, 0, 0) });
            }
        }
    }
    figures::save(dir, "joint_torques", figures::SIZE, &Figure::Plot(p))
}

fn draw_deviation<const N: usize>(
    f: &Figs<'_>,
    rows: &[Row<N>],
    seed: Option<&[(f64, f64, DVec3)]>,
) -> Result<Vec<PathBuf>> {
    let (dir, tag, line) = (f.dir, &f.tag, f.sc.trajectory.line());
    let mut files = Vec::new();
    // Deviation from the straight line.
    let floor = 1e-4; // µm: the log axis needs a positive value (exactly 0 at t = 0)
    let mut p = LinePlot::new(format!("Deviation from the straight line ({tag})"), "t (s)", "deviation (µm)");
    p.notes = f.notes.clone();
    // Only the Cartesian moves have a line to deviate from.
    let ours: Vec<(f64, f64)> =
        rows.iter().filter(|r| !r.deviation_m.is_nan()).map(|r| (r.t, r.deviation_m * 1e6)).collect();
    match seed {
        Some(s) => {
            p.log_y = true;
            p.series.push(Series::line(
                format!("this project: CLIK, position task, dt = {} ms", rows.get(1).map_or(0.0, |r| r.t * 1e3)),
                ours.iter().map(|&(t, v)| (t, v.max(floor))).collect(),
            ));
            p.series.push(Series::line(
                "seed's method: Euler dt = 50 ms, 6x3 pseudo-inverse, zero angular velocity",
                s.iter().map(|&(t, d, _)| (t, (d * 1e6).max(floor))).collect(),
            ));
            p.legend_lower = true;
        }
        None => p.series.push(Series::line("distance of the end effector from the line", ours)),
    }
    files.extend(figures::save(dir, "deviation", figures::SIZE, &Figure::Plot(p))?);

    if let Some(s) = seed {
        // The seed's path against ours, in the x-z plane.
        let mut p = LinePlot::new("End-effector path in the x-z plane", "x (m)", "z (m)");
        p.series.push(
            Series::dashed("straight line", vec![(line.start.x, line.start.z), (line.end().x, line.end().z)])
                .with_color(RGBColor(0, 0, 0)),
        );
        p.series.push(Series::line("this project (CLIK)", rows.iter().map(|r| (r.p.x, r.p.z)).collect()));
        p.series.push(Series::line("seed's method", s.iter().map(|r| (r.2.x, r.2.z)).collect()));
        p.equal_aspect = true;
        files.extend(figures::save(dir, "path_xz_seed_method", (900, 800), &Figure::Plot(p))?);
    }
    Ok(files)
}
