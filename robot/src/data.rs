//! Preallocated work buffers that the algorithms fill (one `Data` per thread).

use crate::model::{JointKind, Model};
use crate::spatial::Pose;
use crate::{JMat, JVec};
use glam::{DMat3, DVec3};
use nalgebra::SMatrix;

/// Work buffers for a [`Model`] with `N` joints. Nothing is allocated after `new`.
#[derive(Clone, Debug)]
pub struct Data<const N: usize> {
    /// Base-frame pose of each body (after its joint's rotation), from the last FK.
    pub body: [Pose; N],
    /// Base-frame pose of the end effector, from the last FK.
    pub tool: Pose,
    /// Geometric Jacobian of the end effector (linear rows first, base frame).
    pub jacobian: SMatrix<f64, 6, N>,
    /// Joint-space mass matrix from the last CRBA (kg m^2).
    pub mass: JMat<N>,
    /// Joint torques from the last RNEA (N m).
    pub tau: JVec<N>,
    /// The joint kinds of the model of the last FK (the `_from_fk` functions read them).
    pub(crate) kind: [JointKind; N],
    pub(crate) force: [DVec3; N],
    pub(crate) moment: [DVec3; N],
    pub(crate) com: [DVec3; N],
    pub(crate) comp_mass: [f64; N],
    pub(crate) comp_com: [DVec3; N],
    pub(crate) comp_inertia: [DMat3; N],
}

impl<const N: usize> Data<N> {
    /// Buffers for `model` (only its joint kinds are kept; FK refreshes them).
    pub fn new(model: &Model<N>) -> Self {
        Data {
            body: [Pose::IDENTITY; N],
            tool: Pose::IDENTITY,
            jacobian: SMatrix::zeros(),
            mass: JMat::zeros(),
            tau: JVec::zeros(),
            kind: std::array::from_fn(|i| model.joints[i].kind),
            force: [DVec3::ZERO; N],
            moment: [DVec3::ZERO; N],
            com: [DVec3::ZERO; N],
            comp_mass: [0.0; N],
            comp_com: [DVec3::ZERO; N],
            comp_inertia: [DMat3::ZERO; N],
        }
    }

    /// Base-frame origin of joint `i` (m), from the last FK.
    #[inline]
    pub fn joint_origin(&self, i: usize) -> DVec3 {
        self.body[i].pos
    }

    /// Base-frame axis of joint `i` (unit), from the last FK: the axis it turns about
    /// or slides along.
    #[inline]
    pub fn joint_axis(&self, i: usize) -> DVec3 {
        self.body[i].rot.z_axis
    }

    /// Base-frame end-effector position (m), from the last FK.
    #[inline]
    pub fn tool_position(&self) -> DVec3 {
        self.tool.pos
    }
}
