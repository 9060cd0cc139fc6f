//! Forward kinematics, the geometric Jacobian and `Jdot qd`.

use crate::JVec;
use crate::data::Data;
use crate::model::Model;
use crate::spatial::Pose;
use glam::DVec3;
use nalgebra::Vector6;

/// Forward kinematics of every body and the end effector into `data.body` / `data.tool`.
#[inline]
pub fn forward_kinematics<const N: usize>(model: &Model<N>, data: &mut Data<N>, q: &JVec<N>) -> Pose {
    let mut parent = Pose::IDENTITY;
    for i in 0..N {
        let (s, c) = q[i].sin_cos();
        let placed = parent.mul(&model.joints[i].placement);
        parent = placed.mul_rot_z(s, c);
        data.body[i] = parent;
    }
    data.tool = parent.mul(&model.tool);
    data.tool
}

/// Fill `data.jacobian` from the bodies of the last FK: column `i` is
/// `[z_i x (p_ee - o_i); z_i]` (linear velocity of the end-effector point, then angular
/// velocity, both in the base frame). Call [`forward_kinematics`] first.
#[inline]
pub fn jacobian_from_fk<const N: usize>(data: &mut Data<N>) {
    let p = data.tool.pos;
    for i in 0..N {
        let z = data.body[i].rot.z_axis;
        let v = z.cross(p - data.body[i].pos);
        let mut col = data.jacobian.column_mut(i);
        col[0] = v.x;
        col[1] = v.y;
        col[2] = v.z;
        col[3] = z.x;
        col[4] = z.y;
        col[5] = z.z;
    }
}

/// FK then the geometric Jacobian at `q`; returns a reference to `data.jacobian`.
pub fn jacobian<'d, const N: usize>(
    model: &Model<N>,
    data: &'d mut Data<N>,
    q: &JVec<N>,
) -> &'d nalgebra::SMatrix<f64, 6, N> {
    forward_kinematics(model, data, q);
    jacobian_from_fk(data);
    &data.jacobian
}

/// `Jdot(q, qd) qd` (linear part first), from the bodies of the last FK at `q`.
///
/// Linear part: `sum_i qd_i [ (w_{i-1} x z_i) x (p - o_i) + z_i x (pdot - odot_i) ]`,
/// angular part: `sum_i qd_i (w_{i-1} x z_i)`, where `w_{i-1}` is the angular velocity
/// of the body before joint `i`, `odot_i` the velocity of joint `i`'s origin and `pdot`
/// that of the end-effector point.
pub fn jdot_qd_from_fk<const N: usize>(data: &Data<N>, qd: &JVec<N>) -> Vector6<f64> {
    let p = data.tool.pos;
    // Velocities of joint origins and of the end-effector point.
    let mut w = DVec3::ZERO;
    let mut odot = DVec3::ZERO;
    let mut o_prev = DVec3::ZERO;
    let mut lin = DVec3::ZERO;
    let mut ang = DVec3::ZERO;
    // pdot first: velocity of the end effector.
    let mut pdot = DVec3::ZERO;
    for i in 0..N {
        let z = data.body[i].rot.z_axis;
        pdot += z.cross(p - data.body[i].pos) * qd[i];
    }
    for i in 0..N {
        let o = data.body[i].pos;
        odot += w.cross(o - o_prev);
        o_prev = o;
        let z = data.body[i].rot.z_axis;
        let zdot = w.cross(z);
        lin += (zdot.cross(p - o) + z.cross(pdot - odot)) * qd[i];
        ang += zdot * qd[i];
        w += z * qd[i];
    }
    Vector6::new(lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)
}

/// FK at `q`, then `Jdot(q, qd) qd`.
pub fn jdot_qd<const N: usize>(model: &Model<N>, data: &mut Data<N>, q: &JVec<N>, qd: &JVec<N>) -> Vector6<f64> {
    forward_kinematics(model, data, q);
    jdot_qd_from_fk(data, qd)
}

/// Base-frame positions of the base, every joint origin and the end effector (m),
/// for drawing the robot. Allocates; not for the hot path.
pub fn skeleton<const N: usize>(model: &Model<N>, data: &mut Data<N>, q: &JVec<N>) -> Vec<DVec3> {
    forward_kinematics(model, data, q);
    let mut pts = Vec::with_capacity(N + 2);
    pts.push(DVec3::ZERO);
    pts.extend(data.body.iter().map(|b| b.pos));
    pts.push(data.tool.pos);
    pts
}
