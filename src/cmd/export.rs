//! `rtbot export urdf FILE.toml [--out FILE]`: the URDF of a TOML (DH) robot, exact to
//! the last bit (reading it back gives the same model hash; [`robot::spec::urdf_write`]).
//!
//! `rtbot export mcap RUN_DIR [--scenario FILE] [--out FILE]`: `run.mcap` of an older
//! run folder from its `samples.csv` and `states.csv` (the channels of `docs/foxglove.md`
//! but `/commands`, which the CSV does not hold), written to a temporary file renamed
//! into place only when whole.
//!
//! `rtbot export mjcf ROBOT_FILE [--tip LINK] [--scenario FILE] [--out FILE]`: the MuJoCo model
//! (MJCF) of a robot file (TOML or URDF; revolute joints as hinges, prismatic as slides, as the MuJoCo driver's
//! hash check expects), generated from the same [`robot::Model`] the controller and
//! the simulator compute with, so that the MuJoCo driver (`drivers/mujoco/`) and this
//! project cannot drift apart.
//!
//! What the model holds, and why:
//!
//! - One `<body>` per joint, nested base to tip. Body `i` sits at
//!   `Model::joints[i].placement` in its parent (`pos` and `xyaxes`, the first two
//!   columns of the rotation matrix) and carries a `hinge` about its local z (a revolute
//!   joint: pose `body[i-1] * placement[i] * Rz(q[i])`) or a `slide` along it (a prismatic
//!   one: `... * Tz(q[i])`), as in [`robot::model`]. A joint gets a `range` only where
//!   both limits are finite.
//! - `<inertial>` with the link's mass, centre of mass and full inertia tensor about the
//!   centre of mass in body axes (`fullinertia = Ixx Iyy Izz Ixy Ixz Iyz`);
//!   `inertiafromgeom="false"` so that no geom adds mass.
//! - Joint `damping`, `armature` and `frictionloss` 0: MuJoCo's M(q) and bias forces
//!   then equal CRBA and RNEA of the robot crate (checked by `tests/mujoco_crosscheck.rs`).
//! - One `motor` per joint (gear 1, `ctrlrange` = the effort limit).
//! - Visual geoms (the tubes from each joint to the next joint or the tool, the base
//!   post) have `contype = conaffinity = 0`: they never collide. The only colliding
//!   geom of the arm is a small sphere (radius [`EE_RADIUS_M`]) at the tool point.
//! - The end-effector `site` named `ee` at the tool pose.
//! - With `--scenario` and an enabled `[wall]` or `[contact]`: the plane as a frictionless
//!   (`condim 1`) MuJoCo plane whose `zaxis` is the plane's normal. The simulator's
//!   contact is a point at the tool with the plane; the MuJoCo plane is moved back by
//!   `EE_RADIUS_M` along the normal so that the sphere touches it exactly when the tool
//!   point reaches the plane (centred where the start point projects onto it). MuJoCo's soft contact is set by a
//!   time constant and damping ratio (`solref`), relative to the effective mass, not in
//!   N/m: [`WALL_SOLREF`] gives a static stiffness of the same order as the scenario's
//!   (`~ 9 m_eff / tc^2`, about 2e5 N/m for m_eff ~ 10 kg).
//! - `timestep = 1 / (rate_hz * substeps)` from the scenario (1 kHz x 10 without one),
//!   `integrator = "Euler"`: MuJoCo's Euler is semi-implicit (velocity first, then
//!   position with the new velocity), the same scheme as the simulator's plant; with no
//!   joint damping it has no implicit part.
//! - Gravity from the model.
//! - `<custom>`: `rtbot_model_hash` (text, `0x` + 16 hex digits, [`robot::Model::hash`]),
//!   `rtbot_contract_version`, and `rtbot_hash_words`: the 64-bit words FNV-1a hashes, in
//!   order, as hex (the joint count, then per joint the placement, limits, mass, centre
//!   of mass and inertia, then the tool and gravity) so a driver can recompute the hash
//!   and read the exact limits (infinite ones included). With `--scenario`: the hardware
//!   settings (`rtbot_rate_hz`, `rtbot_substeps`, `rtbot_watchdog_periods`,
//!   `rtbot_torque_rate_limit`, `rtbot_noise`, `rtbot_transport_delay_periods`,
//!   `rtbot_fifo_priority`, `rtbot_exit_after_controller_lost_s` (0: serve forever),
//!   `rtbot_wall`) and the keyframe `start` (the scenario's start
//!   configuration).

use anyhow::{Context, Result, bail};
use contract::scenario::Scenario;
use glam::{DMat3, DVec3};
use robot::{Model, Pose};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Radius of the colliding sphere at the tool point (m).
pub const EE_RADIUS_M: f64 = 0.01;
/// `solref` of the wall contact: time constant (s) and damping ratio.
pub const WALL_SOLREF: (f64, f64) = (0.02, 1.0);
/// `solimp` of the wall contact (MuJoCo's default).
pub const WALL_SOLIMP: [f64; 3] = [0.9, 0.95, 0.001];

/// Options of `rtbot export`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub what: What,
}

/// What to export.
#[derive(clap::Subcommand, Debug)]
pub enum What {
    /// The MuJoCo model (MJCF XML) of a robot file.
    Mjcf(MjcfArgs),
    /// The URDF of a TOML robot (same model hash when read back).
    Urdf(UrdfArgs),
    /// run.mcap of a run folder from its samples.csv and states.csv.
    Mcap(McapArgs),
}

/// Options of `rtbot export mcap`.
#[derive(clap::Args, Debug)]
pub struct McapArgs {
    /// The run folder (with samples.csv and states.csv).
    pub run_dir: PathBuf,
    /// The run's scenario (its robot); default: the one its report.json names.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Write here instead of RUN_DIR/run.mcap (never over an existing file).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Options of `rtbot export urdf`.
#[derive(clap::Args, Debug)]
pub struct UrdfArgs {
    /// Robot file (TOML).
    pub robot: PathBuf,
    /// Write here instead of stdout.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Options of `rtbot export mjcf`.
#[derive(clap::Args, Debug)]
pub struct MjcfArgs {
    /// Robot file (TOML or URDF).
    pub robot: PathBuf,
    /// URDF only: the link that ends the chain.
    #[arg(long, value_name = "LINK")]
    pub tip: Option<String>,
    /// Scenario: the wall, the time step (rate and substeps), the start keyframe and the
    /// hardware settings. Its robot must be the same model as ROBOT.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Write here instead of stdout.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Run `rtbot export`.
pub fn run(a: Args) -> Result<()> {
    match a.what {
        What::Mjcf(m) => run_mjcf(m),
        What::Urdf(u) => run_urdf(u),
        What::Mcap(m) => super::export_mcap::run(m),
    }
}

fn run_urdf(a: UrdfArgs) -> Result<()> {
    let spec = super::robot::load(&a.robot, None)?;
    let xml = robot::spec::urdf_write::to_urdf(&spec).with_context(|| format!("exporting {}", a.robot.display()))?;
    write_out(a.out.as_deref(), &xml)
}

fn write_out(out: Option<&std::path::Path>, text: &str) -> Result<()> {
    match out {
        Some(p) => std::fs::write(p, text).with_context(|| format!("writing {}", p.display())),
        None => {
            print!("{text}");
            Ok(())
        }
    }
}

fn run_mjcf(a: MjcfArgs) -> Result<()> {
    let scenario = match &a.scenario {
        Some(p) => Some(Scenario::load(p).context("cannot load the scenario")?),
        None => None,
    };
    // Without --tip, the scenario's robot file ends at the scenario's `tip`.
    let same_file = |s: &Scenario| std::fs::canonicalize(&s.robot_path).ok() == std::fs::canonicalize(&a.robot).ok();
    let spec = match &scenario {
        Some(s) if a.tip.is_none() && same_file(s) => s.robot.clone(),
        _ => super::robot::load(&a.robot, a.tip.as_deref())?,
    };
    let xml = robot::dispatch(spec.chain, Visit { scenario: scenario.as_ref() })??;
    write_out(a.out.as_deref(), &xml)
}

struct Visit<'a> {
    scenario: Option<&'a Scenario>,
}

impl robot::DofVisitor for Visit<'_> {
    type Output = Result<String>;
    fn visit<const N: usize>(self, model: Model<N>) -> Result<String> {
        mjcf(&model, self.scenario)
    }
}

/// A number as MJCF text: the shortest decimal that parses back to the same f64.
fn f(x: f64) -> String {
    if x == 0.0 { "0".into() } else { format!("{x:?}") }
}

/// Where the MuJoCo plane goes: the start point projected onto the contact plane, moved
/// back by [`EE_RADIUS_M`] along the normal (m).
fn plane_centre(w: &contract::scenario::Wall, start: DVec3) -> DVec3 {
    let on_plane = start - w.normal * (start - w.point_m).dot(w.normal);
    on_plane - w.normal * EE_RADIUS_M
}

/// A unit direction as MJCF text, shortest form (`-1 0 0`).
fn direction(v: DVec3) -> String {
    let g = |x: f64| if x == 0.0 { "0".to_string() } else { format!("{x}") };
    format!("{} {} {}", g(v.x), g(v.y), g(v.z))
}

fn v3(v: DVec3) -> String {
    format!("{} {} {}", f(v.x), f(v.y), f(v.z))
}

/// `pos` and `xyaxes` of a pose.
fn frame_attrs(p: &Pose) -> String {
    format!(r#"pos="{}" xyaxes="{} {}""#, v3(p.pos), v3(p.rot.x_axis), v3(p.rot.y_axis))
}

fn fullinertia(i: &DMat3) -> String {
    // Column-major: x_axis is the first column; the tensor is symmetric.
    let (ixx, iyy, izz) = (i.x_axis.x, i.y_axis.y, i.z_axis.z);
    let (ixy, ixz, iyz) = (i.y_axis.x, i.z_axis.x, i.z_axis.y);
    format!("{} {} {} {} {} {}", f(ixx), f(iyy), f(izz), f(ixy), f(ixz), f(iyz))
}

/// The 64-bit words [`robot::Model::hash`] feeds to FNV-1a, in its order (-0.0 as 0.0).
pub fn hash_words<const N: usize>(m: &Model<N>) -> Vec<u64> {
    m.hash_words()
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The MJCF document of `m` (with the wall, time step, keyframe and hardware settings of
/// `scenario`, when given).
pub fn mjcf<const N: usize>(m: &Model<N>, scenario: Option<&Scenario>) -> Result<String> {
    let words = exportable_words(m)?;
    let (rate_hz, substeps) = scenario.map_or((1000.0, 10), |s| (s.rate_hz, s.hardware.substeps.max(1)));
    let timestep = 1.0 / (rate_hz * substeps as f64);
    let q0 = match scenario {
        Some(s) => Some(start_of(m, s)?),
        None => None,
    };
    let mut x = String::new();
    let name = xml_escape(&m.name);
    let _ = writeln!(x, "<!-- Generated by `rtbot export mjcf` from the robot file; do not edit. -->");
    let _ = writeln!(x, r#"<mujoco model="{name}">"#);
    let _ = writeln!(x, r#"  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>"#);
    let _ = writeln!(
        x,
        r#"  <option timestep="{}" integrator="Euler" gravity="{}" cone="pyramidal"/>"#,
        f(timestep),
        v3(m.gravity)
    );
    custom_section(&mut x, m, &words, scenario);
    world_start(&mut x, m, scenario);
    bodies_section(&mut x, m);
    actuators_and_keyframe(&mut x, m, q0.as_ref());
    let _ = writeln!(x, "</mujoco>");
    Ok(x)
}

/// The hash words of `m`, if the export covers its joints and reproduces its hash.
fn exportable_words<const N: usize>(m: &Model<N>) -> Result<Vec<u64>> {
    let words = hash_words(m);
    if robot::model::fnv1a(&words) != m.hash {
        bail!("internal: the exported hash words do not reproduce robot::Model::hash (model.rs changed?)");
    }
    Ok(words)
}

/// The start configuration of `s`, whose robot must be `m`.
fn start_of<const N: usize>(m: &Model<N>, s: &Scenario) -> Result<robot::JVec<N>> {
    let sm: Model<N> = s
        .robot
        .chain
        .clone()
        .into_model::<N>()
        .map_err(|e| anyhow::anyhow!("the scenario's robot is another robot: {e}"))?;
    if sm.hash != m.hash {
        bail!(
            "the scenario's robot {} (model hash {:#018x}) is not ROBOT (model hash {:#018x})",
            s.robot_path.display(),
            sm.hash,
            m.hash
        );
    }
    robot::ik::start::start_configuration(m, &s.start())
        .map_err(|e| anyhow::anyhow!("{}, [start]: {e}", s.path.display()))
}

/// `<custom>`: the model hash, its words, the contract version and the scenario's
/// hardware settings.
fn custom_section<const N: usize>(x: &mut String, m: &Model<N>, words: &[u64], scenario: Option<&Scenario>) {
    let _ = writeln!(x, "  <custom>");
    let _ = writeln!(x, r#"    <text name="rtbot_model_hash" data="{:#018x}"/>"#, m.hash);
    let _ = writeln!(x, r#"    <numeric name="rtbot_contract_version" data="{}"/>"#, contract::wire::CONTRACT_VERSION);
    let hex: Vec<String> = words.iter().map(|w| format!("{w:016x}")).collect();
    let _ = writeln!(x, r#"    <text name="rtbot_hash_words" data="{}"/>"#, hex.join(" "));
    let _ = writeln!(x, r#"    <numeric name="rtbot_ee_radius" data="{}"/>"#, f(EE_RADIUS_M));
    if let Some(s) = scenario {
        let h = &s.hardware;
        let _ = writeln!(x, r#"    <text name="rtbot_scenario" data="{}"/>"#, xml_escape(&s.name));
        let _ = writeln!(x, r#"    <numeric name="rtbot_rate_hz" data="{}"/>"#, f(s.rate_hz));
        let _ = writeln!(x, r#"    <numeric name="rtbot_substeps" data="{}"/>"#, h.substeps);
        let _ = writeln!(x, r#"    <numeric name="rtbot_watchdog_periods" data="{}"/>"#, h.watchdog_periods);
        let _ =
            writeln!(x, r#"    <numeric name="rtbot_torque_rate_limit" data="{}"/>"#, f(h.torque_rate_limit_nm_per_s));
        let _ = writeln!(x, r#"    <numeric name="rtbot_noise" data="{} {}"/>"#, f(h.noise_q_rad), f(h.noise_qd_rad_s));
        let _ =
            writeln!(x, r#"    <numeric name="rtbot_transport_delay_periods" data="{}"/>"#, h.transport_delay_periods);
        let _ = writeln!(x, r#"    <numeric name="rtbot_fifo_priority" data="{}"/>"#, h.fifo_priority);
        let lost = h.exit_after_controller_lost_s.unwrap_or(0.0);
        let _ = writeln!(x, r#"    <numeric name="rtbot_exit_after_controller_lost_s" data="{lost}"/>"#);
        let w = &s.wall;
        let _ = writeln!(
            x,
            r#"    <numeric name="rtbot_wall" data="{} {} {} {}"/>"#,
            u8::from(w.enabled),
            f(w.point_m.dot(-w.normal)),
            f(w.stiffness_n_per_m),
            f(w.damping_n_s_per_m)
        );
    }
    let _ = writeln!(x, "  </custom>");
}

/// `<default>` and the start of `<worldbody>`: light, base, the wall.
fn world_start<const N: usize>(x: &mut String, m: &Model<N>, scenario: Option<&Scenario>) {
    let _ = writeln!(x, "  <default>");
    let _ = writeln!(
        x,
        r#"    <joint type="hinge" axis="0 0 1" damping="0" armature="0" frictionloss="0" stiffness="0"/>"#
    );
    let _ = writeln!(x, r#"    <geom contype="0" conaffinity="0" condim="1" group="1" rgba="0.6 0.6 0.65 1"/>"#);
    let _ = writeln!(x, "  </default>");
    let _ = writeln!(x, "  <worldbody>");
    let _ = writeln!(x, r#"    <light pos="0 -4 4" dir="0 1 -1"/>"#);
    let base = m.joints[0].placement.pos;
    if base.length() > 1e-9 {
        let _ = writeln!(x, r#"    <geom name="base" type="cylinder" size="0.05" fromto="0 0 0 {}"/>"#, v3(base));
    }
    if let Some(s) = scenario
        && s.wall.enabled
    {
        let _ = writeln!(
            x,
            r#"    <geom name="wall" type="plane" size="1.5 1.5 0.02" pos="{}" zaxis="{}" contype="1" conaffinity="1" condim="1" group="0" solref="{} {}" solimp="{} {} {}" rgba="0.8 0.8 0.9 0.5"/>"#,
            v3(plane_centre(&s.wall, s.start_point)),
            direction(s.wall.normal),
            f(WALL_SOLREF.0),
            f(WALL_SOLREF.1),
            f(WALL_SOLIMP[0]),
            f(WALL_SOLIMP[1]),
            f(WALL_SOLIMP[2])
        );
    }
}

/// One nested `<body>` per joint, with its joint, inertia, tube and (last) the tip.
fn bodies_section<const N: usize>(x: &mut String, m: &Model<N>) {
    for i in 0..N {
        let j = &m.joints[i];
        let l = &m.links[i];
        let ind = "  ".repeat(i + 2);
        let _ = writeln!(x, r#"{ind}<body name="link{}" {}>"#, i + 1, frame_attrs(&j.placement));
        let range = if j.limit.lower_rad.is_finite() && j.limit.upper_rad.is_finite() {
            format!(r#" range="{} {}""#, f(j.limit.lower_rad), f(j.limit.upper_rad))
        } else {
            String::new()
        };
        // Along (slide) or about (hinge, the default) the joint frame's z axis.
        let kind = match j.kind {
            robot::JointKind::Revolute => "",
            robot::JointKind::Prismatic => r#" type="slide""#,
        };
        let _ = writeln!(x, r#"{ind}  <joint name="{}"{kind}{range}/>"#, xml_escape(&j.name));
        let _ = writeln!(
            x,
            r#"{ind}  <inertial pos="{}" mass="{}" fullinertia="{}"/>"#,
            v3(l.com_m),
            f(l.mass_kg),
            fullinertia(&l.inertia_kg_m2)
        );
        let seg = if i + 1 < N { m.joints[i + 1].placement.pos } else { m.tool.pos };
        if seg.length() > 1e-9 {
            let _ = writeln!(
                x,
                r#"{ind}  <geom name="tube{}" type="cylinder" size="0.045" fromto="0 0 0 {}"/>"#,
                i + 1,
                v3(seg)
            );
        }
        if i + 1 == N {
            let _ = writeln!(x, r#"{ind}  <site name="ee" {} size="0.02"/>"#, frame_attrs(&m.tool));
            let _ = writeln!(
                x,
                r#"{ind}  <geom name="ee" type="sphere" size="{}" pos="{}" contype="1" conaffinity="1" condim="1" group="0" rgba="0.9 0.3 0.2 1"/>"#,
                f(EE_RADIUS_M),
                v3(m.tool.pos)
            );
        }
    }
    for i in (0..N).rev() {
        let _ = writeln!(x, "{}</body>", "  ".repeat(i + 2));
    }
}

/// The end of `<worldbody>`, one motor per joint, and the start keyframe.
fn actuators_and_keyframe<const N: usize>(x: &mut String, m: &Model<N>, q0: Option<&robot::JVec<N>>) {
    let _ = writeln!(x, "  </worldbody>");
    let _ = writeln!(x, "  <actuator>");
    for j in &m.joints {
        let e = j.limit.effort_nm;
        let range = if e.is_finite() { format!(r#" ctrlrange="{} {}""#, f(-e), f(e)) } else { String::new() };
        let _ = writeln!(x, r#"    <motor name="{0}" joint="{0}" gear="1"{range}/>"#, xml_escape(&j.name));
    }
    let _ = writeln!(x, "  </actuator>");
    if let Some(q0) = q0 {
        let qs: Vec<String> = q0.iter().map(|v| f(*v)).collect();
        let _ = writeln!(x, "  <keyframe>");
        let _ = writeln!(x, r#"    <key name="start" qpos="{}"/>"#, qs.join(" "));
        let _ = writeln!(x, "  </keyframe>");
    }
}
