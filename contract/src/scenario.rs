//! Scenario files (`config/scenarios/*.toml`): the task, the robot it runs on, and
//! the settings of each process. Every process reads the same file; errors name the
//! file, the line and the field.

use glam::{DMat3, DVec3};
use robot::path::{Move, Path as TipPath, Repeat};
use robot::spec::{RobotSpec, SpecError};
use robot::trajectory::{Line, Profile, Trajectory};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// A scenario that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// A file could not be read.
    #[error("{path}: cannot read: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        error: std::io::Error,
    },
    /// A file is malformed or inconsistent.
    #[error(transparent)]
    Invalid(#[from] SpecError),
}

/// How the controller turns references into commands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControlMode {
    /// PD on the measured state computed by the controller, `tau_ff + tau_fb` applied.
    Torque,
    /// Gains sent along; the hardware evaluates the PD at its own rate.
    Impedance,
}

/// Controller settings.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerSettings {
    /// Torque or impedance commands.
    pub mode: ControlMode,
    /// CLIK error gain (1/s).
    pub clik_gain_per_s: f64,
    /// Joint stiffness (N m/rad).
    pub kp: Vec<f64>,
    /// Joint damping (N m s/rad).
    pub kd: Vec<f64>,
    /// Spin before each release (us); 0 sleeps only.
    pub spin_us: u64,
    /// Deadline after the release, in periods.
    pub deadline_periods: f64,
    /// A state older than this many periods counts as lost hardware.
    pub state_timeout_periods: u64,
    /// Speed of the move to the trajectory's start after (re)attaching (m/s).
    pub approach_speed_m_s: f64,
    /// Force loop gain: the reference moves along the wrench direction by this much per
    /// newton of force error per second (m/(N s)); 0 disables it.
    pub force_gain_m_per_n_s: f64,
    /// Resume the hardware after a safe stop without an operator request.
    pub auto_resume: bool,
    /// SCHED_FIFO priority.
    pub fifo_priority: i32,
    /// The control law's name (`law`; `clik_rnea_pd` by default). The controller's
    /// registry (`controller::law::LAWS`) says which names exist and refuses others,
    /// naming `law_at`.
    pub law: String,
    /// Where `law` is written (`file:line:column`; the `[controller]` table when it is
    /// not).
    pub law_at: String,
    /// `[controller.computed_torque]`.
    pub computed_torque: ComputedTorqueSettings,
    /// `[controller.cartesian_impedance]`.
    pub cartesian_impedance: ImpedanceSettings,
    /// `[controller.posture]`.
    pub posture: PostureSettings,
}

/// The law of a scenario without `[controller] law`.
pub const DEFAULT_LAW: &str = "clik_rnea_pd";

/// Gains of the `computed_torque` law (the same for every joint).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ComputedTorqueSettings {
    /// Acceleration per position error (1/s^2); 400 by default.
    pub kp_per_s2: f64,
    /// Acceleration per velocity error (1/s); 40 by default.
    pub kd_per_s: f64,
}

/// Gains of the `cartesian_impedance` law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImpedanceSettings {
    /// Translational stiffness (N/m); 2000 by default.
    pub stiffness_n_per_m: f64,
    /// Rotational stiffness (N m/rad); 100 by default.
    pub stiffness_nm_per_rad: f64,
    /// Translational damping (N s/m); 200 by default.
    pub damping_n_s_per_m: f64,
    /// Rotational damping (N m s/rad); 10 by default.
    pub damping_nm_s_per_rad: f64,
}

/// The rest posture of a redundant arm, held in the null space of the tip's task.
#[derive(Clone, Debug, PartialEq)]
pub struct PostureSettings {
    /// The rest posture (rad); `None`: the start configuration.
    pub rest_rad: Option<Vec<f64>>,
    /// Null-space gain of the IK reference (1/s); 2 by default.
    pub clik_gain_per_s: f64,
    /// Null-space stiffness of `cartesian_impedance` (N m/rad); 20 by default.
    pub kp_nm_per_rad: f64,
    /// Null-space damping of `cartesian_impedance` (N m s/rad); 5 by default.
    pub kd_nm_s_per_rad: f64,
}

/// Hardware-side settings (used by the simulator and by drivers).
#[derive(Clone, Debug, PartialEq)]
pub struct HardwareSettings {
    /// Integration substeps per period.
    pub substeps: u32,
    /// Periods without a fresh command before the safe stop.
    pub watchdog_periods: u64,
    /// Largest torque change (N m/s).
    pub torque_rate_limit_nm_per_s: f64,
    /// Standard deviation of position noise (rad).
    pub noise_q_rad: f64,
    /// Standard deviation of velocity noise (rad/s).
    pub noise_qd_rad_s: f64,
    /// Delay of the measured q and qd, in periods (0 to 100).
    pub transport_delay_periods: u32,
    /// SCHED_FIFO priority.
    pub fifo_priority: i32,
    /// After a safe stop with no controller back for this long, the hardware side ends
    /// (s); `None` (`0` in the file): it serves controllers that come and go, as a real
    /// driver does.
    pub exit_after_controller_lost_s: Option<f64>,
}

/// What a run must achieve to pass (`[verdict]`); every key is optional.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VerdictSettings {
    /// Largest tip position error while running (m); default 1 mm.
    pub max_tip_error_m: f64,
    /// Largest tip orientation error while running (rad), for tasks that track
    /// orientation; `None` (default) for position-only tasks.
    pub max_orientation_error_rad: Option<f64>,
    /// Largest difference of the mean contact force from the commanded one (N); 0.5 N.
    pub max_force_error_n: f64,
    /// Largest fraction of ticks that may miss their deadline; `None`: the monitor's
    /// `--max-miss-fraction` (0.005 by default).
    pub max_miss_fraction: Option<f64>,
    /// Largest fraction of ticks without a fresh state (or with an unknown tracking
    /// error while running); 0.005.
    pub max_stale_fraction: f64,
    /// Largest fraction of commands the hardware may reject; 0.001.
    pub max_rejected_fraction: f64,
    /// Safe stops allowed; 0.
    pub max_safe_stops: u64,
    /// Smallest fraction of the planned ticks the run must cover; 0.99.
    pub min_coverage: f64,
}

impl Default for VerdictSettings {
    fn default() -> Self {
        VerdictSettings {
            max_tip_error_m: 1e-3,
            max_orientation_error_rad: None,
            max_force_error_n: 0.5,
            max_miss_fraction: None,
            max_stale_fraction: 0.005,
            max_rejected_fraction: 0.001,
            max_safe_stops: 0,
            min_coverage: 0.99,
        }
    }
}

/// A contact plane (`[contact]`, or today's `[wall]` at `x = x_m` facing -x): a point
/// and the unit normal pointing out of the surface, to the robot's side. The tip is in
/// contact when it is behind the plane; the plane then pushes it back along the normal
/// with `max(0, k d - c v.n)` (frictionless), `d` the depth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wall {
    /// Whether the plane exists.
    pub enabled: bool,
    /// A point of the plane (m).
    pub point_m: DVec3,
    /// Unit normal toward the robot's side.
    pub normal: DVec3,
    /// Contact stiffness (N/m).
    pub stiffness_n_per_m: f64,
    /// Contact damping (N s/m).
    pub damping_n_s_per_m: f64,
}

impl Wall {
    /// A vertical wall at `x = x_m` facing -x (the robot on the `x < x_m` side).
    pub fn at_x(enabled: bool, x_m: f64, stiffness_n_per_m: f64, damping_n_s_per_m: f64) -> Wall {
        Wall { enabled, point_m: DVec3::new(x_m, 0.0, 0.0), normal: -DVec3::X, stiffness_n_per_m, damping_n_s_per_m }
    }

    /// How deep `p` is behind the plane (m; negative in front of it).
    #[inline]
    pub fn depth_m(&self, p: DVec3) -> f64 {
        (self.point_m - p).dot(self.normal)
    }

    /// The force magnitude (N) of the plane on a tip at `p` moving at `v` (m/s), 0 when
    /// it is disabled or not touched. The tip exerts it along `-normal`.
    #[inline]
    pub fn force_n(&self, p: DVec3, v: DVec3) -> f64 {
        let d = self.depth_m(p);
        if !self.enabled || d <= 0.0 {
            return 0.0;
        }
        (self.stiffness_n_per_m * d - self.damping_n_s_per_m * v.dot(self.normal)).max(0.0)
    }

    /// The plane as one line: `x = 1.70711 m` for a wall facing -x, else its point and normal.
    pub fn describe(&self) -> String {
        if !self.enabled {
            return "off".into();
        }
        if self.normal == -DVec3::X {
            return format!("at x = {} m", self.point_m.x);
        }
        let (p, n) = (self.point_m, self.normal);
        format!("plane through ({}, {}, {}) m, normal ({:.4}, {:.4}, {:.4})", p.x, p.y, p.z, n.x, n.y, n.z)
    }
}

/// A parsed, validated scenario.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Scenario name.
    pub name: String,
    /// The scenario file.
    pub path: PathBuf,
    /// The robot file (resolved).
    pub robot_path: PathBuf,
    /// The robot.
    pub robot: RobotSpec,
    /// Default tick rate (Hz).
    pub rate_hz: f64,
    /// Default run length (s).
    pub duration_s: f64,
    /// Start point of the end effector (m).
    pub start_point: DVec3,
    /// The start configuration when the scenario gives it as joint angles (rad).
    pub start_q: Option<Vec<f64>>,
    /// Configuration hint that picks the IK branch at the start (rad).
    pub q_hint: Vec<f64>,
    /// The tip orientation at the start (`[start] rpy_deg`), solved for with the
    /// position; `None`: the start point is solved for position only.
    pub start_rot: Option<DMat3>,
    /// The end-effector trajectory.
    pub trajectory: Trajectory,
    /// Wrench the end effector exerts on the environment `[f; m]` (N, N m).
    pub wrench: [f64; 6],
    /// Time over which the wrench ramps in when the task starts (`[wrench] ramp_s`,
    /// 0.1 s by default; s).
    pub wrench_ramp_s: f64,
    /// Controller settings.
    pub controller: ControllerSettings,
    /// Hardware settings.
    pub hardware: HardwareSettings,
    /// The wall.
    pub wall: Wall,
    /// What the run must achieve to pass.
    pub verdict: VerdictSettings,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileSpec {
    name: String,
    /// The robot file (read by `peek_robot` before the robot is parsed).
    #[serde(rename = "robot")]
    _robot: String,
    /// URDF robots: the link that ends the chain (read by `peek_robot`).
    #[serde(default, rename = "tip")]
    _tip: Option<String>,
    /// Free text for the reader; checked to be a string, not used.
    #[serde(default, rename = "description")]
    _description: Option<String>,
    rate_hz: Spanned<f64>,
    duration_s: Spanned<f64>,
    start: StartSpec,
    #[serde(default)]
    trajectory: Option<TrajSpec>,
    #[serde(default)]
    task: Option<TaskSpec>,
    #[serde(default)]
    wrench: Option<WrenchSpec>,
    #[serde(default)]
    controller: Option<Spanned<CtrlSpec>>,
    #[serde(default)]
    hardware: Option<HwSpec>,
    #[serde(default)]
    wall: Option<WallSpec>,
    #[serde(default)]
    contact: Option<Spanned<ContactSpec>>,
    #[serde(default)]
    verdict: Option<VerdictSpec>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct VerdictSpec {
    #[serde(default)]
    max_tip_error_m: Option<Spanned<f64>>,
    #[serde(default)]
    max_orientation_error_deg: Option<Spanned<f64>>,
    #[serde(default)]
    max_force_error_n: Option<Spanned<f64>>,
    #[serde(default)]
    max_miss_fraction: Option<Spanned<f64>>,
    #[serde(default)]
    max_stale_fraction: Option<Spanned<f64>>,
    #[serde(default)]
    max_rejected_fraction: Option<Spanned<f64>>,
    #[serde(default)]
    max_safe_stops: Option<u64>,
    #[serde(default)]
    min_coverage: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StartSpec {
    #[serde(default)]
    point_m: Option<Spanned<[f64; 3]>>,
    #[serde(default)]
    q_deg: Option<Spanned<Vec<f64>>>,
    #[serde(default)]
    q: Option<Spanned<Vec<f64>>>,
    #[serde(default)]
    q_hint_deg: Option<Spanned<Vec<f64>>>,
    #[serde(default)]
    q_hint: Option<Spanned<Vec<f64>>>,
    #[serde(default)]
    rpy_deg: Option<Spanned<[f64; 3]>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TaskSpec {
    #[serde(default)]
    repeat: Option<Spanned<toml::Value>>,
    segments: Vec<Spanned<SegSpec>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SegSpec {
    #[serde(default)]
    by_m: Option<Spanned<[f64; 3]>>,
    #[serde(default)]
    to_m: Option<Spanned<[f64; 3]>>,
    #[serde(default)]
    turn_deg: Option<Spanned<[f64; 3]>>,
    #[serde(default)]
    q_deg: Option<Spanned<Vec<f64>>>,
    #[serde(default)]
    q: Option<Spanned<Vec<f64>>>,
    #[serde(default)]
    duration_s: Option<Spanned<f64>>,
    #[serde(default)]
    hold_s: Option<Spanned<f64>>,
    #[serde(default)]
    profile: Option<Spanned<String>>,
    #[serde(default)]
    blend_fraction: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TrajSpec {
    kind: Spanned<String>,
    direction: Spanned<[f64; 3]>,
    length_m: Spanned<f64>,
    leg_duration_s: Spanned<f64>,
    profile: Spanned<String>,
    #[serde(default)]
    blend_fraction: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WrenchSpec {
    force_n: Spanned<[f64; 3]>,
    #[serde(default)]
    moment_nm: Option<Spanned<[f64; 3]>>,
    #[serde(default)]
    ramp_s: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CtrlSpec {
    #[serde(default)]
    mode: Option<Spanned<String>>,
    #[serde(default)]
    clik_gain_per_s: Option<Spanned<f64>>,
    kp_nm_per_rad: Spanned<Vec<f64>>,
    kd_nm_s_per_rad: Spanned<Vec<f64>>,
    #[serde(default)]
    spin_us: Option<u64>,
    #[serde(default)]
    deadline_periods: Option<Spanned<f64>>,
    #[serde(default)]
    state_timeout_periods: Option<u64>,
    #[serde(default)]
    approach_speed_m_s: Option<Spanned<f64>>,
    #[serde(default)]
    force_gain_m_per_n_s: Option<Spanned<f64>>,
    #[serde(default)]
    auto_resume: Option<bool>,
    #[serde(default)]
    fifo_priority: Option<Spanned<i32>>,
    #[serde(default)]
    law: Option<Spanned<String>>,
    #[serde(default)]
    computed_torque: Option<CtSpec>,
    #[serde(default)]
    cartesian_impedance: Option<ImpSpec>,
    #[serde(default)]
    posture: Option<PostureSpec>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CtSpec {
    #[serde(default)]
    kp_per_s2: Option<Spanned<f64>>,
    #[serde(default)]
    kd_per_s: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ImpSpec {
    #[serde(default)]
    stiffness_n_per_m: Option<Spanned<f64>>,
    #[serde(default)]
    stiffness_nm_per_rad: Option<Spanned<f64>>,
    #[serde(default)]
    damping_n_s_per_m: Option<Spanned<f64>>,
    #[serde(default)]
    damping_nm_s_per_rad: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PostureSpec {
    #[serde(default)]
    rest_deg: Option<Spanned<Vec<f64>>>,
    #[serde(default)]
    clik_gain_per_s: Option<Spanned<f64>>,
    #[serde(default)]
    kp_nm_per_rad: Option<Spanned<f64>>,
    #[serde(default)]
    kd_nm_s_per_rad: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct HwSpec {
    #[serde(default)]
    substeps: Option<Spanned<u32>>,
    #[serde(default)]
    watchdog_periods: Option<Spanned<u64>>,
    #[serde(default)]
    torque_rate_limit_nm_per_s: Option<Spanned<f64>>,
    #[serde(default)]
    noise_q_rad: Option<Spanned<f64>>,
    #[serde(default)]
    noise_qd_rad_s: Option<Spanned<f64>>,
    #[serde(default)]
    transport_delay_periods: Option<Spanned<u32>>,
    #[serde(default)]
    fifo_priority: Option<Spanned<i32>>,
    #[serde(default)]
    exit_after_controller_lost_s: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ContactSpec {
    #[serde(default)]
    enabled: Option<bool>,
    point_m: Spanned<[f64; 3]>,
    normal: Spanned<[f64; 3]>,
    stiffness_n_per_m: Spanned<f64>,
    damping_n_s_per_m: Spanned<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WallSpec {
    enabled: bool,
    x_m: Spanned<f64>,
    stiffness_n_per_m: Spanned<f64>,
    damping_n_s_per_m: Spanned<f64>,
}

struct Cx<'a> {
    src: &'a str,
    file: &'a str,
}

impl Cx<'_> {
    fn err(&self, offset: usize, field: &str, message: impl Into<String>) -> SpecError {
        SpecError::at(self.src, self.file, offset, field, message)
    }
    fn num(&self, v: &Spanned<f64>, field: &str, lo: f64, hi: f64) -> Result<f64, SpecError> {
        let x = *v.get_ref();
        if x.is_finite() && x >= lo && x <= hi {
            Ok(x)
        } else {
            Err(self.err(v.span().start, field, format!("must be a number in [{lo}, {hi}], got {x}")))
        }
    }
    fn opt(&self, v: &Option<Spanned<f64>>, field: &str, lo: f64, hi: f64, default: f64) -> Result<f64, SpecError> {
        v.as_ref().map_or(Ok(default), |v| self.num(v, field, lo, hi))
    }
    fn vec3(&self, v: &Spanned<[f64; 3]>, field: &str) -> Result<DVec3, SpecError> {
        let a = *v.get_ref();
        if a.iter().all(|x| x.is_finite()) {
            Ok(DVec3::from_array(a))
        } else {
            Err(self.err(v.span().start, field, "must be three finite numbers"))
        }
    }
}

/// Who owns the clock of a run (the same choice for every process of it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClockMode {
    /// The controller releases ticks on its own schedule; the hardware steps when a
    /// command arrives.
    Controller,
    /// The hardware runs its own period; the controller answers each state.
    Hardware,
}

impl ClockMode {
    /// Every mode, in the order command lines list them.
    pub const ALL: [ClockMode; 2] = [ClockMode::Controller, ClockMode::Hardware];

    /// The name used on command lines and in reports.
    pub fn name(self) -> &'static str {
        match self {
            ClockMode::Controller => "controller",
            ClockMode::Hardware => "hardware",
        }
    }
}

/// A clock mode name that is neither `controller` nor `hardware`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown clock mode `{0}`; use controller or hardware")]
pub struct UnknownClockMode(pub String);

impl std::str::FromStr for ClockMode {
    type Err = UnknownClockMode;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        ClockMode::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| UnknownClockMode(s.to_string()))
    }
}

impl std::fmt::Display for ClockMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A tick rate outside [`MIN_RATE_HZ`]..=[`MAX_RATE_HZ`].
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("--rate {0} Hz is outside 100..=10000 Hz")]
pub struct RateOutOfRange(pub f64);

/// Check a tick rate (Hz) given on a command line.
pub fn check_rate(rate_hz: f64) -> Result<f64, RateOutOfRange> {
    if (MIN_RATE_HZ..=MAX_RATE_HZ).contains(&rate_hz) { Ok(rate_hz) } else { Err(RateOutOfRange(rate_hz)) }
}

/// A run length that is not a positive number of seconds.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("--duration {0} s is not a positive number of seconds (at most 1e6)")]
pub struct BadDuration(pub f64);

/// Check a run length (s) given on a command line.
pub fn check_duration(duration_s: f64) -> Result<f64, BadDuration> {
    if duration_s.is_finite() && duration_s > 0.0 && duration_s <= 1e6 {
        Ok(duration_s)
    } else {
        Err(BadDuration(duration_s))
    }
}

/// The highest tick rate the stack accepts (Hz).
pub const MAX_RATE_HZ: f64 = 10_000.0;
/// The lowest tick rate the stack accepts (Hz).
pub const MIN_RATE_HZ: f64 = 100.0;

/// Where a scenario or robot file named on a command line is: the path itself when it
/// exists or is absolute, else the same relative path in the source tree this binary
/// was built from (so the defaults work from any folder).
pub fn locate(path: &Path) -> PathBuf {
    if path.exists() || path.is_absolute() {
        return path.to_path_buf();
    }
    let in_tree = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path);
    if in_tree.exists() { in_tree } else { path.to_path_buf() }
}

impl Scenario {
    /// Read and validate a scenario and the robot file it names (relative to the
    /// scenario's folder).
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let located = locate(path);
        let path = located.as_path();
        let text =
            std::fs::read_to_string(path).map_err(|e| ScenarioError::Io { path: path.to_path_buf(), error: e })?;
        let label = path.display().to_string();
        let (robot_rel, robot_at, tip) = peek_robot(&text, &label)?;
        let robot_path = path.parent().unwrap_or(Path::new(".")).join(&robot_rel);
        let robot_text = std::fs::read_to_string(&robot_path).map_err(|e| {
            let cx = Cx { src: &text, file: &label };
            ScenarioError::Invalid(cx.err(
                robot_at,
                "robot",
                format!("cannot read robot file {}: {e}", robot_path.display()),
            ))
        })?;
        let robot = RobotSpec::parse_with_tip(&robot_text, &robot_path.display().to_string(), tip.as_deref())?;
        Ok(Scenario::parse(&text, &label, path, robot_path, robot)?)
    }

    /// Validate the scenario text against an already parsed robot.
    pub fn parse(
        text: &str,
        label: &str,
        path: &Path,
        robot_path: PathBuf,
        robot: RobotSpec,
    ) -> Result<Scenario, SpecError> {
        let cx = Cx { src: text, file: label };
        let f: FileSpec = toml::from_str(text).map_err(|e| SpecError::from_toml(text, label, &e))?;
        let dof = robot.chain.dof();
        let rate_hz = cx.num(&f.rate_hz, "rate_hz", MIN_RATE_HZ, MAX_RATE_HZ)?;
        let duration_s = cx.num(&f.duration_s, "duration_s", 1e-3, 1e6)?;
        let joints = joint_info(&robot);
        let start_q = joint_values(&cx, (f.start.q_deg.as_ref(), f.start.q.as_ref()), "start.q", &joints)?;
        let start_point = match (&f.start.point_m, &start_q) {
            (Some(p), None) => cx.vec3(p, "start.point_m")?,
            (None, Some(q)) => tip_at(&robot, q),
            _ => {
                return Err(cx.err(
                    0,
                    "start",
                    "give exactly one of point_m (solved by IK from q_hint_deg) and q_deg (or q)",
                ));
            }
        };
        let hint = joint_values(&cx, (f.start.q_hint_deg.as_ref(), f.start.q_hint.as_ref()), "start.q_hint", &joints)?;
        let q_hint = hint.or_else(|| start_q.clone()).unwrap_or_else(|| vec![0.0; dof]);
        let trajectory = match (&f.trajectory, &f.task) {
            (Some(t), None) => line_trajectory(&cx, t, start_point)?,
            (None, Some(t)) => {
                let start = TaskStart { robot: &robot, point: start_point, q: start_q.as_deref() };
                task_path(&cx, t, &start, start_orientation(&cx, &f.start)?)?
            }
            _ => return Err(cx.err(0, "task", "give exactly one of [trajectory] (a line) and [task] (segments)")),
        };
        let wrench = match &f.wrench {
            Some(w) => {
                let fv = cx.vec3(&w.force_n, "wrench.force_n")?;
                let mv = match &w.moment_nm {
                    Some(m) => cx.vec3(m, "wrench.moment_nm")?,
                    None => DVec3::ZERO,
                };
                [fv.x, fv.y, fv.z, mv.x, mv.y, mv.z]
            }
            None => [0.0; 6],
        };
        let controller = controller_settings(&cx, f.controller.as_ref(), dof)?;
        let hardware = hardware_settings(&cx, f.hardware.as_ref())?;
        let wall = contact_plane(&cx, f.wall.as_ref(), f.contact.as_ref())?;
        Ok(Scenario {
            name: f.name,
            path: path.to_path_buf(),
            robot_path,
            robot,
            rate_hz,
            duration_s,
            start_point,
            start_q,
            q_hint,
            start_rot: start_orientation(&cx, &f.start)?,
            trajectory,
            wrench,
            wrench_ramp_s: match &f.wrench {
                Some(w) => cx.opt(&w.ramp_s, "wrench.ramp_s", 0.0, 10.0, DEFAULT_WRENCH_RAMP_S)?,
                None => DEFAULT_WRENCH_RAMP_S,
            },
            controller,
            hardware,
            wall,
            verdict: verdict_settings(&cx, f.verdict.as_ref())?,
        })
    }
}

/// `[controller]` (required: gains are robot-specific) for a robot of `dof` joints.
fn controller_settings(cx: &Cx, c: Option<&Spanned<CtrlSpec>>, dof: usize) -> Result<ControllerSettings, SpecError> {
    let Some(c) = c else {
        return Err(cx.err(0, "controller", "missing table [controller] (gains are robot-specific)"));
    };
    let c_at = c.span().start;
    let c = c.get_ref();
    let gains = |v: &Spanned<Vec<f64>>, name: &str| -> Result<Vec<f64>, SpecError> {
        let g = v.get_ref();
        if g.len() != dof {
            return Err(cx.err(
                v.span().start,
                name,
                format!("needs {dof} gains (the robot has {dof} joints), got {}", g.len()),
            ));
        }
        if g.iter().any(|x| !x.is_finite() || *x < 0.0) {
            return Err(cx.err(v.span().start, name, "gains must be finite and not negative"));
        }
        Ok(g.clone())
    };
    let mode = match c.mode.as_ref().map(|m| m.get_ref().as_str()) {
        None | Some("torque") => ControlMode::Torque,
        Some("impedance") => ControlMode::Impedance,
        Some(other) => {
            let at = c.mode.as_ref().map_or(c_at, |m| m.span().start);
            return Err(cx.err(at, "controller.mode", format!("unknown mode `{other}`; use torque or impedance")));
        }
    };
    let (law, law_at) = law_name(cx, c.law.as_ref(), c_at)?;
    Ok(ControllerSettings {
        mode,
        clik_gain_per_s: cx.opt(&c.clik_gain_per_s, "controller.clik_gain_per_s", 0.0, 1e4, 50.0)?,
        kp: gains(&c.kp_nm_per_rad, "controller.kp_nm_per_rad")?,
        kd: gains(&c.kd_nm_s_per_rad, "controller.kd_nm_s_per_rad")?,
        spin_us: c.spin_us.unwrap_or(100),
        deadline_periods: cx.opt(&c.deadline_periods, "controller.deadline_periods", 0.05, 100.0, 1.0)?,
        state_timeout_periods: c.state_timeout_periods.unwrap_or(20).max(1),
        approach_speed_m_s: cx.opt(&c.approach_speed_m_s, "controller.approach_speed_m_s", 1e-3, 10.0, 0.05)?,
        force_gain_m_per_n_s: cx.opt(&c.force_gain_m_per_n_s, "controller.force_gain_m_per_n_s", 0.0, 1.0, 0.0)?,
        auto_resume: c.auto_resume.unwrap_or(true),
        fifo_priority: priority(cx, &c.fifo_priority, "controller.fifo_priority", 80)?,
        law,
        law_at,
        computed_torque: computed_torque(cx, c.computed_torque.as_ref())?,
        cartesian_impedance: impedance(cx, c.cartesian_impedance.as_ref())?,
        posture: posture(cx, c.posture.as_ref(), dof)?,
    })
}

/// `[hardware]`, every entry optional.
fn hardware_settings(cx: &Cx, h: Option<&HwSpec>) -> Result<HardwareSettings, SpecError> {
    Ok(HardwareSettings {
        substeps: match h.and_then(|h| h.substeps.as_ref()) {
            Some(s) if !(1..=1000).contains(s.get_ref()) => {
                return Err(cx.err(s.span().start, "hardware.substeps", "must be in 1..=1000"));
            }
            Some(s) => *s.get_ref(),
            None => 10,
        },
        watchdog_periods: match h.and_then(|h| h.watchdog_periods.as_ref()) {
            Some(s) if *s.get_ref() == 0 => {
                return Err(cx.err(s.span().start, "hardware.watchdog_periods", "must be at least 1"));
            }
            Some(s) => *s.get_ref(),
            None => 20,
        },
        torque_rate_limit_nm_per_s: cx.opt(
            &h.and_then(|h| h.torque_rate_limit_nm_per_s.clone()),
            "hardware.torque_rate_limit_nm_per_s",
            1.0,
            1e9,
            100_000.0,
        )?,
        noise_q_rad: cx.opt(&h.and_then(|h| h.noise_q_rad.clone()), "hardware.noise_q_rad", 0.0, 0.1, 0.0)?,
        noise_qd_rad_s: cx.opt(&h.and_then(|h| h.noise_qd_rad_s.clone()), "hardware.noise_qd_rad_s", 0.0, 1.0, 0.0)?,
        transport_delay_periods: match h.and_then(|h| h.transport_delay_periods.as_ref()) {
            Some(d) if *d.get_ref() > 100 => {
                return Err(cx.err(d.span().start, "hardware.transport_delay_periods", "must be in 0..=100"));
            }
            Some(d) => *d.get_ref(),
            None => 0,
        },
        fifo_priority: priority(cx, &h.and_then(|h| h.fifo_priority.clone()), "hardware.fifo_priority", 70)?,
        exit_after_controller_lost_s: match cx.opt(
            &h.and_then(|h| h.exit_after_controller_lost_s.clone()),
            "hardware.exit_after_controller_lost_s",
            0.0,
            1e6,
            60.0,
        )? {
            0.0 => None,
            s => Some(s),
        },
    })
}

/// A real-time priority in 1..=99, or `default`.
fn priority(cx: &Cx, p: &Option<Spanned<i32>>, field: &str, default: i32) -> Result<i32, SpecError> {
    match p {
        Some(v) if !(1..=99).contains(v.get_ref()) => Err(cx.err(v.span().start, field, "must be in 1..=99")),
        Some(v) => Ok(*v.get_ref()),
        None => Ok(default),
    }
}

/// `[wall]` (a plane at `x = x_m` facing -x) or `[contact]` (a point and a normal); not both.
fn contact_plane(cx: &Cx, wall: Option<&WallSpec>, contact: Option<&Spanned<ContactSpec>>) -> Result<Wall, SpecError> {
    match (wall, contact) {
        (Some(_), Some(c)) => Err(cx.err(c.span().start, "contact", "give [wall] or [contact], not both")),
        (Some(w), None) => Ok(Wall::at_x(
            w.enabled,
            cx.num(&w.x_m, "wall.x_m", -100.0, 100.0)?,
            cx.num(&w.stiffness_n_per_m, "wall.stiffness_n_per_m", 1.0, 1e8)?,
            cx.num(&w.damping_n_s_per_m, "wall.damping_n_s_per_m", 0.0, 1e6)?,
        )),
        (None, Some(c)) => {
            let c = c.get_ref();
            let n = cx.vec3(&c.normal, "contact.normal")?;
            if n.length() < 1e-9 {
                return Err(cx.err(c.normal.span().start, "contact.normal", "must not be zero"));
            }
            Ok(Wall {
                enabled: c.enabled.unwrap_or(true),
                point_m: cx.vec3(&c.point_m, "contact.point_m")?,
                normal: n.normalize(),
                stiffness_n_per_m: cx.num(&c.stiffness_n_per_m, "contact.stiffness_n_per_m", 1.0, 1e8)?,
                damping_n_s_per_m: cx.num(&c.damping_n_s_per_m, "contact.damping_n_s_per_m", 0.0, 1e6)?,
            })
        }
        (None, None) => Ok(Wall::at_x(false, 0.0, 1e5, 0.0)),
    }
}

/// A list of joint values in the file, with its place.
type Values<'a> = Option<&'a Spanned<Vec<f64>>>;

/// Joint values given as `<stem>_deg` (degrees, revolute joints only) or `<stem>` (rad
/// or m), at most one of them: one finite value per joint of `joints`, in rad or m.
fn joint_values(
    cx: &Cx,
    (deg, si): (Values, Values),
    stem: &str,
    joints: &[(String, robot::JointKind, robot::model::JointLimit)],
) -> Result<Option<Vec<f64>>, SpecError> {
    let (v, is_deg, field) = match (deg, si) {
        (None, None) => return Ok(None),
        (Some(v), None) => (v, true, format!("{stem}_deg")),
        (None, Some(v)) => (v, false, stem.to_string()),
        (Some(v), Some(_)) => {
            return Err(cx.err(v.span().start, stem, format!("give one of {stem}_deg (deg) and {stem} (rad or m)")));
        }
    };
    let dof = joints.len();
    if v.get_ref().len() != dof || v.get_ref().iter().any(|x| !x.is_finite()) {
        let unit = if is_deg { "angles (deg)" } else { "values (rad or m)" };
        return Err(cx.err(v.span().start, &field, format!("needs {dof} finite {unit}, one per joint")));
    }
    if is_deg && let Some(i) = joints.iter().position(|j| j.1 == robot::JointKind::Prismatic) {
        let msg = format!("joint {} ({}) is prismatic: give the values as {stem} (rad or m)", i + 1, joints[i].0);
        return Err(cx.err(v.span().start, &field, msg));
    }
    Ok(Some(v.get_ref().iter().map(|x| if is_deg { x.to_radians() } else { *x }).collect()))
}

/// `[start] rpy_deg`: roll, pitch, yaw (deg) about the base's fixed x, y, z axes, as in
/// URDF (`R = Rz(yaw) Ry(pitch) Rx(roll)`); only with `point_m`.
fn start_orientation(cx: &Cx, s: &StartSpec) -> Result<Option<DMat3>, SpecError> {
    let Some(v) = &s.rpy_deg else { return Ok(None) };
    if s.point_m.is_none() {
        return Err(cx.err(v.span().start, "start.rpy_deg", "needs point_m (the tip pose to solve for)"));
    }
    let [r, p, y] = cx.vec3(v, "start.rpy_deg")?.to_array().map(f64::to_radians);
    Ok(Some(DMat3::from_rotation_z(y) * DMat3::from_rotation_y(p) * DMat3::from_rotation_x(r)))
}

/// The tip position (m) of `robot` at `q` (rad).
fn tip_at(robot: &RobotSpec, q: &[f64]) -> DVec3 {
    tip_pose_at(robot, q).0
}

/// The tip pose of `robot` at `q` (rad or m per joint): position (m) and orientation.
fn tip_pose_at(robot: &RobotSpec, q: &[f64]) -> (DVec3, DMat3) {
    struct Fk<'a>(&'a [f64]);
    impl robot::DofVisitor for Fk<'_> {
        type Output = (DVec3, DMat3);
        fn visit<const N: usize>(self, model: robot::Model<N>) -> Self::Output {
            let mut d = robot::Data::new(&model);
            let q = robot::JVec::<N>::from_fn(|i, _| self.0[i]);
            let p = robot::kinematics::forward_kinematics(&model, &mut d, &q);
            (p.pos, p.rot)
        }
    }
    robot::dispatch(robot.chain.clone(), Fk(q)).unwrap_or((DVec3::NAN, DMat3::NAN))
}

/// A timing profile by name: `constant` (or `constant_velocity`), `quintic` (or
/// `min_jerk`), `trapezoid` (with `blend_fraction`, 0.2 by default).
fn profile(cx: &Cx, name: &Spanned<String>, field: &str, blend: &Option<Spanned<f64>>) -> Result<Profile, SpecError> {
    Ok(match name.get_ref().as_str() {
        "constant" | "constant_velocity" => Profile::Constant,
        "quintic" | "min_jerk" => Profile::Quintic,
        "trapezoid" => Profile::Trapezoid {
            blend_fraction: cx.opt(blend, &field.replace("profile", "blend_fraction"), 1e-3, 0.5, 0.2)?,
        },
        other => {
            let msg = format!("unknown profile `{other}`; use constant, quintic (min_jerk) or trapezoid");
            return Err(cx.err(name.span().start, field, msg));
        }
    })
}

/// `[trajectory]`: a line from the start, once or back and forth.
fn line_trajectory(cx: &Cx, t: &TrajSpec, start_point: DVec3) -> Result<Trajectory, SpecError> {
    let dir = cx.vec3(&t.direction, "trajectory.direction")?;
    if dir.length() < 1e-9 {
        return Err(cx.err(t.direction.span().start, "trajectory.direction", "must not be zero"));
    }
    let length_m = cx.num(&t.length_m, "trajectory.length_m", 0.0, 100.0)?;
    let leg = cx.num(&t.leg_duration_s, "trajectory.leg_duration_s", 1e-3, 1e6)?;
    let profile = profile(cx, &t.profile, "trajectory.profile", &t.blend_fraction)?;
    let line = Line { start: start_point, direction: dir.normalize(), length_m, duration_s: leg, profile };
    match t.kind.get_ref().as_str() {
        "once" => Ok(Trajectory::Once(line)),
        "back_and_forth" => Ok(Trajectory::BackAndForth(line)),
        other => Err(cx.err(
            t.kind.span().start,
            "trajectory.kind",
            format!("unknown kind `{other}`; use once or back_and_forth"),
        )),
    }
}

/// Where a task starts: what its joint-space moves need to place the tip at their
/// targets (the robot, and the start's orientation by FK of the start configuration).
struct TaskStart<'a> {
    robot: &'a RobotSpec,
    point: DVec3,
    q: Option<&'a [f64]>,
}

/// `[task]`: segments from the start (`[[task.segments]]`), repeated `repeat` times
/// (an integer, or `"forever"`; 1 by default). `start_rot` is `[start] rpy_deg`.
fn task_path(cx: &Cx, t: &TaskSpec, start: &TaskStart, start_rot: Option<DMat3>) -> Result<Trajectory, SpecError> {
    let start_point = start.point;
    let repeat = match t.repeat.as_ref() {
        None => Repeat::Times(1),
        Some(v) => match v.get_ref() {
            toml::Value::Integer(n) if (1..=1_000_000).contains(n) => Repeat::Times(*n as u32),
            toml::Value::String(s) if s == "forever" => Repeat::Forever,
            _ => return Err(cx.err(v.span().start, "task.repeat", "must be a count (1 or more) or \"forever\"")),
        },
    };
    let mut moves = Vec::with_capacity(t.segments.len());
    let mut p = start_point;
    // The start's orientation, solved only when a joint-space move needs it.
    let mut r_start: Option<DMat3> = None;
    for (k, seg) in t.segments.iter().enumerate() {
        let m = if seg.get_ref().q_deg.is_some() || seg.get_ref().q.is_some() {
            let r0 = match r_start {
                Some(r) => r,
                None => *r_start.insert(start_rotation(cx, seg.span().start, start, start_rot)?),
            };
            joint_segment(cx, seg, k, start.robot, &r0)?
        } else {
            segment(cx, seg, k, p)?
        };
        match m {
            Move::Pose { by_m, .. } => p += by_m,
            Move::Joint { tip_m, .. } => p = tip_m,
            Move::Hold { .. } => {}
        }
        moves.push(m);
    }
    let at = t.segments.first().map_or(0, |s| s.span().start);
    TipPath::new(start_point, &moves, repeat)
        .map(Trajectory::Path)
        .map_err(|e| cx.err(at, "task.segments", e.to_string()))
}

/// One `[[task.segments]]` entry (number `k`, 0-based) starting at `from` (m): a hold
/// (`hold_s`) or a move (`by_m` or `to_m`, optional `turn_deg`, `duration_s`, `profile`).
fn segment(cx: &Cx, seg: &Spanned<SegSpec>, k: usize, from: DVec3) -> Result<Move, SpecError> {
    let (at, s) = (seg.span().start, seg.get_ref());
    let field = |name: &str| format!("task.segments[{k}].{name}");
    if let Some(h) = &s.hold_s {
        if s.by_m.is_some() || s.to_m.is_some() || s.turn_deg.is_some() || s.duration_s.is_some() {
            return Err(cx.err(at, &field("hold_s"), "a hold has only hold_s"));
        }
        return Ok(Move::Hold { duration_s: cx.num(h, &field("hold_s"), 1e-3, 1e6)? });
    }
    let by_m = match (&s.by_m, &s.to_m) {
        (Some(b), None) => cx.vec3(b, &field("by_m"))?,
        (None, Some(t)) => cx.vec3(t, &field("to_m"))? - from,
        (None, None) if s.turn_deg.is_some() => DVec3::ZERO,
        _ => return Err(cx.err(at, &field("by_m"), "give one of by_m and to_m (or only turn_deg), or hold_s")),
    };
    let turn_rad = match &s.turn_deg {
        Some(t) => cx.vec3(t, &field("turn_deg"))? * std::f64::consts::PI / 180.0,
        None => DVec3::ZERO,
    };
    let Some(d) = &s.duration_s else { return Err(cx.err(at, &field("duration_s"), "a move needs duration_s")) };
    let duration_s = cx.num(d, &field("duration_s"), 1e-3, 1e6)?;
    let profile = match &s.profile {
        Some(p) => profile(cx, p, &field("profile"), &s.blend_fraction)?,
        None => Profile::Quintic,
    };
    Ok(Move::Pose { by_m, turn_rad, duration_s, profile })
}

/// The start's tip orientation, as the controller's start configuration will have it:
/// FK of the start's joint values, or the start pose's `rpy_deg` (the start IK solves
/// it exactly). A start given as a point alone leaves its orientation to IK, which is
/// the controller's, not the contract's: on an arm of 6 or more joints (whose task is
/// the full pose) a joint-space move needs `rpy_deg` then.
fn start_rotation(cx: &Cx, at: usize, start: &TaskStart, rpy: Option<DMat3>) -> Result<DMat3, SpecError> {
    match (start.q, rpy) {
        (Some(q), _) => Ok(tip_pose_at(start.robot, q).1),
        (None, Some(r)) => Ok(r),
        // An arm under 6 joints follows the tip's position only (the controller's task):
        // the orientation a joint-space move leaves is then never asked for.
        (None, None) if start.robot.chain.dof() < 6 => Ok(DMat3::IDENTITY),
        (None, None) => Err(cx.err(
            at,
            "task.segments",
            "a joint-space move needs the start's orientation: give [start] rpy_deg with point_m, or q_deg / q",
        )),
    }
}

/// A joint-space `[[task.segments]]` entry (number `k`): `q_deg` (deg per joint; only
/// for revolute joints) or `q` (rad or m per joint), `duration_s`, `profile`; the
/// target within every joint's position limits. `r_start` is the start's tip
/// orientation.
fn joint_segment(
    cx: &Cx,
    seg: &Spanned<SegSpec>,
    k: usize,
    robot: &RobotSpec,
    r_start: &DMat3,
) -> Result<Move, SpecError> {
    let (at, s) = (seg.span().start, seg.get_ref());
    let field = |name: &str| format!("task.segments[{k}].{name}");
    if s.by_m.is_some() || s.to_m.is_some() || s.turn_deg.is_some() || s.hold_s.is_some() {
        return Err(cx.err(at, &field("q_deg"), "a joint-space move has q_deg or q, duration_s and profile only"));
    }
    let joints = joint_info(robot);
    let Some(values) = joint_values(cx, (s.q_deg.as_ref(), s.q.as_ref()), &field("q"), &joints)? else {
        return Err(cx.err(at, &field("q_deg"), "a joint-space move needs q_deg or q"));
    };
    let at_v = s.q_deg.as_ref().or(s.q.as_ref()).map_or(at, |v| v.span().start);
    let dof = joints.len();
    let mut to = [0.0; robot::path::MAX_MOVE_JOINTS];
    for (i, (x, (jname, kind, limit))) in values.iter().zip(&joints).enumerate() {
        to[i] = *x;
        if let Some(bound) = limit.violated_bound(*x) {
            let msg = format!("joint {} ({jname}): {} is beyond its limit {}", i + 1, kind.show(*x), kind.show(bound));
            return Err(cx.err(at_v, &field("q"), msg));
        }
    }
    let Some(d) = &s.duration_s else { return Err(cx.err(at, &field("duration_s"), "a move needs duration_s")) };
    let duration_s = cx.num(d, &field("duration_s"), 1e-3, 1e6)?;
    let profile = match &s.profile {
        Some(p) => profile(cx, p, &field("profile"), &s.blend_fraction)?,
        None => Profile::Quintic,
    };
    let (tip_m, rot) = tip_pose_at(robot, &to[..dof]);
    Ok(Move::Joint { to, duration_s, profile, tip_m, tip_rel: rot * r_start.transpose() })
}

/// Every joint's name, kind and limits.
fn joint_info(robot: &RobotSpec) -> Vec<(String, robot::JointKind, robot::model::JointLimit)> {
    robot.chain.joints.iter().map(|j| (j.name.clone(), j.kind, j.limit)).collect()
}

/// `[controller] law`: a name (the controller's registry judges it) and where it is
/// written.
fn law_name(cx: &Cx, v: Option<&Spanned<String>>, at: usize) -> Result<(String, String), SpecError> {
    let here = |offset: usize| {
        let e = cx.err(offset, "controller.law", "");
        format!("{}:{}:{}", e.file, e.line, e.column)
    };
    let Some(v) = v else { return Ok((DEFAULT_LAW.to_string(), here(at))) };
    let at = if v.span().start > 0 { v.span().start } else { at };
    if v.get_ref().trim().is_empty() {
        return Err(cx.err(at, "controller.law", "must name a control law"));
    }
    Ok((v.get_ref().clone(), here(at)))
}

/// `[controller.computed_torque]` with its defaults.
fn computed_torque(cx: &Cx, v: Option<&CtSpec>) -> Result<ComputedTorqueSettings, SpecError> {
    let (kp, kd) = (v.and_then(|v| v.kp_per_s2.clone()), v.and_then(|v| v.kd_per_s.clone()));
    Ok(ComputedTorqueSettings {
        kp_per_s2: cx.opt(&kp, "controller.computed_torque.kp_per_s2", 0.0, 1e8, 400.0)?,
        kd_per_s: cx.opt(&kd, "controller.computed_torque.kd_per_s", 0.0, 1e5, 40.0)?,
    })
}

/// `[controller.cartesian_impedance]` with its defaults.
fn impedance(cx: &Cx, v: Option<&ImpSpec>) -> Result<ImpedanceSettings, SpecError> {
    let f = |get: fn(&ImpSpec) -> &Option<Spanned<f64>>, name: &str, default: f64| {
        let x = v.and_then(|v| get(v).clone());
        cx.opt(&x, &format!("controller.cartesian_impedance.{name}"), 0.0, 1e8, default)
    };
    Ok(ImpedanceSettings {
        stiffness_n_per_m: f(|v| &v.stiffness_n_per_m, "stiffness_n_per_m", 2000.0)?,
        stiffness_nm_per_rad: f(|v| &v.stiffness_nm_per_rad, "stiffness_nm_per_rad", 100.0)?,
        damping_n_s_per_m: f(|v| &v.damping_n_s_per_m, "damping_n_s_per_m", 200.0)?,
        damping_nm_s_per_rad: f(|v| &v.damping_nm_s_per_rad, "damping_nm_s_per_rad", 10.0)?,
    })
}

/// `[controller.posture]` with its defaults; `rest_deg` needs one angle per joint.
fn posture(cx: &Cx, v: Option<&PostureSpec>, dof: usize) -> Result<PostureSettings, SpecError> {
    let rest_rad = match v.and_then(|v| v.rest_deg.as_ref()) {
        Some(r) if r.get_ref().len() != dof || r.get_ref().iter().any(|x| !x.is_finite()) => {
            let msg = format!("needs {dof} finite angles (deg), one per joint");
            return Err(cx.err(r.span().start, "controller.posture.rest_deg", msg));
        }
        Some(r) => Some(r.get_ref().iter().map(|d| d.to_radians()).collect()),
        None => None,
    };
    let g = |x: Option<Spanned<f64>>, name: &str, hi: f64, default: f64| {
        cx.opt(&x, &format!("controller.posture.{name}"), 0.0, hi, default)
    };
    Ok(PostureSettings {
        rest_rad,
        clik_gain_per_s: g(v.and_then(|v| v.clik_gain_per_s.clone()), "clik_gain_per_s", 1e3, 2.0)?,
        kp_nm_per_rad: g(v.and_then(|v| v.kp_nm_per_rad.clone()), "kp_nm_per_rad", 1e6, 20.0)?,
        kd_nm_s_per_rad: g(v.and_then(|v| v.kd_nm_s_per_rad.clone()), "kd_nm_s_per_rad", 1e5, 5.0)?,
    })
}

/// `[verdict]`, checked, with the defaults of [`VerdictSettings`].
fn verdict_settings(cx: &Cx, v: Option<&VerdictSpec>) -> Result<VerdictSettings, SpecError> {
    let d = VerdictSettings::default();
    let Some(v) = v else { return Ok(d) };
    let deg = |x: &Spanned<f64>| cx.num(x, "verdict.max_orientation_error_deg", 0.0, 180.0).map(f64::to_radians);
    Ok(VerdictSettings {
        max_tip_error_m: cx.opt(&v.max_tip_error_m, "verdict.max_tip_error_m", 0.0, 10.0, d.max_tip_error_m)?,
        max_orientation_error_rad: v.max_orientation_error_deg.as_ref().map(deg).transpose()?,
        max_force_error_n: cx.opt(&v.max_force_error_n, "verdict.max_force_error_n", 0.0, 1e4, d.max_force_error_n)?,
        max_miss_fraction: v
            .max_miss_fraction
            .as_ref()
            .map(|x| cx.num(x, "verdict.max_miss_fraction", 0.0, 1.0))
            .transpose()?,
        max_stale_fraction: cx.opt(
            &v.max_stale_fraction,
            "verdict.max_stale_fraction",
            0.0,
            1.0,
            d.max_stale_fraction,
        )?,
        max_rejected_fraction: cx.opt(
            &v.max_rejected_fraction,
            "verdict.max_rejected_fraction",
            0.0,
            1.0,
            d.max_rejected_fraction,
        )?,
        max_safe_stops: v.max_safe_stops.unwrap_or(d.max_safe_stops),
        min_coverage: cx.opt(&v.min_coverage, "verdict.min_coverage", 0.0, 1.0, d.min_coverage)?,
    })
}

/// The default of `[wrench] ramp_s` (s).
pub const DEFAULT_WRENCH_RAMP_S: f64 = 0.1;

impl Scenario {
    /// What the start names, for [`robot::ik::start::start_configuration`]: the joint
    /// values, or the tip pose with the hint that picks the branch.
    pub fn start(&self) -> robot::ik::start::Start<'_> {
        match &self.start_q {
            Some(q) => robot::ik::start::Start::Joints(q),
            None => robot::ik::start::Start::Tip { point: self.start_point, rot: self.start_rot, hint: &self.q_hint },
        }
    }
}

/// The `robot = "..."` entry and its offset, and the optional `tip = "LINK"` of a URDF
/// robot, before the full parse (which needs the robot).
fn peek_robot(text: &str, label: &str) -> Result<(String, usize, Option<String>), SpecError> {
    #[derive(Deserialize)]
    struct Peek {
        robot: Option<Spanned<String>>,
        tip: Option<String>,
    }
    let cx = Cx { src: text, file: label };
    let p: Peek = toml::from_str(text)
        .map_err(|e| cx.err(e.span().map_or(0, |s| s.start), "(syntax)", e.message().to_string()))?;
    match p.robot {
        Some(r) => Ok((r.get_ref().clone(), r.span().start, p.tip)),
        None => Err(cx.err(0, "robot", "missing field `robot` (the robot file, relative to this scenario)")),
    }
}
