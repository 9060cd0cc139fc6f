//! Building the controller from a scenario, and the preflight check before moving.

use crate::step::{Controller, StepConfig};
use contract::scenario::{ControlMode, Scenario};
use glam::DVec3;
use robot::dynamics::Wrench;
use robot::ik::dls::{Clik, Damping, Task};
use robot::preflight::{PreflightError, PreflightOptions, PreflightReport, preflight};
use robot::trajectory::Trajectory;
use robot::{JVec, Model};

/// Why a scenario cannot be run.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The start point has no IK solution near the hint.
    #[error("the start point ({:.5}, {:.5}, {:.5}) m cannot be reached from the hint configuration (residual {residual_m:.3e} m)", point.x, point.y, point.z)]
    Start {
        /// Start point (m).
        point: DVec3,
        /// IK residual (m).
        residual_m: f64,
    },
    /// The trajectory is infeasible.
    #[error("preflight refused the scenario: {0}")]
    Preflight(#[from] PreflightError),
}

/// The start configuration: position IK of the scenario's start point from its hint.
pub fn start_configuration<const N: usize>(model: &Model<N>, scenario: &Scenario) -> Result<JVec<N>, SetupError> {
    scenario
        .start_configuration(model)
        .map_err(|residual_m| SetupError::Start { point: scenario.start_point, residual_m })
}

/// Walk the scenario's trajectory (one period of a periodic one) through IK.
pub fn check<const N: usize>(
    model: &Model<N>,
    scenario: &Scenario,
    q_start: &JVec<N>,
) -> Result<PreflightReport<N>, SetupError> {
    let horizon = match scenario.trajectory {
        Trajectory::Once(l) => l.duration_s,
        Trajectory::BackAndForth(l) => 2.0 * l.duration_s,
    };
    let opts = PreflightOptions { horizon_s: horizon, ..Default::default() };
    Ok(preflight(model, &scenario.trajectory, q_start, &opts, &|_| None)?)
}

/// The step configuration from the scenario.
pub fn step_config<const N: usize>(scenario: &Scenario, enforce_limits: bool) -> StepConfig<N> {
    let c = &scenario.controller;
    StepConfig {
        clik: Clik { gain_per_s: c.clik_gain_per_s, damping: Damping::default(), task: Task::Position, enforce_limits },
        kp: JVec::<N>::from_fn(|i, _| c.kp.get(i).copied().unwrap_or(0.0)),
        kd: JVec::<N>::from_fn(|i, _| c.kd.get(i).copied().unwrap_or(0.0)),
        wrench: Wrench::from_array(scenario.wrench),
        wrench_ramp_s: 0.1,
        force_gain_m_per_n_s: c.force_gain_m_per_n_s,
        force_shift_max_m: 0.005,
        approach_speed_m_s: c.approach_speed_m_s,
        auto_resume: c.auto_resume,
    }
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

/// Build and check. With `ignore_joint_limits` the model's position limits are lifted
/// (for the seed's own line).
pub fn prepare<const N: usize>(
    model: Model<N>,
    scenario: &Scenario,
    ignore_joint_limits: bool,
) -> Result<Prepared<N>, SetupError> {
    let model = if ignore_joint_limits { model.without_position_limits() } else { model };
    let q_start = start_configuration(&model, scenario)?;
    let report = check(&model, scenario, &q_start)?;
    let cfg = step_config::<N>(scenario, !ignore_joint_limits);
    Ok(Prepared {
        controller: Controller::new(model, cfg, scenario.trajectory, q_start),
        q_start,
        preflight: report,
        mode: scenario.controller.mode,
    })
}
