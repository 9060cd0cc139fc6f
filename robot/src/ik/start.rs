//! The configuration a run starts in: joint values as given, or a tip position (and,
//! if asked, orientation) solved by damped Newton iterations from a hint, which picks
//! the branch (elbow up or down, wrist flipped or not).

use super::dls::{solve_pose, solve_position};
use crate::JVec;
use crate::data::Data;
use crate::model::Model;
use glam::{DMat3, DVec3};

/// What a start names.
#[derive(Clone, Debug, PartialEq)]
pub enum Start<'a> {
    /// Joint values (rad or m), one per joint.
    Joints(&'a [f64]),
    /// A tip position (m, base frame), an optional orientation, and the joint values
    /// (rad or m) the solver starts from; missing hint values are 0.
    Tip {
        /// The tip position (m).
        point: DVec3,
        /// The tip orientation; `None`: position only.
        rot: Option<DMat3>,
        /// The solver's start.
        hint: &'a [f64],
    },
}

/// Why a start could not be solved.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StartError {
    /// The joint values are not one per joint.
    #[error("the start has {got} joint values for a {expected}-joint robot")]
    Length {
        /// Joints of the robot.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// The solver did not reach the tip pose from the hint.
    #[error(
        "the start pose ({:.5}, {:.5}, {:.5}) m is not reached from the hint: IK residual {residual_m:.3e} m, {residual_rad:.3e} rad",
        point.x, point.y, point.z
    )]
    Unreached {
        /// The tip position asked for (m).
        point: DVec3,
        /// Position residual (m).
        residual_m: f64,
        /// Orientation residual (rad; 0 for a position-only start).
        residual_rad: f64,
    },
}

/// Position tolerance of a solved start (m).
pub const START_TOL_M: f64 = 1e-9;
/// Orientation tolerance of a solved start (rad).
pub const START_TOL_RAD: f64 = 1e-9;

/// The start configuration of `start` on `model`.
pub fn start_configuration<const N: usize>(model: &Model<N>, start: &Start<'_>) -> Result<JVec<N>, StartError> {
    match start {
        Start::Joints(q) if q.len() == N => Ok(JVec::<N>::from_fn(|i, _| q[i])),
        Start::Joints(q) => Err(StartError::Length { expected: N, got: q.len() }),
        Start::Tip { point, rot, hint } => {
            let mut data = Data::new(model);
            let mut q = JVec::<N>::from_fn(|i, _| hint.get(i).copied().unwrap_or(0.0));
            let (residual_m, residual_rad) = match rot {
                None => (solve_position(model, &mut data, &mut q, *point, START_TOL_M * 1e-3, 100), 0.0),
                Some(r) => solve_pose(model, &mut data, &mut q, *point, *r, START_TOL_M * 1e-3, 200),
            };
            if residual_m > START_TOL_M || residual_rad > START_TOL_RAD {
                Err(StartError::Unreached { point: *point, residual_m, residual_rad })
            } else {
                Ok(q)
            }
        }
    }
}
