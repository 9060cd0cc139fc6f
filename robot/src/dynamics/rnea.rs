//! Recursive Newton-Euler inverse dynamics (base-frame formulation).

use super::Wrench;
use crate::JVec;
use crate::data::Data;
use crate::kinematics::forward_kinematics;
use crate::model::{JointKind, Model};
use glam::DVec3;

/// `tau = M(q) qdd + C(q, qd) qd + g(q) + J^T w` (N m), also left in `data.tau`.
///
/// `w` is the wrench the end effector exerts on the environment (see the module
/// docs of [`crate::dynamics`]). Runs FK at `q` first.
pub fn rnea<const N: usize>(
    model: &Model<N>,
    data: &mut Data<N>,
    q: &JVec<N>,
    qd: &JVec<N>,
    qdd: &JVec<N>,
    w: &Wrench,
) -> JVec<N> {
    forward_kinematics(model, data, q);
    rnea_from_fk(model, data, qd, qdd, w, true)
}

/// RNEA reusing the body poses of the last [`forward_kinematics`] (at the same `q`).
/// With `with_gravity = false` the gravity term is left out.
pub fn rnea_from_fk<const N: usize>(
    model: &Model<N>,
    data: &mut Data<N>,
    qd: &JVec<N>,
    qdd: &JVec<N>,
    w: &Wrench,
    with_gravity: bool,
) -> JVec<N> {
    // Forward pass: angular velocity and acceleration of each body, linear acceleration
    // of its origin. Gravity enters as an upward acceleration of the base.
    let mut w_prev = DVec3::ZERO;
    let mut dw_prev = DVec3::ZERO;
    let mut a_prev = if with_gravity { -model.gravity } else { DVec3::ZERO };
    let mut o_prev = DVec3::ZERO;
    for i in 0..N {
        let body = &data.body[i];
        let z = body.rot.z_axis;
        let o = body.pos;
        let r = o - o_prev;
        // Joint i's origin, as a point of body i-1.
        let mut a_o = a_prev + dw_prev.cross(r) + w_prev.cross(w_prev.cross(r));
        let (wi, dwi) = match data.kind[i] {
            JointKind::Revolute => (w_prev + z * qd[i], dw_prev + z * qdd[i] + w_prev.cross(z * qd[i])),
            JointKind::Prismatic => {
                // Body i slides along z (fixed in body i-1): Coriolis and relative terms.
                a_o += w_prev.cross(z * qd[i]) * 2.0 + z * qdd[i];
                (w_prev, dw_prev)
            }
        };
        let link = &model.links[i];
        let c = body.rot * link.com_m;
        let a_c = a_o + dwi.cross(c) + wi.cross(wi.cross(c));
        // Euler's equation in the body frame (cheaper than rotating the inertia).
        let rt = body.rot.transpose();
        let wb = rt * wi;
        let iw = link.inertia_kg_m2 * wb;
        data.force[i] = a_c * link.mass_kg;
        data.moment[i] = body.rot * (link.inertia_kg_m2 * (rt * dwi) + wb.cross(iw));
        data.com[i] = c;
        w_prev = wi;
        dw_prev = dwi;
        a_prev = a_o;
        o_prev = o;
    }
    // Backward pass: force and moment (about the body origin) each body receives from
    // its parent; the tool transmits the wrench `w` to the environment. A revolute
    // joint carries the moment about its axis, a prismatic one the force along it.
    let mut f_child = w.force;
    let mut n_child = w.moment;
    let mut o_child = data.tool.pos;
    let mut tau = JVec::<N>::zeros();
    for i in (0..N).rev() {
        let o = data.body[i].pos;
        let f = data.force[i] + f_child;
        let n = data.moment[i] + data.com[i].cross(data.force[i]) + n_child + (o_child - o).cross(f_child);
        let z = data.body[i].rot.z_axis;
        tau[i] = match data.kind[i] {
            JointKind::Revolute => n.dot(z),
            JointKind::Prismatic => f.dot(z),
        };
        f_child = f;
        n_child = n;
        o_child = o;
    }
    data.tau = tau;
    tau
}

/// The bias torques `C(q, qd) qd + g(q)` (N m): RNEA with `qdd = 0`, no wrench.
pub fn bias<const N: usize>(model: &Model<N>, data: &mut Data<N>, q: &JVec<N>, qd: &JVec<N>) -> JVec<N> {
    rnea(model, data, q, qd, &JVec::zeros(), &Wrench::ZERO)
}

/// The Coriolis and centrifugal torques `C(q, qd) qd` alone (N m).
pub fn coriolis_torque<const N: usize>(model: &Model<N>, data: &mut Data<N>, q: &JVec<N>, qd: &JVec<N>) -> JVec<N> {
    forward_kinematics(model, data, q);
    rnea_from_fk(model, data, qd, &JVec::zeros(), &Wrench::ZERO, false)
}
