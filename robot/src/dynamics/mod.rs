//! Rigid-body dynamics of the chain, each algorithm in its own module:
//! [`rnea`] (inverse dynamics with an end-effector wrench), [`crba`] (mass matrix),
//! [`gravity`] (from the potential energy), [`coriolis`] (Christoffel symbols) and
//! [`forward`] (joint accelerations from torques).
//!
//! Sign of the wrench (ERRATA 5): `w = [f; m]` is the wrench the end effector *exerts
//! on the environment*, in the base frame, moment about the end-effector point. Then
//! `tau = M(q) qdd + C(q, qd) qd + g(q) + J(q)^T w`. The seed writes
//! `tau = ... - J^T F`, which is the same equation with `F = -w`, the wrench the
//! environment exerts on the robot; for the seed's "exerts 10 N along +x" the right
//! input here is `w = [10, 0, 0, 0, 0, 0]`.

pub mod coriolis;
pub mod crba;
pub mod forward;
pub mod gravity;
pub mod rnea;

use glam::DVec3;

/// A wrench: force (N) and moment (N m), base frame, moment about the end-effector point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Wrench {
    /// Force (N).
    pub force: DVec3,
    /// Moment (N m).
    pub moment: DVec3,
}

impl Wrench {
    /// No wrench.
    pub const ZERO: Wrench = Wrench { force: DVec3::ZERO, moment: DVec3::ZERO };

    /// From `[fx, fy, fz, mx, my, mz]`.
    pub fn from_array(w: [f64; 6]) -> Self {
        Wrench { force: DVec3::new(w[0], w[1], w[2]), moment: DVec3::new(w[3], w[4], w[5]) }
    }

    /// As `[fx, fy, fz, mx, my, mz]`.
    pub fn to_array(&self) -> [f64; 6] {
        [self.force.x, self.force.y, self.force.z, self.moment.x, self.moment.y, self.moment.z]
    }
}
