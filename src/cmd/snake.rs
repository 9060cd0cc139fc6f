//! `rtbot snake`: the seed's snake robot (Question 3): gaits, inverse velocity
//! kinematics and locomotion.
//!
//! * Gaits, each as joint angles vs time and as body shapes at a few instants (FK, top
//!   view on the ground plane x-z and side view x-y; y is up in the snake's base frame):
//!   the seed's sinusoid on the yaw joints with the lifting wave on the pitch joints (the
//!   10-joint model of `config/robots/snake.toml`), Hirose's serpenoid (ERRATA 10) and
//!   the seed's serpenoid formula as written (amplitude 2 alpha0 = 90 deg), both on the
//!   planar variant of the snake (the same links with every joint axis vertical). Every
//!   command is clamped to the +/- 45 deg actuator limits and clamped samples are marked.
//! * Inverse velocity kinematics of the head for the seed's velocity
//!   (`x_dot = 0.5/8 m/s`, `z_dot = pi cos(2 pi t) m/s`, `robot::snake::gaits::track_point`).
//! * Locomotion on the ground with anisotropic viscous friction (Liljeback's model,
//!   `robot::snake::locomotion`) of the `--robot` snake lying on the ground
//!   (`robot::snake::ground`: its yaw joints bend the body, its pitch joints are held at 0,
//!   the pieces between yaw joints are the links; Liljeback's friction and PD gains): CM
//!   path and body snapshots for a straight and a steered (offset gamma) serpenoid, and
//!   the isotropic case that must not progress. Numbers go to `snake.json`.

use crate::figures::{self, Figure, LinePlot, Series};
use anyhow::{Context, Result, bail};
use glam::DVec2;
use plotters::style::RGBColor;
use robot::kinematics::skeleton;
use robot::snake::gaits::{
    ClampStats, Gait, HiroseParams, IvkParams, SeedHeadVelocity, SeedSinusoid, Serpenoid, sample_clamped,
    seed_snake_start, tool_point, track_point,
};
use robot::snake::ground::{FrictionAndGains, PlanarSnake};
use robot::snake::locomotion::{SnakeParams, Trajectory as SnakeRun, simulate};
use robot::spec::RobotSpec;
use robot::{Data, JVec, Model};
use rtsys::rundir::create_run_dir;
use serde_json::json;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// Joints of the seed's snake.
const N: usize = 10;

/// Options of `rtbot snake`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Snake robot file (10 joints).
    #[arg(long, default_value = "config/robots/snake.toml")]
    pub robot: PathBuf,
    /// URDF only: the link that ends the chain.
    #[arg(long, value_name = "LINK")]
    pub tip: Option<String>,
    /// Duration of each locomotion simulation (s).
    #[arg(long, default_value_t = 20.0)]
    pub duration: f64,
    /// Duration of the inverse velocity kinematics run (s); the seed's 8 s by default.
    #[arg(long, default_value_t = 8.0)]
    pub ivk_duration: f64,
    /// Steering offset gamma of the steered gait (deg).
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    pub steer_deg: f64,
    /// Output folder (default runs/<timestamp>-snake/); must be new or empty.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Liljeback's gait: amplitude (deg), frequency (deg/s), phase step (deg).
const LOCO_A_DEG: f64 = 30.0;
const LOCO_OMEGA_DEG_S: f64 = 70.0;
const LOCO_BETA_DEG: f64 = 40.0;
/// Speed along the body curve of the Hirose serpenoid figures (m/s).
const SERPENOID_SPEED_M_S: f64 = 0.25;

/// The three gaits' figures and clamp counts.
struct Gaits {
    seed: ClampStats,
    hirose: Serpenoid,
    hirose_stats: ClampStats,
    as_written: Serpenoid,
    written_stats: ClampStats,
}

/// The three locomotion runs of the robot's planar snake.
struct Locomotion {
    snake: PlanarSnake,
    /// Names of the model's planar joints and held joints.
    planar_names: Vec<String>,
    held_names: Vec<String>,
    params: SnakeParams,
    dt: f64,
    straight: SnakeRun,
    steered: SnakeRun,
    iso: SnakeRun,
}

fn check_args(a: &Args) -> Result<()> {
    if !(a.duration.is_finite() && a.duration > 0.0 && a.duration <= 600.0) {
        bail!("--duration {}: must be in (0, 600] s", a.duration);
    }
    if !(a.ivk_duration.is_finite() && a.ivk_duration > 0.0 && a.ivk_duration <= 600.0) {
        bail!("--ivk-duration {}: must be in (0, 600] s", a.ivk_duration);
    }
    if !(a.steer_deg.is_finite() && a.steer_deg.abs() <= 45.0) {
        bail!("--steer-deg {}: must be within +/- 45 deg", a.steer_deg);
    }
    Ok(())
}

/// Run `rtbot snake`.
pub fn run(a: Args) -> Result<()> {
    check_args(&a)?;
    let text =
        std::fs::read_to_string(&a.robot).with_context(|| format!("reading robot file {}", a.robot.display()))?;
    let spec = RobotSpec::parse_with_tip(&text, &a.robot.display().to_string(), a.tip.as_deref())?;
    let model: Model<N> = spec.chain.into_model::<N>().context("the snake command needs the 10-joint snake")?;
    let planar = robot::snake::planar_model(&model)?;
    let dir = create_run_dir(a.out.as_deref(), "snake")?;
    let mut files = Vec::new();
    let gaits = gaits(&dir, &model, &planar, &mut files)?;
    // Inverse velocity kinematics of the head.
    let q0 = seed_snake_start::<N>();
    let reference = SeedHeadVelocity { start_m: tool_point(&model, &q0), scale: 1.0 };
    let ivk = track_point(&model, &q0, &reference, &IvkParams { duration_s: a.ivk_duration, ..Default::default() })?;
    files.extend(ivk_figures(&dir, &model, &ivk)?);
    let loco = locomotion(&a, &model)?;
    files.extend(locomotion_figures(&dir, &loco.params, &loco.straight, &loco.steered, &loco.iso, a.steer_deg)?);
    let summary = summary_json(&a, &gaits, &ivk, &loco, &files);
    let path = dir.join("snake.json");
    std::fs::write(&path, serde_json::to_string_pretty(&summary).context("encoding snake.json")? + "\n")
        .with_context(|| format!("writing {}", path.display()))?;
    print_summary(&a, &gaits, &ivk, &loco);
    println!("{}", dir.display());
    Ok(())
}

/// The seed's gait, Hirose's serpenoid, and the seed's serpenoid formula as written.
fn gaits(dir: &Path, model: &Model<N>, planar: &Model<N>, files: &mut Vec<PathBuf>) -> Result<Gaits> {
    let seed_title = "Seed gait: lifting wave on the pitch joints, sinusoid on the yaw joints";
    let seed = gait_figures(dir, model, &SeedSinusoid::seed(), "gait_seed", seed_title, 8.0, true, files)?;
    let hirose = Serpenoid::hirose(&HiroseParams::seed(SERPENOID_SPEED_M_S))?;
    let title = format!(
        "Hirose serpenoid (alpha0 = 45°, Kn = 1, L = 1 m, n = 10, v = {SERPENOID_SPEED_M_S} m/s): A = {:.1}°",
        hirose.amplitude_rad.to_degrees()
    );
    let period = 2.0 * PI / hirose.omega_rad_s;
    let hirose_stats = gait_figures(dir, planar, &hirose, "gait_serpenoid", &title, period, false, files)?;
    // The seed's formula as written: -2 alpha0 sin(Kn pi s / L + 2 Kn pi i / n), s = v t.
    let kn = 1.0;
    let as_written = Serpenoid {
        joints: N,
        amplitude_rad: 2.0 * std::f64::consts::FRAC_PI_4,
        omega_rad_s: kn * PI * SERPENOID_SPEED_M_S / 1.0,
        beta_rad: 2.0 * kn * PI / N as f64,
        phase0_rad: 2.0 * kn * PI / N as f64 + PI,
        offset_rad: 0.0,
    };
    let title = "Seed's serpenoid formula as written: A = 2 alpha0 = 90°, clamped to the ±45° actuators";
    let period = 2.0 * PI / as_written.omega_rad_s;
    let written_stats =
        gait_figures(dir, planar, &as_written, "gait_serpenoid_as_written", title, period, false, files)?;
    Ok(Gaits { seed, hirose, hirose_stats, as_written, written_stats })
}

/// The robot's snake on the ground with Liljeback's friction and gains: straight,
/// steered by `--steer-deg`, and with isotropic friction.
fn locomotion(a: &Args, model: &Model<N>) -> Result<Locomotion> {
    let snake = PlanarSnake::from_model(model, &FrictionAndGains::liljeback())
        .with_context(|| format!("{} as a planar snake on the ground", a.robot.display()))?;
    let names = |js: &[usize]| js.iter().map(|&j| model.joints[j].name.clone()).collect::<Vec<_>>();
    let (planar_names, held_names) = (names(&snake.planar_joints), names(&snake.held_joints));
    let params = snake.params;
    let dt = params.stable_step_s().min(1e-3);
    let joints = params.links - 1;
    let gait = |gamma_deg: f64| {
        Serpenoid::time_form(
            joints,
            LOCO_A_DEG.to_radians(),
            LOCO_OMEGA_DEG_S.to_radians(),
            LOCO_BETA_DEG.to_radians(),
            gamma_deg.to_radians(),
        )
    };
    let snaps: Vec<f64> = (0..=4).map(|k| a.duration * k as f64 / 4.0).collect();
    let straight = simulate(&params, gait(0.0)?, a.duration, dt, &snaps).context("straight gait")?;
    let steered = simulate(&params, gait(a.steer_deg)?, a.duration, dt, &snaps).context("steered gait")?;
    let iso_params = SnakeParams { c_n: params.c_t, ..params };
    let iso = simulate(&iso_params, gait(0.0)?, a.duration, dt, &snaps).context("isotropic friction")?;
    Ok(Locomotion { snake, planar_names, held_names, params, dt, straight, steered, iso })
}

fn clamps(s: &ClampStats) -> serde_json::Value {
    json!({"samples": s.samples, "clamped_samples": s.clamped_samples, "clamped_values": s.clamped_values})
}

/// `snake.json`.
fn summary_json(
    a: &Args,
    g: &Gaits,
    ivk: &robot::snake::gaits::IvkRun<N>,
    l: &Locomotion,
    files: &[PathBuf],
) -> serde_json::Value {
    let p = &l.params;
    json!({
        "forward_speed_m_s": l.straight.average_forward_speed_m_s,
        "straight_displacement_m": l.straight.net_displacement_m.to_array(),
        "straight_heading_change_rad": l.straight.heading_change_rad,
        "steered_forward_speed_m_s": l.steered.average_forward_speed_m_s,
        "steered_heading_change_rad": l.steered.heading_change_rad,
        "steered_offset_deg": a.steer_deg,
        "isotropic_displacement_m": l.iso.net_displacement_m.length(),
        "isotropic_forward_speed_m_s": l.iso.average_forward_speed_m_s,
        "locomotion": {
            "duration_s": a.duration, "dt_s": l.dt, "links": p.links, "half_length_m": p.half_length_m,
            "mass_kg": p.mass_kg, "inertia_kg_m2": p.inertia_kg_m2, "joint_limit_deg": p.joint_limit_rad.to_degrees(),
            "max_torque_nm": p.max_torque_nm, "c_t": p.c_t, "c_n": p.c_n, "kp": p.kp, "kd": p.kd,
            "gait_amplitude_deg": LOCO_A_DEG, "gait_omega_deg_s": LOCO_OMEGA_DEG_S, "gait_beta_deg": LOCO_BETA_DEG,
            "straight_clamps": clamps(&l.straight.clamps),
            "planar_joints": l.planar_names, "held_joints": l.held_names,
            "body_length_m": p.body_length_m(), "robot_length_m": l.snake.robot_length_m(),
            "robot_mass_kg": l.snake.robot_mass_kg(), "exact": l.snake.exact(),
            "pieces": l.snake.pieces.iter().map(|q| json!({
                "modules": (q.bodies.start + 1..=q.bodies.end).collect::<Vec<_>>(), "length_m": q.length_m, "mass_kg": q.mass_kg,
                "inertia_kg_m2": q.inertia_kg_m2,
            })).collect::<Vec<_>>(),
        },
        "gaits": {
            "seed_sinusoid_clamps": clamps(&g.seed),
            "hirose_serpenoid_amplitude_deg": g.hirose.amplitude_rad.to_degrees(),
            "hirose_serpenoid_clamps": clamps(&g.hirose_stats),
            "seed_formula_as_written_amplitude_deg": g.as_written.amplitude_rad.to_degrees(),
            "seed_formula_as_written_clamps": clamps(&g.written_stats),
        },
        "ivk": {
            "duration_s": a.ivk_duration,
            "max_error_m": ivk.max_error_m,
            "rms_error_m": ivk.rms_error_m,
            "max_joint_rate_rad_s": ivk.max_joint_rate_rad_s,
            "clamps": clamps(&ivk.clamps),
        },
        "figures": files.iter().filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned())).collect::<Vec<_>>(),
    })
}

fn print_summary(a: &Args, g: &Gaits, ivk: &robot::snake::gaits::IvkRun<N>, l: &Locomotion) {
    println!("snake:");
    println!(
        "  serpenoid amplitude {:.1}° (seed's formula as written: {:.0}°, {} of {} samples clamped)",
        g.hirose.amplitude_rad.to_degrees(),
        g.as_written.amplitude_rad.to_degrees(),
        g.written_stats.clamped_samples,
        g.written_stats.samples
    );
    println!(
        "  head IVK over {} s: max error {:.2} mm, rms {:.2} mm, {} clamped steps",
        a.ivk_duration,
        ivk.max_error_m * 1e3,
        ivk.rms_error_m * 1e3,
        ivk.clamps.clamped_samples
    );
    let (p, s) = (&l.params, &l.snake);
    println!(
        "  planar snake on the ground: {} links of {:.3} m, {:.3} kg (yaw joints {}; held at 0: {}){}",
        p.links,
        2.0 * p.half_length_m,
        p.mass_kg,
        l.planar_names.join(" "),
        l.held_names.join(" "),
        if s.exact() {
            String::new()
        } else {
            format!(
                "; {:.2} m and {:.2} kg where the robot is {:.2} m and {:.2} kg (its end pieces differ)",
                p.body_length_m(),
                p.mass_kg * p.links as f64,
                s.robot_length_m(),
                s.robot_mass_kg()
            )
        }
    );
    println!(
        "  locomotion ({} s): forward speed {:.4} m/s straight, {:.4} m/s steered (heading change {:.1}°), \
         isotropic friction displacement {:.2e} m",
        a.duration,
        l.straight.average_forward_speed_m_s,
        l.steered.average_forward_speed_m_s,
        l.steered.heading_change_rad.to_degrees(),
        l.iso.net_displacement_m.length()
    );
}

/// Joint-angle and body-shape figures of one gait over `duration` (s); returns the clamp counts.
#[allow(clippy::too_many_arguments)]
fn gait_figures<G: Gait>(
    dir: &Path,
    model: &Model<N>,
    gait: &G,
    name: &str,
    title: &str,
    duration: f64,
    split_pitch_yaw: bool,
    files: &mut Vec<PathBuf>,
) -> Result<ClampStats> {
    let samples = sample_gait(model, gait, duration)?;
    let limit = model.joints[0].limit.upper_rad.to_degrees();
    let fig = if split_pitch_yaw {
        let pitch: Vec<usize> = (0..N).filter(|&j| !SeedSinusoid::is_yaw(j)).collect();
        let yaw: Vec<usize> = (0..N).filter(|&j| SeedSinusoid::is_yaw(j)).collect();
        Figure::Panels {
            title: title.into(),
            panels: vec![
                joint_panel(&samples, limit, "Pitch joints (1, 3, .., 9)", &pitch),
                joint_panel(&samples, limit, "Yaw joints (2, 4, .., 10)", &yaw),
            ],
            cols: 2,
        }
    } else {
        let all: Vec<usize> = (0..N).collect();
        let mut p = joint_panel(&samples, limit, title, &all);
        p.title = title.into();
        Figure::Plot(p)
    };
    files.extend(figures::save(dir, &format!("{name}_joints"), (1400, 650), &fig)?);
    let shape = shape_figure(model, gait, title, duration)?;
    files.extend(figures::save(dir, &format!("{name}_shape"), (1400, 650), &shape)?);
    Ok(samples.stats)
}

/// A gait sampled at 401 instants over its duration: each joint's clamped angle (deg)
/// against time (s), the clamped samples alone, and the clamp counts.
struct GaitSamples {
    angles: Vec<Vec<(f64, f64)>>,
    clamped: Vec<Vec<(f64, f64)>>,
    stats: ClampStats,
}

/// Sample `gait` at `t = 0, dt, .., duration` (s, `dt = duration / 400`), clamped to the
/// model's limits.
fn sample_gait<G: Gait>(model: &Model<N>, gait: &G, duration: f64) -> Result<GaitSamples> {
    let dt = duration / 400.0;
    let mut stats = ClampStats::default();
    let (mut q, mut qd) = (JVec::<N>::zeros(), JVec::<N>::zeros());
    let mut angles: Vec<Vec<(f64, f64)>> = vec![Vec::new(); N];
    let mut clamped: Vec<Vec<(f64, f64)>> = vec![Vec::new(); N];
    for k in 0..=400 {
        let t = k as f64 * dt;
        sample_clamped(model, gait, t, &mut q, &mut qd, &mut stats)?;
        for j in 0..N {
            let deg = q[j].to_degrees();
            angles[j].push((t, deg));
            if (gait.joint(j, t).0 - q[j]).abs() > 1e-12 {
                clamped[j].push((t, deg));
            }
        }
    }
    Ok(GaitSamples { angles, clamped, stats })
}

/// Joint angles (deg) of the joints `js` against time, their clamped samples marked, and
/// the actuator limits `+/- limit` (deg) as reference lines.
fn joint_panel(samples: &GaitSamples, limit: f64, sub: &str, js: &[usize]) -> LinePlot {
    let mut p = LinePlot::new(sub, "t (s)", "joint angle (deg)");
    for &j in js {
        p.series
            .push(Series::line(format!("joint {}", j + 1), samples.angles[j].clone()).with_color(figures::color(j)));
    }
    let marks: Vec<(f64, f64)> = js.iter().flat_map(|&j| samples.clamped[j].iter().copied()).collect();
    if !marks.is_empty() {
        p.series
            .push(Series::crosses(format!("clamped samples ({})", marks.len()), marks).with_color(RGBColor(0, 0, 0)));
    }
    for v in [limit, -limit] {
        let label = if v > 0.0 { format!("actuator limits ±{limit:.0}°") } else { String::new() };
        p.hlines.push(figures::RefLine { value: v, label, color: RGBColor(200, 0, 0) });
    }
    p.y_range = Some((-limit * 1.35, limit * 1.35));
    p
}

/// Body shapes (FK of the clamped gait) at `t = 0, 1/4, 1/2, 3/4` of `duration` (s):
/// top view on the ground plane (x-z) and side view (x-y), in m.
fn shape_figure<G: Gait>(model: &Model<N>, gait: &G, title: &str, duration: f64) -> Result<Figure> {
    let (mut q, mut qd) = (JVec::<N>::zeros(), JVec::<N>::zeros());
    let mut data = Data::new(model);
    let mut top = LinePlot::new("Top view: ground plane", "x (m)", "z (m)");
    let mut side = LinePlot::new("Side view", "x (m)", "y (up) (m)");
    for (k, t) in (0..4).map(|k| (k, duration * k as f64 / 4.0)) {
        sample_clamped(model, gait, t, &mut q, &mut qd, &mut ClampStats::default())?;
        let pts = skeleton(model, &mut data, &q);
        let c = figures::color(k);
        top.series.push(Series::line(format!("t = {t:.2} s"), pts.iter().map(|p| (p.x, p.z)).collect()).with_color(c));
        top.series.push(Series::dots("", pts.iter().map(|p| (p.x, p.z)).collect()).with_color(c));
        side.series.push(Series::line(format!("t = {t:.2} s"), pts.iter().map(|p| (p.x, p.y)).collect()).with_color(c));
        side.series.push(Series::dots("", pts.iter().map(|p| (p.x, p.y)).collect()).with_color(c));
    }
    top.equal_aspect = true;
    side.equal_aspect = true;
    Ok(Figure::Panels { title: format!("{title}: body shape (FK)"), panels: vec![top, side], cols: 2 })
}

fn ivk_figures(dir: &Path, model: &Model<N>, run: &robot::snake::gaits::IvkRun<N>) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let mut p = LinePlot::new(
        "Snake head IVK for the seed's velocity (x' = 0.5/8 m/s, z' = π cos 2πt m/s): joint angles",
        "t (s)",
        "joint angle (deg)",
    );
    let mut marks = Vec::new();
    for j in 0..N {
        p.series.push(Series::line(
            format!("joint {}", j + 1),
            run.samples.iter().map(|s| (s.t_s, s.q[j].to_degrees())).collect(),
        ));
        let lim = &model.joints[j].limit;
        marks.extend(
            run.samples
                .iter()
                .filter(|s| s.clamped > 0 && (s.q[j] <= lim.lower_rad || s.q[j] >= lim.upper_rad))
                .map(|s| (s.t_s, s.q[j].to_degrees())),
        );
    }
    if !marks.is_empty() {
        p.series.push(Series::crosses(format!("clamped ({})", marks.len()), marks).with_color(RGBColor(0, 0, 0)));
    }
    files.extend(figures::save(dir, "ivk_joints", (1300, 700), &Figure::Plot(p))?);

    let req = |f: fn(&robot::snake::gaits::IvkSample<N>) -> f64| run.samples.iter().map(|s| (s.t_s, f(s))).collect();
    let px = LinePlot::new("Head x vs time", "t (s)", "x (m)")
        .with(Series::dashed("requested", req(|s| s.requested_m.x)))
        .with(Series::line("tracked (FK)", req(|s| s.reached_m.x)));
    let pz = LinePlot::new("Head z vs time", "t (s)", "z (m)")
        .with(Series::dashed("requested", req(|s| s.requested_m.z)))
        .with(Series::line("tracked (FK)", req(|s| s.reached_m.z)));
    let pe = LinePlot::new("Tracking error", "t (s)", "|requested - tracked| (mm)")
        .with(Series::line("error", req(|s| (s.requested_m - s.reached_m).length() * 1e3)));
    let mut path = LinePlot::new("Head path on the ground plane", "x (m)", "z (m)")
        .with(Series::dashed("requested", run.samples.iter().map(|s| (s.requested_m.x, s.requested_m.z)).collect()))
        .with(Series::line("tracked (FK)", run.samples.iter().map(|s| (s.reached_m.x, s.reached_m.z)).collect()));
    path.equal_aspect = true;
    files.extend(figures::save(
        dir,
        "ivk_tracking",
        (1400, 1000),
        &Figure::Panels {
            title: format!(
                "Snake head: tracked vs requested (max error {:.2} mm, rms {:.2} mm)",
                run.max_error_m * 1e3,
                run.rms_error_m * 1e3
            ),
            panels: vec![px, pz, path, pe],
            cols: 2,
        },
    )?);
    Ok(files)
}

/// The body as a polyline through the joints, from the link centres and angles.
fn body_polyline(params: &SnakeParams, centres: &[DVec2], angles: &[f64]) -> Vec<(f64, f64)> {
    let l = params.half_length_m;
    let mut pts = Vec::with_capacity(centres.len() + 1);
    if let (Some(c0), Some(a0)) = (centres.first(), angles.first()) {
        let p = *c0 - DVec2::new(a0.cos(), a0.sin()) * l;
        pts.push((p.x, p.y));
    }
    for (c, a) in centres.iter().zip(angles) {
        let p = *c + DVec2::new(a.cos(), a.sin()) * l;
        pts.push((p.x, p.y));
    }
    pts
}

fn locomotion_figures(
    dir: &Path,
    params: &SnakeParams,
    straight: &SnakeRun,
    steered: &SnakeRun,
    iso: &SnakeRun,
    steer_deg: f64,
) -> Result<Vec<PathBuf>> {
    let panel = |title: String, run: &SnakeRun, extra: Option<&SnakeRun>| {
        let mut p = LinePlot::new(title, "x (m)", "y (m)");
        p.series.push(
            Series::line("CM path", run.cm_path.iter().map(|s| (s.cm_m.x, s.cm_m.y)).collect())
                .with_color(RGBColor(0, 0, 0)),
        );
        if let Some(e) = extra {
            p.series.push(
                Series::line("CM path, isotropic friction", e.cm_path.iter().map(|s| (s.cm_m.x, s.cm_m.y)).collect())
                    .with_color(RGBColor(200, 0, 0))
                    .with_style(figures::Style::Line(4)),
            );
        }
        for (k, s) in run.snapshots.iter().enumerate() {
            let c = figures::color(k);
            p.series.push(
                Series::line(
                    format!("body at t = {:.1} s", s.t_s),
                    body_polyline(params, &s.link_centres_m, &s.link_angles_rad),
                )
                .with_color(c)
                .with_style(figures::Style::Line(3)),
            );
            p.series.push(Series::dots("", s.link_centres_m.iter().map(|c| (c.x, c.y)).collect()).with_color(c));
        }
        p.equal_aspect = true;
        p.legend_lower = true;
        p
    };
    let a = panel(
        format!("Straight (γ = 0): forward speed {:.3} m/s", straight.average_forward_speed_m_s),
        straight,
        Some(iso),
    );
    let b = panel(
        format!(
            "Steered (γ = {steer_deg}°): speed {:.3} m/s, heading {:+.0}°",
            steered.average_forward_speed_m_s,
            steered.heading_change_rad.to_degrees()
        ),
        steered,
        None,
    );
    let title = format!(
        "Snake locomotion ({} links of {:.2} m, {:.2} kg), anisotropic viscous friction (c_t = {}, c_n = {} N s/m), φ = {LOCO_A_DEG}° sin({LOCO_OMEGA_DEG_S}°/s t + {LOCO_BETA_DEG}° i) + γ",
        params.links,
        2.0 * params.half_length_m,
        params.mass_kg,
        params.c_t,
        params.c_n
    );
    figures::save(dir, "locomotion", (1600, 800), &Figure::Panels { title, panels: vec![a, b], cols: 2 })
}
