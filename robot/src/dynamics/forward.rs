//! Forward dynamics: joint accelerations from torques.

use super::Wrench;
use super::crba::crba_from_fk;
use super::rnea::rnea_from_fk;
use crate::JVec;
use crate::data::Data;
use crate::kinematics::forward_kinematics;
use crate::model::Model;

/// The mass matrix at this configuration is not positive definite (a massless chain).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the mass matrix is singular (is some body massless?)")]
pub struct SingularMassMatrix;

/// `qdd = M^-1 (tau - C qd - g - J^T w)` (rad/s^2), by CRBA and a Cholesky solve.
///
/// `w` is the wrench the end effector exerts on the environment, as in
/// [`super::rnea::rnea`], so `forward_dynamics(rnea(qdd)) = qdd`.
pub fn forward_dynamics<const N: usize>(
    model: &Model<N>,
    data: &mut Data<N>,
    q: &JVec<N>,
    qd: &JVec<N>,
    tau: &JVec<N>,
    w: &Wrench,
) -> Result<JVec<N>, SingularMassMatrix> {
    forward_kinematics(model, data, q);
    let b = rnea_from_fk(model, data, qd, &JVec::zeros(), w, true);
    let m = crba_from_fk(model, data);
    let chol = m.cholesky().ok_or(SingularMassMatrix)?;
    Ok(chol.solve(&(tau - b)))
}
