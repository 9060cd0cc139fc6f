//! Snake gaits: joint-angle references for the seed's 10-joint snake (Question 3),
//! actuator-limit clamping, and snake inverse velocity kinematics.
//!
//! * [`SeedSinusoid`]: the seed's gait. Yaw joints (the even joints 2, 4, ..., 10, whose
//!   axes are vertical) follow `A sin(omega t + k pi)` with `A = 0.7853 rad`,
//!   `omega = 0.25 pi rad/s`, `k = 0..4`. The seed writes the phase as `3.14 k`; the
//!   project uses `k pi` exactly. Note that a phase step of `pi` makes neighbouring yaw
//!   joints move in anti-phase: a *standing* wave, not a travelling one. The pitch joints
//!   (odd joints 1, 3, ..., 9) carry a lifting wave the seed gives only as a plot between
//!   0 and `pi/4`; the project chooses the smooth travelling wave
//!   `(pi/8) (1 - cos(omega t - k pi/2))`, `k = 0..4` (a quarter-period lag per pitch
//!   joint, the 90 degree step of the seed's figures), which stays in `[0, pi/4]`.
//! * [`Serpenoid`]: Hirose's discrete serpenoid (ERRATA 10):
//!   `theta_i = -2 alpha0 sin(Kn pi / n) sin(2 Kn pi s / L + 2 Kn pi i / n) + (L / n) K1`,
//!   `i = 1..n`, `s = v t`. The seed dropped the `sin(Kn pi / n)` factor (which makes the
//!   amplitude `2 alpha0 = 90 deg` for `alpha0 = 45 deg`, twice the actuator limit) and
//!   the `2` in the arc-length term; with them the seed's parameters give 27.8 deg.
//!   The same family in time form (Liljeback): `phi_i(t) = A sin(omega t + (i - 1) beta) + gamma`.
//! * [`clamp_to_limits`] / [`ClampStats`]: every command is clamped to the model's
//!   position limits and the clamps are counted, so that a gait that asks for more than
//!   the actuators can give is reported, not silently executed.
//! * [`track_point`]: damped-least-squares closed-loop inverse velocity kinematics of
//!   the snake's head point for the seed's velocity `x_dot = 0.5/8 m/s`, `y_dot = 0`,
//!   `z_dot = pi cos(2 pi t) m/s`.
//!
//! Joint indices in code are 0-based: code joint `j` is the seed's joint `j + 1`.

use crate::JVec;
use crate::data::Data;
use crate::kinematics::{forward_kinematics, jacobian};
use crate::model::Model;
use glam::DVec3;
use nalgebra::{Matrix3, SMatrix, Vector3};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// Why a gait or an IVK run could not be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GaitError {
    /// A gait must drive at least one joint.
    #[error("a gait needs at least one joint (got n = 0)")]
    NoJoints,
    /// A parameter is NaN/infinite or outside its valid range.
    #[error("invalid gait parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// What the valid range is.
        reason: &'static str,
    },
    /// The output vector's length differs from the gait's joint count.
    #[error("gait drives {gait} joints but the output has {output}")]
    DofMismatch {
        /// Joints the gait drives.
        gait: usize,
        /// Length of the output.
        output: usize,
    },
}

fn finite(name: &'static str, value: f64) -> Result<f64, GaitError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(GaitError::InvalidParameter { name, value, reason: "must be finite" })
    }
}

fn positive(name: &'static str, value: f64) -> Result<f64, GaitError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(GaitError::InvalidParameter { name, value, reason: "must be finite and > 0" })
    }
}

fn non_negative(name: &'static str, value: f64) -> Result<f64, GaitError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(GaitError::InvalidParameter { name, value, reason: "must be finite and >= 0" })
    }
}

/// A joint-space gait: angle (rad) and analytic rate (rad/s) of every joint at time `t_s`.
///
/// Every method is pure and allocation-free.
pub trait Gait {
    /// Number of joints the gait drives.
    fn dof(&self) -> usize;

    /// Angle (rad) and rate (rad/s) of joint `i` (0-based) at `t_s` (s). Joints `i >= dof()`
    /// return `(0, 0)`.
    fn joint(&self, i: usize, t_s: f64) -> (f64, f64);

    /// Smallest and largest angle (rad) joint `i` ever commands: lets a controller check
    /// the actuator limits before it moves.
    fn joint_range(&self, i: usize) -> (f64, f64);

    /// Fill angles `q` (rad) and rates `qd` (rad/s) at `t_s`; `N` must equal [`Gait::dof`].
    fn sample<const N: usize>(&self, t_s: f64, q: &mut JVec<N>, qd: &mut JVec<N>) -> Result<(), GaitError>
    where
        Self: Sized,
    {
        self.sample_slice(t_s, q.as_mut_slice(), qd.as_mut_slice())
    }

    /// Slice version of [`Gait::sample`]; both slices must have length [`Gait::dof`].
    fn sample_slice(&self, t_s: f64, q: &mut [f64], qd: &mut [f64]) -> Result<(), GaitError> {
        let n = self.dof();
        if q.len() != n || qd.len() != n {
            return Err(GaitError::DofMismatch { gait: n, output: q.len().min(qd.len()) });
        }
        for i in 0..n {
            (q[i], qd[i]) = self.joint(i, t_s);
        }
        Ok(())
    }
}

/// The seed's gait for its 10-joint snake (Question 3); see the module docs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeedSinusoid {
    /// Number of joints (the seed: 10). Odd seed joints (code 0, 2, ..) pitch, even ones yaw.
    pub joints: usize,
    /// Yaw amplitude `A` (rad); seed 0.7853.
    pub yaw_amplitude_rad: f64,
    /// Angular frequency `omega` of both waves (rad/s); seed 0.25 pi.
    pub omega_rad_s: f64,
    /// Phase step between consecutive yaw joints (rad); seed pi.
    pub yaw_phase_step_rad: f64,
    /// Peak of the lifting wave (rad); seed pi/4. The wave spans `[0, lift_peak_rad]`.
    pub lift_peak_rad: f64,
    /// Phase lag between consecutive pitch joints (rad); project choice pi/2.
    pub lift_phase_step_rad: f64,
}

impl SeedSinusoid {
    /// The seed's numbers: 10 joints, `A = 0.7853 rad`, `omega = 0.25 pi rad/s`, yaw phase
    /// step `pi`, lift in `[0, pi/4]` with a `pi/2` lag.
    // 0.7853 is the seed's literal (just below pi/4), not an approximation of it.
    #[allow(clippy::approx_constant)]
    pub fn seed() -> Self {
        SeedSinusoid {
            joints: 10,
            yaw_amplitude_rad: 0.7853,
            omega_rad_s: 0.25 * PI,
            yaw_phase_step_rad: PI,
            lift_peak_rad: FRAC_PI_4,
            lift_phase_step_rad: FRAC_PI_2,
        }
    }

    /// Checked constructor (all angles rad, `omega_rad_s` rad/s).
    pub fn new(
        joints: usize,
        yaw_amplitude_rad: f64,
        omega_rad_s: f64,
        yaw_phase_step_rad: f64,
        lift_peak_rad: f64,
        lift_phase_step_rad: f64,
    ) -> Result<Self, GaitError> {
        if joints == 0 {
            return Err(GaitError::NoJoints);
        }
        Ok(SeedSinusoid {
            joints,
            yaw_amplitude_rad: non_negative("yaw_amplitude_rad", yaw_amplitude_rad)?,
            omega_rad_s: finite("omega_rad_s", omega_rad_s)?,
            yaw_phase_step_rad: finite("yaw_phase_step_rad", yaw_phase_step_rad)?,
            lift_peak_rad: non_negative("lift_peak_rad", lift_peak_rad)?,
            lift_phase_step_rad: finite("lift_phase_step_rad", lift_phase_step_rad)?,
        })
    }

    /// Whether code joint `i` is a yaw joint (the seed's even joints: code 1, 3, ..).
    #[inline]
    pub fn is_yaw(i: usize) -> bool {
        i % 2 == 1
    }
}

impl Default for SeedSinusoid {
    fn default() -> Self {
        Self::seed()
    }
}

impl Gait for SeedSinusoid {
    fn dof(&self) -> usize {
        self.joints
    }

    fn joint(&self, i: usize, t_s: f64) -> (f64, f64) {
        if i >= self.joints {
            return (0.0, 0.0);
        }
        let k = (i / 2) as f64;
        let w = self.omega_rad_s;
        if Self::is_yaw(i) {
            let (s, c) = (w * t_s + k * self.yaw_phase_step_rad).sin_cos();
            (self.yaw_amplitude_rad * s, self.yaw_amplitude_rad * w * c)
        } else {
            let half = 0.5 * self.lift_peak_rad;
            let (s, c) = (w * t_s - k * self.lift_phase_step_rad).sin_cos();
            (half * (1.0 - c), half * w * s)
        }
    }

    fn joint_range(&self, i: usize) -> (f64, f64) {
        if i >= self.joints {
            (0.0, 0.0)
        } else if Self::is_yaw(i) {
            (-self.yaw_amplitude_rad, self.yaw_amplitude_rad)
        } else {
            (0.0, self.lift_peak_rad)
        }
    }
}

/// Parameters of Hirose's discrete serpenoid (ERRATA 10).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HiroseParams {
    /// Winding angle `alpha0` (rad); seed 45 deg.
    pub alpha0_rad: f64,
    /// Number of S-shapes along the body `Kn` (dimensionless, > 0); seed 1.
    pub kn: f64,
    /// Body length `L` (m); seed 1.
    pub length_m: f64,
    /// Number of joints `n`; seed 10.
    pub joints: usize,
    /// Steering curvature `K1` (1/m); seed 0.
    pub k1_per_m: f64,
    /// Travel speed `v` along the body curve (m/s); the arc length is `s = v t`.
    pub speed_m_s: f64,
}

impl HiroseParams {
    /// The seed's serpenoid: `alpha0 = 45 deg`, `Kn = 1`, `L = 1 m`, `n = 10`, `K1 = 0`,
    /// with the given speed (m/s; the seed evaluates one static shape at `s = 0.4 m`).
    pub fn seed(speed_m_s: f64) -> Self {
        HiroseParams { alpha0_rad: FRAC_PI_4, kn: 1.0, length_m: 1.0, joints: 10, k1_per_m: 0.0, speed_m_s }
    }
}

/// A serpenoid joint wave `phi_i(t) = A sin(omega t + i beta + phase0) + gamma`, `i` 0-based.
///
/// [`Serpenoid::time_form`] is Liljeback's form (`phase0 = 0`, the seed's `i - 1` is code `i`).
/// [`Serpenoid::hirose`] is Hirose's arc-length form with `s = v t`:
/// `-A sin(omega t + (i + 1) beta) + gamma = A sin(omega t + i beta + (beta + pi)) + gamma`,
/// i.e. the same wave with `phase0 = beta + pi`. Hence
/// `hirose(t) = time_form(t + (beta + pi) / omega)` for the same `A, beta, omega, gamma`.
/// Joints with a larger index lead in phase, so the wave travels towards joint 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Serpenoid {
    /// Number of joints.
    pub joints: usize,
    /// Amplitude `A` (rad).
    pub amplitude_rad: f64,
    /// Temporal frequency `omega` (rad/s).
    pub omega_rad_s: f64,
    /// Phase step between consecutive joints `beta` (rad).
    pub beta_rad: f64,
    /// Common phase `phase0` (rad).
    pub phase0_rad: f64,
    /// Offset `gamma` (rad), the steering term.
    pub offset_rad: f64,
}

impl Serpenoid {
    /// Liljeback's time form `phi_i(t) = A sin(omega t + (i-1) beta) + gamma` (`i` 1-based):
    /// `amplitude_rad` `A`, `omega_rad_s`, `beta_rad`, `offset_rad` `gamma`.
    pub fn time_form(
        joints: usize,
        amplitude_rad: f64,
        omega_rad_s: f64,
        beta_rad: f64,
        offset_rad: f64,
    ) -> Result<Self, GaitError> {
        if joints == 0 {
            return Err(GaitError::NoJoints);
        }
        Ok(Serpenoid {
            joints,
            amplitude_rad: non_negative("amplitude_rad", amplitude_rad)?,
            omega_rad_s: finite("omega_rad_s", omega_rad_s)?,
            beta_rad: finite("beta_rad", beta_rad)?,
            phase0_rad: 0.0,
            offset_rad: finite("offset_rad", offset_rad)?,
        })
    }

    /// Hirose's discrete serpenoid with `s = v t`: `A = 2 alpha0 sin(Kn pi / n)`,
    /// `beta = 2 Kn pi / n`, `omega = 2 Kn pi v / L`, `gamma = (L / n) K1`, `phase0 = beta + pi`.
    pub fn hirose(p: &HiroseParams) -> Result<Self, GaitError> {
        if p.joints == 0 {
            return Err(GaitError::NoJoints);
        }
        let alpha0 = non_negative("alpha0_rad", p.alpha0_rad)?;
        let kn = positive("kn", p.kn)?;
        let length = positive("length_m", p.length_m)?;
        let k1 = finite("k1_per_m", p.k1_per_m)?;
        let v = finite("speed_m_s", p.speed_m_s)?;
        let n = p.joints as f64;
        let beta = 2.0 * kn * PI / n;
        Ok(Serpenoid {
            joints: p.joints,
            amplitude_rad: 2.0 * alpha0 * (kn * PI / n).sin().abs(),
            omega_rad_s: 2.0 * kn * PI * v / length,
            beta_rad: beta,
            phase0_rad: beta + PI,
            offset_rad: length / n * k1,
        })
    }

    /// The same wave with another offset `gamma` (rad), e.g. to steer.
    pub fn with_offset(mut self, offset_rad: f64) -> Result<Self, GaitError> {
        self.offset_rad = finite("offset_rad", offset_rad)?;
        Ok(self)
    }
}

impl Gait for Serpenoid {
    fn dof(&self) -> usize {
        self.joints
    }

    fn joint(&self, i: usize, t_s: f64) -> (f64, f64) {
        if i >= self.joints {
            return (0.0, 0.0);
        }
        let (s, c) = (self.omega_rad_s * t_s + i as f64 * self.beta_rad + self.phase0_rad).sin_cos();
        (self.amplitude_rad * s + self.offset_rad, self.amplitude_rad * self.omega_rad_s * c)
    }

    fn joint_range(&self, i: usize) -> (f64, f64) {
        if i >= self.joints {
            (0.0, 0.0)
        } else if self.omega_rad_s == 0.0 {
            let q = self.joint(i, 0.0).0;
            (q, q)
        } else {
            (self.offset_rad - self.amplitude_rad, self.offset_rad + self.amplitude_rad)
        }
    }
}

/// Number of joints whose commanded range ([`Gait::joint_range`]) leaves the model's
/// position limits: the check to run before moving. Joints beyond the gait's dof are ignored.
pub fn joints_exceeding_limits<const N: usize, G: Gait>(model: &Model<N>, gait: &G) -> usize {
    (0..N.min(gait.dof()))
        .filter(|&i| {
            let (lo, hi) = gait.joint_range(i);
            let lim = &model.joints[i].limit;
            lo < lim.lower_rad || hi > lim.upper_rad
        })
        .count()
}

/// Clamp `q` (rad) into the model's position limits in place; returns how many joints
/// were clamped. A NaN entry is replaced by the midpoint of its limits (or 0) and counted.
pub fn clamp_to_limits<const N: usize>(model: &Model<N>, q: &mut JVec<N>) -> usize {
    let mut clamped = 0;
    for i in 0..N {
        let lim = &model.joints[i].limit;
        let v = q[i];
        let c = if v.is_nan() {
            let mid = 0.5 * (lim.lower_rad + lim.upper_rad);
            if mid.is_finite() { mid } else { 0.0 }
        } else {
            v.clamp(lim.lower_rad, lim.upper_rad)
        };
        if c != v || v.is_nan() {
            clamped += 1;
            q[i] = c;
        }
    }
    clamped
}

/// [`clamp_to_limits`] for a command with rates: a clamped joint's rate (rad/s) is set to 0.
pub fn clamp_command<const N: usize>(model: &Model<N>, q: &mut JVec<N>, qd: &mut JVec<N>) -> usize {
    let before = *q;
    let n = clamp_to_limits(model, q);
    if n > 0 {
        for i in 0..N {
            if q[i] != before[i] || before[i].is_nan() {
                qd[i] = 0.0;
            }
        }
    }
    n
}

/// Counts of clamped commands over a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ClampStats {
    /// Command samples seen.
    pub samples: u64,
    /// Samples in which at least one joint was clamped.
    pub clamped_samples: u64,
    /// Joint values clamped, summed over all samples.
    pub clamped_values: u64,
}

impl ClampStats {
    /// Record one sample in which `clamped_joints` joints were clamped.
    #[inline]
    pub fn record(&mut self, clamped_joints: usize) {
        self.samples += 1;
        if clamped_joints > 0 {
            self.clamped_samples += 1;
            self.clamped_values += clamped_joints as u64;
        }
    }

    /// Fraction of samples with at least one clamp (0 when no samples).
    pub fn clamped_fraction(&self) -> f64 {
        if self.samples == 0 { 0.0 } else { self.clamped_samples as f64 / self.samples as f64 }
    }
}

/// Sample `gait` at `t_s`, clamp to the model's limits and count the clamp in `stats`.
/// Fills angles `q` (rad) and rates `qd` (rad/s); a clamped joint's rate is 0.
pub fn sample_clamped<const N: usize, G: Gait>(
    model: &Model<N>,
    gait: &G,
    t_s: f64,
    q: &mut JVec<N>,
    qd: &mut JVec<N>,
    stats: &mut ClampStats,
) -> Result<usize, GaitError> {
    gait.sample(t_s, q, qd)?;
    let n = clamp_command(model, q, qd);
    stats.record(n);
    Ok(n)
}

// ---------------------------------------------------------------------------------------
// Snake inverse velocity kinematics
// ---------------------------------------------------------------------------------------

/// A Cartesian point reference: position (m) and velocity (m/s) at a time (s).
pub trait PointReference {
    /// Requested position (m) and velocity (m/s) of the tracked point at `t_s`.
    fn at(&self, t_s: f64) -> (DVec3, DVec3);
}

/// The seed's head velocity `x_dot = 0.5/8 m/s`, `y_dot = 0`, `z_dot = pi cos(2 pi t) m/s`,
/// integrated in closed form from `start_m`: `p(t) = start + (t/16, 0, sin(2 pi t) / 2)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeedHeadVelocity {
    /// Position of the reference at `t = 0` (m), normally FK of the start pose.
    pub start_m: DVec3,
    /// Scale on the whole velocity (1 = the seed's numbers).
    pub scale: f64,
}

impl SeedHeadVelocity {
    /// Forward speed along base x (m/s): 0.5 m in 8 s.
    pub const X_RATE_M_S: f64 = 0.5 / 8.0;
    /// Amplitude of `z_dot` (m/s): pi, so `z` swings by +/- 0.5 m.
    pub const Z_RATE_AMPLITUDE_M_S: f64 = PI;
    /// Frequency of the z swing (Hz).
    pub const Z_FREQUENCY_HZ: f64 = 1.0;
}

impl PointReference for SeedHeadVelocity {
    fn at(&self, t_s: f64) -> (DVec3, DVec3) {
        let w = 2.0 * PI * Self::Z_FREQUENCY_HZ;
        let (s, c) = (w * t_s).sin_cos();
        let pos = DVec3::new(Self::X_RATE_M_S * t_s, 0.0, Self::Z_RATE_AMPLITUDE_M_S / w * s);
        let vel = DVec3::new(Self::X_RATE_M_S, 0.0, Self::Z_RATE_AMPLITUDE_M_S * c);
        (self.start_m + pos * self.scale, vel * self.scale)
    }
}

/// Settings of [`track_point`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IvkParams {
    /// Duration of the run (s).
    pub duration_s: f64,
    /// Integration step (s).
    pub dt_s: f64,
    /// Closed-loop position gain `K` (1/s): `qd = J# (v_ref + K (p_ref - p))`.
    pub feedback_gain_per_s: f64,
    /// Largest damping `lambda_max` (m), used at `w = 0`.
    pub lambda_max_m: f64,
    /// Manipulability threshold `w0` (m^3) below which damping switches on:
    /// `lambda^2 = lambda_max^2 (1 - (w / w0)^2)` for `w < w0`, else 0, with
    /// `w = sqrt(det(J_v J_v^T))`.
    pub manipulability_threshold_m3: f64,
    /// Gain of the null-space motion that pulls joints towards the middle of their
    /// limits (1/s); 0 disables it.
    pub null_space_gain_per_s: f64,
}

impl Default for IvkParams {
    /// 1 s at 1 kHz, `K = 50 /s`, `lambda_max = 0.1 m`, `w0 = 0.01 m^3`, `k0 = 10 /s`.
    fn default() -> Self {
        IvkParams {
            duration_s: 1.0,
            dt_s: 1e-3,
            feedback_gain_per_s: 50.0,
            lambda_max_m: 0.1,
            manipulability_threshold_m3: 0.01,
            null_space_gain_per_s: 10.0,
        }
    }
}

/// One step of a [`track_point`] run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IvkSample<const N: usize> {
    /// Time (s).
    pub t_s: f64,
    /// Joint angles after clamping (rad).
    pub q: JVec<N>,
    /// Requested point (m, base frame).
    pub requested_m: DVec3,
    /// Point reached, FK of `q` (m, base frame).
    pub reached_m: DVec3,
    /// Manipulability `w` of the linear Jacobian at `q` (m^3).
    pub manipulability_m3: f64,
    /// Joints clamped in this step.
    pub clamped: usize,
}

/// Result of a [`track_point`] run.
#[derive(Clone, Debug, PartialEq)]
pub struct IvkRun<const N: usize> {
    /// Samples at `t = 0, dt, 2 dt, ..`, the first at the start pose.
    pub samples: Vec<IvkSample<N>>,
    /// Clamp counts over all steps.
    pub clamps: ClampStats,
    /// Largest `|requested - reached|` (m).
    pub max_error_m: f64,
    /// RMS of `|requested - reached|` (m).
    pub rms_error_m: f64,
    /// Largest joint rate commanded (rad/s), to compare with the actuators' velocity limits.
    pub max_joint_rate_rad_s: f64,
}

/// Start pose for tracking the seed's head velocity with the seed snake: every pitch joint
/// (seed joints 1, 3, .., 9) at `+0.5625 rad`, yaw joints (seed joints 2, 4, .., 10)
/// alternating `+0.375, -0.375 rad`. The body curls up off the ground (head about 0.70 m
/// above the tail, `x` about -0.07 m).
///
/// Why not the straight snake: at `q = 0` every joint axis is perpendicular to the body
/// line (base x) and passes through it, so no joint rate moves the head along x; the
/// linear Jacobian has rank 2 and `w = 0`. Why not a small zigzag near the ground: the
/// seed's reference swings the head by +/- 0.5 m in z at 1 Hz and moves it 0.5 m along x
/// in 8 s, but a nearly straight 1 m body with a fixed tail already has its head at
/// x = 0.98 m, so the reference leaves the workspace within 0.1 s. The curled pose keeps
/// the whole 8 s reference inside the workspace with `w >= 0.09 m^3`.
pub fn seed_snake_start<const N: usize>() -> JVec<N> {
    JVec::<N>::from_fn(|i, _| {
        if !SeedSinusoid::is_yaw(i) {
            0.5625
        } else if (i / 2) % 2 == 0 {
            0.375
        } else {
            -0.375
        }
    })
}

/// `sqrt(det(J J^T))` of a 3xN linear Jacobian (m^3).
fn manipulability<const N: usize>(jv: &SMatrix<f64, 3, N>) -> f64 {
    (jv * jv.transpose()).determinant().max(0.0).sqrt()
}

/// Closed-loop inverse velocity kinematics of the tool point (the snake's head).
///
/// Per step (explicit Euler, `dt`): `e = p_ref(t) - p(q)`,
/// `qd = J_v^T (J_v J_v^T + lambda^2 I)^-1 (v_ref(t) + K e) + (I - J# J_v) k0 (mid - q) / range^2`,
/// `q <- clamp(q + qd dt)`, with the manipulability-based damping of [`IvkParams`].
/// `q0` must lie within the limits and the tracked point is `model`'s tool point.
/// Allocates only the sample vector.
pub fn track_point<const N: usize, R: PointReference>(
    model: &Model<N>,
    q0: &JVec<N>,
    reference: &R,
    p: &IvkParams,
) -> Result<IvkRun<N>, GaitError> {
    let s = IvkSettings::new(model, q0, p)?;
    let (dt, steps) = (s.dt_s, s.steps);

    let mut data = Data::new(model);
    let mut q = *q0;
    let mut samples = Vec::with_capacity(steps + 1);
    let mut clamps = ClampStats::default();
    let (mut max_err, mut sum_sq, mut max_rate) = (0.0f64, 0.0f64, 0.0f64);

    let mut clamped_now = 0;
    for step in 0..=steps {
        let t = step as f64 * dt;
        let jv: SMatrix<f64, 3, N> = jacobian(model, &mut data, &q).fixed_rows::<3>(0).into_owned();
        let reached = data.tool.pos;
        let (p_ref, v_ref) = reference.at(t);
        let w = manipulability(&jv);
        let err = p_ref - reached;
        let e = err.length();
        max_err = max_err.max(e);
        sum_sq += e * e;
        samples.push(IvkSample {
            t_s: t,
            q,
            requested_m: p_ref,
            reached_m: reached,
            manipulability_m3: w,
            clamped: clamped_now,
        });
        if step == steps {
            break;
        }

        let k = s.k_per_s;
        let task = Vector3::new(v_ref.x + k * err.x, v_ref.y + k * err.y, v_ref.z + k * err.z);
        let qd = s.joint_rate(&jv, w, &task, &q);
        max_rate = max_rate.max(qd.amax());
        q += qd * dt;
        clamped_now = clamp_to_limits(model, &mut q);
        clamps.record(clamped_now);
    }
    let rms = (sum_sq / samples.len() as f64).sqrt();
    Ok(IvkRun { samples, clamps, max_error_m: max_err, rms_error_m: rms, max_joint_rate_rad_s: max_rate })
}

/// The checked settings of a [`track_point`] run and the null-space weights of the model.
struct IvkSettings<const N: usize> {
    /// Integration step (s).
    dt_s: f64,
    /// Steps after the start sample.
    steps: usize,
    /// Position gain `K` (1/s).
    k_per_s: f64,
    /// Largest damping `lambda_max` (m).
    lambda_max_m: f64,
    /// Manipulability threshold `w0` (m^3).
    w0_m3: f64,
    /// Null-space gain `k0` (1/s).
    k0_per_s: f64,
    /// Middle of each joint's range (rad); 0 for unlimited joints.
    mid_rad: JVec<N>,
    /// `1 / range^2` of each joint (1/rad^2); 0 for unlimited joints.
    inv_range_sq: JVec<N>,
}

impl<const N: usize> IvkSettings<N> {
    /// Check `p` and the start pose `q0` (finite, within the limits) in the documented
    /// order; at most 1e8 steps.
    fn new(model: &Model<N>, q0: &JVec<N>, p: &IvkParams) -> Result<Self, GaitError> {
        let duration = non_negative("duration_s", p.duration_s)?;
        let dt = positive("dt_s", p.dt_s)?;
        let k = non_negative("feedback_gain_per_s", p.feedback_gain_per_s)?;
        let lambda_max = non_negative("lambda_max_m", p.lambda_max_m)?;
        let w0 = positive("manipulability_threshold_m3", p.manipulability_threshold_m3)?;
        let k0 = non_negative("null_space_gain_per_s", p.null_space_gain_per_s)?;
        for i in 0..N {
            let v = finite("q0", q0[i])?;
            if !model.joints[i].limit.contains(v) {
                return Err(GaitError::InvalidParameter {
                    name: "q0",
                    value: v,
                    reason: "start pose outside the joint limits",
                });
            }
        }
        let steps_f = (duration / dt).round();
        if steps_f > 1e8 {
            return Err(GaitError::InvalidParameter { name: "dt_s", value: dt, reason: "more than 1e8 steps" });
        }
        // Mid-range and range of each joint for the null-space term (unlimited joints: 0, skip).
        let mid_rad = JVec::<N>::from_fn(|i, _| {
            let l = &model.joints[i].limit;
            if l.lower_rad.is_finite() && l.upper_rad.is_finite() { 0.5 * (l.lower_rad + l.upper_rad) } else { 0.0 }
        });
        let inv_range_sq = JVec::<N>::from_fn(|i, _| {
            let l = &model.joints[i].limit;
            let r = l.upper_rad - l.lower_rad;
            if r.is_finite() && r > 0.0 { 1.0 / (r * r) } else { 0.0 }
        });
        Ok(IvkSettings {
            dt_s: dt,
            steps: steps_f as usize,
            k_per_s: k,
            lambda_max_m: lambda_max,
            w0_m3: w0,
            k0_per_s: k0,
            mid_rad,
            inv_range_sq,
        })
    }

    /// Joint rates (rad/s) for the task velocity `task` (m/s) at `q`: the damped
    /// pseudo-inverse of the linear Jacobian `jv` (damping from the manipulability `w`,
    /// m^3) plus the null-space pull towards mid-range.
    fn joint_rate(&self, jv: &SMatrix<f64, 3, N>, w: f64, task: &Vector3<f64>, q: &JVec<N>) -> JVec<N> {
        let (lambda_max, w0, k0) = (self.lambda_max_m, self.w0_m3, self.k0_per_s);
        let lambda_sq = if w < w0 { lambda_max * lambda_max * (1.0 - (w / w0).powi(2)) } else { 0.0 };
        let jjt = jv * jv.transpose() + Matrix3::identity() * lambda_sq;
        // J J^T + lambda^2 I is SPD unless J is exactly singular with no damping; fall back
        // to a tiny floor then.
        let inv = jjt
            .try_inverse()
            .or_else(|| (jjt + Matrix3::identity() * (1e-9 + lambda_max * lambda_max)).try_inverse())
            .unwrap_or_else(Matrix3::zeros);
        let pinv: SMatrix<f64, N, 3> = jv.transpose() * inv;
        let mut qd = pinv * task;
        if k0 > 0.0 {
            let grad = (self.mid_rad - q).component_mul(&self.inv_range_sq) * k0;
            qd += grad - pinv * (jv * grad);
        }
        qd
    }
}

/// FK of the tool point at `q` (m): the reference start for [`track_point`].
pub fn tool_point<const N: usize>(model: &Model<N>, q: &JVec<N>) -> DVec3 {
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, q).pos
}
