//! Inverse kinematics for any chain: damped least-squares resolved-rate IK with error
//! feedback ([`dls`]), and the configuration a run starts in ([`start`]). The seed elbow
//! arm's closed form is in [`crate::arms::elbow`].

pub mod dls;
pub mod start;

use glam::DVec3;

/// A joint outside its position limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LimitViolation {
    /// Joint index (0-based).
    pub joint: usize,
    /// Revolute (values in rad) or prismatic (in m).
    pub kind: crate::model::JointKind,
    /// Where the joint would be (rad or m, by `kind`).
    pub value: f64,
    /// The limit it passes (rad or m).
    pub limit: f64,
}

impl std::fmt::Display for LimitViolation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "joint {} at {} passes its limit {}",
            self.joint + 1,
            self.kind.show(self.value),
            self.kind.show(self.limit)
        )
    }
}

/// Why a position could not be solved.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum IkError {
    /// No configuration reaches the point, even without joint limits.
    #[error("target ({:.5}, {:.5}, {:.5}) m is unreachable: {distance_m:.6} m outside the workspace", target.x, target.y, target.z)]
    Unreachable {
        /// The target (m, base frame).
        target: DVec3,
        /// Distance to the workspace under the joint limits (m).
        distance_m: f64,
    },
    /// Solutions exist, but each violates a joint limit.
    #[error("target ({:.5}, {:.5}, {:.5}) m needs {violation}; it is {distance_m:.6} m outside the workspace under the joint limits", target.x, target.y, target.z)]
    OutsideLimits {
        /// The target (m, base frame).
        target: DVec3,
        /// The violation of the solution closest to the limits.
        violation: LimitViolation,
        /// Distance to the workspace under the joint limits (m).
        distance_m: f64,
    },
    /// The target lies on a singularity where the solution is not unique (e.g. on the
    /// axis of joint 1).
    #[error("target ({:.5}, {:.5}, {:.5}) m is on a singularity: {what}", target.x, target.y, target.z)]
    Singular {
        /// The target (m, base frame).
        target: DVec3,
        /// Which singularity.
        what: &'static str,
    },
    /// The model is not of the shape this solver handles.
    #[error("closed-form IK does not apply to this robot: {0}")]
    NotApplicable(String),
}
