//! The Coriolis matrix `C(q, qd)` by Christoffel symbols (Spong), from the exact
//! partial derivatives of the mass matrix.
//!
//! Not for the hot path (O(N^4), allocates the N derivative matrices): the controller
//! and simulator use `C(q, qd) qd` from RNEA. This matrix is what the seed prints, and
//! what the passivity property `Mdot - 2C` skew-symmetric is stated for.

use crate::data::Data;
use crate::kinematics::forward_kinematics;
use crate::model::{JointKind, Model};
use crate::spatial::skew;
use crate::{JMat, JVec};
use glam::{DMat3, DVec3};

/// `dM/dq_k` for every `k` (kg m^2 / rad, or kg m^2 / m), exact, from
/// `M = sum_b m_b Jv_b^T Jv_b + Jw_b^T I_b Jw_b` (the Jacobians of each body's COM:
/// columns `(z_j x (c_b - o_j), z_j)` of a revolute joint, `(z_j, 0)` of a prismatic one)
/// and the derivatives of their parts. A revolute joint `k` turns everything distal:
/// `dz_j/dq_k = z_k x z_j`, `do_j/dq_k = z_k x (o_j - o_k)` for `k < j`,
/// `dc_b/dq_k = z_k x (c_b - o_k)` and `dI_b/dq_k = [z_k] I_b - I_b [z_k]` for `k <= b`;
/// a prismatic joint `k` translates it: `dz_j/dq_k = 0`, `do_j/dq_k = z_k`,
/// `dc_b/dq_k = z_k`, `dI_b/dq_k = 0`.
pub fn mass_matrix_derivatives<const N: usize>(model: &Model<N>, data: &mut Data<N>, q: &JVec<N>) -> Vec<JMat<N>> {
    forward_kinematics(model, data, q);
    let z: [DVec3; N] = std::array::from_fn(|j| data.body[j].rot.z_axis);
    let o: [DVec3; N] = std::array::from_fn(|j| data.body[j].pos);
    let kind: [JointKind; N] = std::array::from_fn(|j| model.joints[j].kind);
    let mut out = vec![JMat::<N>::zeros(); N];
    for (k, dm) in out.iter_mut().enumerate() {
        let zk = z[k];
        let sk = skew(zk);
        for b in k..N {
            let body = &data.body[b];
            let link = &model.links[b];
            let c = body.transform_point(link.com_m);
            let ib = body.rot * link.inertia_kg_m2 * body.rot.transpose();
            let (dib, dc) = match kind[k] {
                JointKind::Revolute => (sk * ib - ib * sk, zk.cross(c - o[k])),
                JointKind::Prismatic => (DMat3::ZERO, zk),
            };
            let mut jv = [DVec3::ZERO; N];
            let mut jw = [DVec3::ZERO; N];
            let mut djv = [DVec3::ZERO; N];
            let mut djw = [DVec3::ZERO; N];
            for j in 0..=b {
                let (dz, dox) = match kind[k] {
                    _ if k >= j => (DVec3::ZERO, DVec3::ZERO),
                    JointKind::Revolute => (zk.cross(z[j]), zk.cross(o[j] - o[k])),
                    JointKind::Prismatic => (DVec3::ZERO, zk),
                };
                match kind[j] {
                    JointKind::Revolute => {
                        jv[j] = z[j].cross(c - o[j]);
                        jw[j] = z[j];
                        djv[j] = dz.cross(c - o[j]) + z[j].cross(dc - dox);
                        djw[j] = dz;
                    }
                    JointKind::Prismatic => {
                        jv[j] = z[j];
                        djv[j] = dz;
                    }
                }
            }
            for r in 0..=b {
                for s in 0..=b {
                    let lin = link.mass_kg * (djv[r].dot(jv[s]) + jv[r].dot(djv[s]));
                    let rot = djw[r].dot(ib * jw[s]) + jw[r].dot(dib * jw[s]) + jw[r].dot(ib * djw[s]);
                    dm[(r, s)] += lin + rot;
                }
            }
        }
    }
    out
}

/// The Coriolis matrix: `C_kj = sum_i c_ijk qd_i` with the Christoffel symbols
/// `c_ijk = (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) / 2` (N m s / rad).
pub fn coriolis_matrix<const N: usize>(model: &Model<N>, data: &mut Data<N>, q: &JVec<N>, qd: &JVec<N>) -> JMat<N> {
    let dm = mass_matrix_derivatives(model, data, q);
    let mut c = JMat::<N>::zeros();
    for k in 0..N {
        for j in 0..N {
            let mut s = 0.0;
            for i in 0..N {
                s += 0.5 * (dm[i][(k, j)] + dm[j][(k, i)] - dm[k][(i, j)]) * qd[i];
            }
            c[(k, j)] = s;
        }
    }
    c
}
