//! Composite rigid body algorithm for the joint-space mass matrix.

use crate::data::Data;
use crate::kinematics::{forward_kinematics, joint_motion};
use crate::model::{JointKind, Model};
use crate::{JMat, JVec};
use glam::{DMat3, DVec3};

/// Parallel-axis term `m (|d|^2 E - d d^T)`.
#[inline]
pub(crate) fn parallel_axis(m: f64, d: DVec3) -> DMat3 {
    let ddt = DMat3::from_cols(d * d.x, d * d.y, d * d.z);
    (DMat3::IDENTITY * d.length_squared() - ddt) * m
}

/// The mass matrix `M(q)` (kg m^2), also left in `data.mass`. Runs FK at `q`.
///
/// For each joint `i` the bodies `i..N` form one composite rigid body (mass, COM,
/// rotational inertia about its COM, base frame). A unit acceleration of revolute
/// joint `i` with everything else still needs the force `F = m_c z_i x (c_c - o_i)`
/// and the moment `N = I_c z_i` about `c_c`; of a prismatic joint `F = m_c z_i`, `N = 0`.
/// Then `M_ji = z_j . (N + (c_c - o_j) x F)` for a revolute joint `j <= i`, `z_j . F`
/// for a prismatic one.
pub fn crba<const N: usize>(model: &Model<N>, data: &mut Data<N>, q: &JVec<N>) -> JMat<N> {
    forward_kinematics(model, data, q);
    crba_from_fk(model, data)
}

/// CRBA reusing the body poses of the last FK.
pub fn crba_from_fk<const N: usize>(model: &Model<N>, data: &mut Data<N>) -> JMat<N> {
    // Composite bodies, tip to base.
    let mut m_acc = 0.0;
    let mut c_acc = DVec3::ZERO;
    let mut i_acc = DMat3::ZERO;
    for i in (0..N).rev() {
        let body = &data.body[i];
        let link = &model.links[i];
        let c = body.transform_point(link.com_m);
        let ib = body.rot * link.inertia_kg_m2 * body.rot.transpose();
        let m = m_acc + link.mass_kg;
        let cc = if m > 0.0 { (c_acc * m_acc + c * link.mass_kg) / m } else { body.pos };
        i_acc = i_acc + parallel_axis(m_acc, c_acc - cc) + ib + parallel_axis(link.mass_kg, c - cc);
        m_acc = m;
        c_acc = cc;
        data.comp_mass[i] = m;
        data.comp_com[i] = cc;
        data.comp_inertia[i] = i_acc;
    }
    let mut mass = JMat::<N>::zeros();
    for i in 0..N {
        let zi = data.body[i].rot.z_axis;
        let oi = data.body[i].pos;
        let cc = data.comp_com[i];
        let (f, n_c) = match data.kind[i] {
            JointKind::Revolute => (zi.cross(cc - oi) * data.comp_mass[i], data.comp_inertia[i] * zi),
            JointKind::Prismatic => (zi * data.comp_mass[i], DVec3::ZERO),
        };
        for j in 0..=i {
            let zj = data.body[j].rot.z_axis;
            let oj = data.body[j].pos;
            let v = match data.kind[j] {
                JointKind::Revolute => zj.dot(n_c + (cc - oj).cross(f)),
                JointKind::Prismatic => zj.dot(f),
            };
            mass[(j, i)] = v;
            mass[(i, j)] = v;
        }
    }
    data.mass = mass;
    mass
}

/// Kinetic energy `qd^T M(q) qd / 2` (J), computed body by body from each body's COM
/// velocity and angular velocity (independently of the mass matrix).
pub fn kinetic_energy<const N: usize>(model: &Model<N>, data: &mut Data<N>, q: &JVec<N>, qd: &JVec<N>) -> f64 {
    forward_kinematics(model, data, q);
    let mut e = 0.0;
    let mut w = DVec3::ZERO;
    for i in 0..N {
        let body = data.body[i];
        w += joint_motion(data, i, body.pos).1 * qd[i];
        let c = body.transform_point(model.links[i].com_m);
        let mut v = DVec3::ZERO;
        for j in 0..=i {
            v += joint_motion(data, j, c).0 * qd[j];
        }
        let ib = body.rot * model.links[i].inertia_kg_m2 * body.rot.transpose();
        e += 0.5 * model.links[i].mass_kg * v.length_squared() + 0.5 * w.dot(ib * w);
    }
    e
}
