//! Forward kinematics, the geometric Jacobian and `Jdot qd`.

use crate::JVec;
use crate::data::Data;
use crate::model::{JointKind, Model};
use crate::spatial::Pose;
use glam::DVec3;
use nalgebra::Vector6;

/// Forward kinematics of every body and the end effector into `data.body` / `data.tool`.
#[inline]
pub fn forward_kinematics<const N: usize>(model: &Model<N>, data: &mut Data<N>, q: &JVec<N>) -> Pose {
    let mut parent = Pose::IDENTITY;
    for i in 0..N {
        let joint = &model.joints[i];
        let placed = parent.mul(&joint.placement);
        parent = match joint.kind {
            JointKind::Revolute => {
                let (s, c) = q[i].sin_cos();
                placed.mul_rot_z(s, c)
            }
            JointKind::Prismatic => Pose { rot: placed.rot, pos: placed.pos + placed.rot.z_axis * q[i] },
        };
        data.body[i] = parent;
        data.kind[i] = joint.kind;
    }
    data.tool = parent.mul(&model.tool);
    data.tool
}

/// The linear and angular velocity that a unit rate of joint `i` gives the point `p`
/// (base frame): `(z_i x (p - o_i), z_i)` for a revolute joint, `(z_i, 0)` for a
/// prismatic one, from the bodies (and joint kinds) of the last FK.
#[inline]
pub fn joint_motion<const N: usize>(data: &Data<N>, i: usize, p: DVec3) -> (DVec3, DVec3) {
    let z = data.body[i].rot.z_axis;
    match data.kind[i] {
        JointKind::Revolute => (z.cross(p - data.body[i].pos), z),
        JointKind::Prismatic => (z, DVec3::ZERO),
    }
}

/// Fill `data.jacobian` from the bodies of the last FK: column `i` is
/// `[z_i x (p_ee - o_i); z_i]` for a revolute joint and `[z_i; 0]` for a prismatic one
/// (linear velocity of the end-effector point, then angular velocity, both in the base
/// frame). Call [`forward_kinematics`] first.
#[inline]
pub fn jacobian_from_fk<const N: usize>(data: &mut Data<N>) {
    let p = data.tool.pos;
    for i in 0..N {
        let (v, z) = joint_motion(data, i, p);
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
/// Revolute joint `i`: linear `qd_i [ (w_{i-1} x z_i) x (p - o_i) + z_i x (pdot - odot_i) ]`,
/// angular `qd_i (w_{i-1} x z_i)`; prismatic joint `i`: linear `qd_i (w_{i-1} x z_i)`.
/// `w_{i-1}` is the angular velocity of the body before joint `i`, `odot_i` the velocity
/// of joint `i`'s origin and `pdot` that of the end-effector point.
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
        pdot += joint_motion(data, i, p).0 * qd[i];
    }
    for i in 0..N {
        let o = data.body[i].pos;
        odot += w.cross(o - o_prev);
        o_prev = o;
        let z = data.body[i].rot.z_axis;
        let zdot = w.cross(z);
        match data.kind[i] {
            JointKind::Revolute => {
                lin += (zdot.cross(p - o) + z.cross(pdot - odot)) * qd[i];
                ang += zdot * qd[i];
                w += z * qd[i];
            }
            JointKind::Prismatic => {
                lin += zdot * qd[i];
                odot += z * qd[i];
            }
        }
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
