//! Gravity torques from the potential energy of the links.

use crate::JVec;
use crate::data::Data;
use crate::kinematics::forward_kinematics;
use crate::model::{JointKind, Model};
use glam::DVec3;

/// Potential energy `P(q) = -sum_k m_k g . c_k(q)` (J), `c_k` the COM of body `k`.
pub fn potential_energy<const N: usize>(model: &Model<N>, data: &mut Data<N>, q: &JVec<N>) -> f64 {
    forward_kinematics(model, data, q);
    (0..N)
        .map(|k| -model.links[k].mass_kg * model.gravity.dot(data.body[k].transform_point(model.links[k].com_m)))
        .sum()
}

/// `g(q) = dP/dq` (N m, or N): `g_i = -g . (z_i x sum_{k >= i} m_k (c_k - o_i))` for a
/// revolute joint, `g_i = -g . z_i sum_{k >= i} m_k` for a prismatic one.
pub fn gravity<const N: usize>(model: &Model<N>, data: &mut Data<N>, q: &JVec<N>) -> JVec<N> {
    forward_kinematics(model, data, q);
    let mut out = JVec::<N>::zeros();
    // First mass moment of the bodies distal to i, about the base origin.
    let mut m_acc = 0.0;
    let mut mc_acc = DVec3::ZERO;
    for i in (0..N).rev() {
        let body = &data.body[i];
        let link = &model.links[i];
        m_acc += link.mass_kg;
        mc_acc += body.transform_point(link.com_m) * link.mass_kg;
        out[i] = match model.joints[i].kind {
            JointKind::Revolute => {
                let moment_arm = mc_acc - body.pos * m_acc;
                -model.gravity.dot(body.rot.z_axis.cross(moment_arm))
            }
            JointKind::Prismatic => -model.gravity.dot(body.rot.z_axis) * m_acc,
        };
    }
    out
}
