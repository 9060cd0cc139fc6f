//! The seed's own inverse velocity kinematics, kept for comparison (ERRATA 3):
//! open-loop Euler integration of `qd = J^+ V` with the full 6x3 Jacobian and a
//! zero angular velocity in `V`. A 3-joint arm cannot hold a straight-line velocity
//! and a zero angular velocity at once, so the least-squares solution drifts off the
//! line (about 0.27 m over the seed's 10 s move).

use crate::JVec;
use crate::data::Data;
use crate::kinematics::jacobian;
use crate::model::Model;
use glam::DVec3;
use nalgebra::Vector6;

/// One Euler step of the seed's method: `q += (J^T J)^-1 J^T [v; 0] dt`.
/// Returns the end-effector position before the step (m).
pub fn seed_step<const N: usize>(model: &Model<N>, data: &mut Data<N>, q: &mut JVec<N>, v: DVec3, dt_s: f64) -> DVec3 {
    let j = *jacobian(model, data, q);
    let p = data.tool.pos;
    let twist = Vector6::new(v.x, v.y, v.z, 0.0, 0.0, 0.0);
    let jtj = j.transpose() * j;
    if let Some(c) = jtj.cholesky() {
        *q += c.solve(&(j.transpose() * twist)) * dt_s;
    }
    p
}
