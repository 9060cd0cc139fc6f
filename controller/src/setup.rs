//! Building the controller from a scenario, and the preflight check before moving.

use crate::law::{ImpedanceGains, Law, LawConfig, UnknownLaw};
use crate::step::{Controller, StepConfig};
use crate::supervisor::SupervisorConfig;
use contract::scenario::{ControlMode, Scenario};
use glam::DVec3;
use robot::dynamics::Wrench;
use robot::ik::dls::{Clik, Damping, Posture, Task};
use robot::kinematics::forward_kinematics;
use robot::preflight::{PreflightError, PreflightOptions, PreflightReport, preflight};
use robot::{JVec, Model};

/// Why a scenario cannot be run.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The start is not one value per joint, or its tip pose has no IK solution near
    /// the hint.
    /// (The cause is in the message, so it is no `source`: an `{:#}` prints it once.)
    #[error("{}, [start]: {error}", path.display())]
    Start {
        /// The scenario file.
        path: std::path::PathBuf,
        /// What is wrong with its start.
        error: robot::ik::start::StartError,
    },
    /// The trajectory is infeasible.
    #[error("preflight refused the scenario: {0}")]
    Preflight(PreflightError),
    /// The scenario names a law the controller does not have.
    #[error("{at}: field `controller.law`: {law}")]
    Law {
        /// Where the scenario names it (`file:line:column`).
        at: String,
        /// The name and the laws there are.
        law: UnknownLaw,
    },
}

/// The start configuration: the scenario's joint values, or IK of its start pose from
/// its hint.
pub fn start_configuration<const N: usize>(model: &Model<N>, scenario: &Scenario) -> Result<JVec<N>, SetupError> {
    robot::ik::start::start_configuration(model, &scenario.start())
        .map_err(|error| SetupError::Start { path: scenario.path.clone(), error })
}

/// Walk the scenario's trajectory (one period of a periodic one) through IK.
pub fn check<const N: usize>(
    model: &Model<N>,
    scenario: &Scenario,
    q_start: &JVec<N>,
) -> Result<PreflightReport<N>, SetupError> {
    let horizon = scenario.trajectory.horizon_s();
    let opts = PreflightOptions { horizon_s: horizon, ..Default::default() };
    Ok(preflight(model, &scenario.trajectory, q_start, &opts, &|_| None)?)
}

/// The task of the joint reference: the full pose for chains of 6 or more joints, the
/// tip position for shorter ones.
pub fn task_for(dof: usize) -> Task {
    if dof >= 6 { Task::Pose } else { Task::Position }
}

/// The laws' configuration from the scenario, for `model` starting at `q_start`.
pub fn law_config<const N: usize>(scenario: &Scenario, q_start: &JVec<N>, enforce_limits: bool) -> LawConfig<N> {
    let c = &scenario.controller;
    let task = task_for(N);
    let clik = Clik { gain_per_s: c.clik_gain_per_s, damping: Damping::default(), task, enforce_limits };
    let rows = if task == Task::Pose { 6 } else { 3 };
    let p = &c.posture;
    let rest = p.rest_rad.as_ref().map_or(*q_start, |r| JVec::<N>::from_fn(|i, _| r[i]));
    let posture = (N > rows).then_some(Posture { rest, gain_per_s: p.clik_gain_per_s });
    let per_joint = |v: &[f64]| JVec::<N>::from_fn(|i, _| v.get(i).copied().unwrap_or(0.0));
    let (ct, imp) = (&c.computed_torque, &c.cartesian_impedance);
    LawConfig {
        clik,
        posture,
        kp_nm_per_rad: per_joint(&c.kp),
        kd_nm_s_per_rad: per_joint(&c.kd),
        ct_kp_per_s2: JVec::from_element(ct.kp_per_s2),
        ct_kd_per_s: JVec::from_element(ct.kd_per_s),
        impedance: ImpedanceGains {
            stiffness_n_per_m: imp.stiffness_n_per_m,
            stiffness_nm_per_rad: imp.stiffness_nm_per_rad,
            damping_n_s_per_m: imp.damping_n_s_per_m,
            damping_nm_s_per_rad: imp.damping_nm_s_per_rad,
        },
        posture_kp_nm_per_rad: p.kp_nm_per_rad,
        posture_kd_nm_s_per_rad: p.kd_nm_s_per_rad,
    }
}

/// The step configuration from the scenario: the supervisor's settings and the law it
/// names, configured for `model` starting at `q_start`.
pub fn step_config<const N: usize>(
    model: &Model<N>,
    scenario: &Scenario,
    q_start: &JVec<N>,
    enforce_limits: bool,
) -> Result<StepConfig<N>, SetupError> {
    let c = &scenario.controller;
    let mut data = robot::Data::new(model);
    let orientation = forward_kinematics(model, &mut data, q_start).rot;
    let supervisor = SupervisorConfig {
        wrench: Wrench::from_array(scenario.wrench),
        wrench_ramp_s: scenario.wrench_ramp_s,
        force_gain_m_per_n_s: c.force_gain_m_per_n_s,
        force_shift_max_m: 0.005,
        approach_speed_m_s: c.approach_speed_m_s,
        auto_resume: c.auto_resume,
        orientation,
        period_s: 1.0 / scenario.rate_hz,
    };
    let law = Law::configure(&c.law, &law_config(scenario, q_start, enforce_limits))
        .map_err(|law| SetupError::Law { at: c.law_at.clone(), law })?;
    Ok(StepConfig { supervisor, law })
}

/// Everything the loop needs, checked: the controller and what preflight found.
pub struct Prepared<const N: usize> {
    /// The algorithm.
    pub controller: Controller<N>,
    /// Start configuration (rad).
    pub q_start: JVec<N>,
    /// The preflight result.
    pub preflight: PreflightReport<N>,
    /// Torque or impedance commands.
    pub mode: ControlMode,
}

/// Limits the preflight check may lift.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Lifted {
    /// Joint position limits (for the seed's own line).
    pub joint_limits: bool,
    /// Effort and torque-rate limits.
    pub effort_limits: bool,
}

/// Build and check. With `ignore_joint_limits` the model's position limits are lifted
/// (for the seed's own line).
pub fn prepare<const N: usize>(
    model: Model<N>,
    scenario: &Scenario,
    ignore_joint_limits: bool,
) -> Result<Prepared<N>, SetupError> {
    prepare_with(model, scenario, Lifted { joint_limits: ignore_joint_limits, effort_limits: false })
}

/// [`prepare`] with the limits `lifted`.
pub fn prepare_with<const N: usize>(
    model: Model<N>,
    scenario: &Scenario,
    lifted: Lifted,
) -> Result<Prepared<N>, SetupError> {
    let model = if lifted.joint_limits { model.without_position_limits() } else { model };
    let q_start = start_configuration(&model, scenario)?;
    let report = check(&model, scenario, &q_start)?;
    let cfg = step_config(&model, scenario, &q_start, !lifted.joint_limits)?;
    let controller = Controller::new(model, cfg, scenario.trajectory, q_start);
    if !lifted.effort_limits {
        efforts(&controller, scenario, &q_start)?;
    }
    Ok(Prepared { controller, q_start, preflight: report, mode: scenario.controller.mode })
}

/// Replay the controller offline along one period of the trajectory, the arm following
/// its reference exactly and pressing with the commanded force (so the force loop stays
/// still): the feed-forward torque `RNEA + J^T w` of every tick, as the loop will
/// command it, against each joint's effort limit, and its change per period against
/// the hardware's torque-rate limit. The first violation, with its instant and joint.
pub fn efforts<const N: usize>(
    controller: &Controller<N>,
    scenario: &Scenario,
    q_start: &JVec<N>,
) -> Result<(), SetupError> {
    let mut ctl = controller.clone();
    let dt = 1.0 / scenario.rate_hz;
    let rate = scenario.hardware.torque_rate_limit_nm_per_s * dt;
    let f = scenario.wrench;
    let mut m =
        crate::step::Measured { q: *q_start, qd: JVec::zeros(), force: DVec3::new(f[0], f[1], f[2]), safe_stop: false };
    let horizon = scenario.trajectory.horizon_s();
    let model = ctl.model().clone();
    let mut prev: Option<JVec<N>> = None;
    for k in 0..=(horizon / dt).ceil() as usize {
        let t_s = k as f64 * dt;
        let out = ctl.step(t_s, Some(&m));
        (m.q, m.qd) = (out.q_d, out.qd_d);
        let tau = out.tau_ff;
        for (i, j) in model.joints.iter().enumerate() {
            let name = j.name.clone();
            if tau[i].abs() > j.limit.effort_nm {
                return Err(PreflightError::EffortLimit {
                    t_s,
                    joint: i,
                    name,
                    tau_nm: tau[i],
                    limit_nm: j.limit.effort_nm,
                }
                .into());
            }
            // The first command after a hold is not rate-checked (the hardware does not).
            if let Some(p) = prev
                && (tau[i] - p[i]).abs() > rate
            {
                let jump_nm = (tau[i] - p[i]).abs();
                return Err(PreflightError::TorqueRate { t_s, joint: i, name, jump_nm, limit_nm: rate }.into());
            }
        }
        prev = Some(tau);
    }
    Ok(())
}

// The message shows the cause, so it is not also a `source` (printed once in a chain).
impl From<PreflightError> for SetupError {
    fn from(e: PreflightError) -> Self {
        SetupError::Preflight(e)
    }
}
